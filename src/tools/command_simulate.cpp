// `ilc simulate`: a simulated drive through a procedural town, written as a ROS 1 bag in the
// real driver's layout with exact ground truth (and optionally a KITTI-style folder).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "bag_io.h"
#include "commands.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/sim/sim_odometry.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace ilc {
namespace tools {
namespace {

struct SimulateOptions {
  std::string sensor = "os1-64";
  std::string route = "town";
  std::string route_file;
  uint32_t seed = 1;
  std::string out;
  std::size_t max_scans = 0;
  int traffic = 0;
  int blocks = 4;
  double speed = 0.0;
  bool hand_held = false;
  bool kitti = false;
  bool no_bag = false;
  bool no_distortion = false;
  bool no_noise = false;
  bool organize_cloud = false;
  double odometry_noise = 0.01;
  std::string compression = "lz4";
  bool json = false;
  bool quiet = false;
};

std::string formatSeconds(double s) {
  char buf[32];
  if (s >= 60.0) {
    std::snprintf(buf, sizeof(buf), "%dm%02ds", static_cast<int>(s / 60.0),
                  static_cast<int>(std::fmod(s, 60.0)));
  } else {
    std::snprintf(buf, sizeof(buf), "%.0fs", s);
  }
  return buf;
}

SequenceConfig sequenceConfig(const SimulateOptions& o) {
  SequenceConfig c;
  c.town.seed = o.seed;
  c.town.blocks_x = c.town.blocks_y = o.blocks;
  c.lidar = lidarPreset(o.sensor);
  c.route = o.route_file.empty() ? namedRoute(o.route) : loadRouteFile(o.route_file);
  if (o.hand_held) c.route.hand_held = true;
  if (o.speed > 0.0) c.route.speed = o.speed;
  c.trajectory.seed = o.seed;
  c.simulator.seed = o.seed;
  c.simulator.motion_distortion = !o.no_distortion;
  c.simulator.noise = !o.no_noise;
  c.traffic.cars = o.traffic;
  c.traffic.seed = static_cast<uint64_t>(o.seed) + 1U;
  c.max_scans = o.max_scans;
  return c;
}

void runSimulate(const SimulateOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  const SequenceConfig config = sequenceConfig(o);
  SequenceSimulator seq(config);
  const LidarConfig& lidar = seq.lidar();
  if (o.organize_cloud && lidar.family != LidarFamily::kVelodyne) {
    throw std::invalid_argument("--organize-cloud is velodyne_pointcloud's layout; sensor '" +
                                o.sensor + "' is not a Velodyne (Ouster clouds are organised)");
  }
  const std::size_t n = seq.scanCount();
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) throw IoError("cannot create output folder '" + o.out + "': " + ec.message());
  const std::string bag_path = o.out + "/sequence.bag";
  std::unique_ptr<SimulationBag> bag;
  if (!o.no_bag) {
    bag = openSimulationBag(bag_path, o.compression);
    if (lidar.family == LidarFamily::kOuster) {
      bag->writeString("/os_node/metadata", seq.scanStamp(0), ousterMetadataJson(lidar));
    }
  }
  std::unique_ptr<KittiSequenceWriter> kitti;
  if (o.kitti) kitti = std::make_unique<KittiSequenceWriter>(o.out + "/kitti", 0);
  OdometryNoiseConfig on;
  on.translation = o.odometry_noise;
  on.rotation_deg = 5.0 * o.odometry_noise;
  on.tilt_deg = o.odometry_noise;
  on.seed = static_cast<uint64_t>(o.seed) + 2U;
  NoisyOdometry odometry(on);
  const double var_t = std::pow(o.odometry_noise, 2.0),
               var_r = std::pow(5.0 * o.odometry_noise * M_PI / 180.0, 2.0);
  Eigen::Matrix<double, 6, 1> variances;
  variances << var_t, var_t, var_t, var_r, var_r, var_r;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> truth, odom;
  SimScan scan;
  double valid_sum = 0.0;
  const double period = 1.0 / lidar.rate_hz;
  constexpr int kTfPerScan = 5;  // /tf at 50 Hz for a 10 Hz sensor
  const auto t_loop = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < n; ++k) {
    seq.render(k, scan);
    const PackedCloud cloud =
        o.organize_cloud ? packVelodyneCloud(scan, lidar, true) : packCloud(scan, lidar);
    const Eigen::Isometry3d pose = seq.poseAt(cloud.stamp);
    const Eigen::Isometry3d odo = odometry.next(pose);
    stamps.push_back(cloud.stamp);
    truth.push_back(pose);
    odom.push_back(odo);
    valid_sum += static_cast<double>(scan.validCount()) / static_cast<double>(scan.size());
    if (bag) {
      bag->writeTransform("/tf", cloud.stamp, "odom", lidar.frame_id, pose);
      bag->writeCloud(lidar.topic, cloud);
      bag->writeOdometry("/odometry/noisy", cloud.stamp, "odom", lidar.frame_id, odo, variances);
      for (int j = 1; j < kTfPerScan; ++j) {
        const double t = scan.stamp + period * j / kTfPerScan;
        bag->writeTransform("/tf", t, "odom", lidar.frame_id, seq.poseAt(t));
      }
    }
    if (kitti) kitti->add(scan, lidar, cloud.stamp, pose);
    if (!o.quiet && (k % 10 == 9 || k + 1 == n)) {
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t_loop).count();
      const double rate = static_cast<double>(k + 1) / el;
      std::fprintf(stderr, "\rsimulate: scan %zu/%zu (%.1f %%), %.1f scans/s, eta %s   ", k + 1, n,
                   100.0 * static_cast<double>(k + 1) / static_cast<double>(n), rate,
                   formatSeconds(static_cast<double>(n - k - 1) / rate).c_str());
      std::fflush(stderr);
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");
  if (bag) bag->close();
  if (kitti) kitti->finish();
  writeTumPoses(o.out + "/ground_truth_tum.txt", stamps, truth);
  writeKittiPoses(o.out + "/ground_truth_kitti.txt", truth, true);
  writeTumPoses(o.out + "/odometry_tum.txt", stamps, odom);
  // Revisits: scans within 5 m of a scan at least 30 s earlier.
  const std::size_t min_sep = static_cast<std::size_t>(std::lround(30.0 * lidar.rate_hz));
  const std::vector<Revisit> revisits = findRevisits(truth, 5.0, min_sep);
  std::vector<int> same(n, 0), opposite(n, 0);
  for (const Revisit& r : revisits) {
    (r.yaw_difference < 45.0 ? same : opposite)[r.query] = 1;
  }
  int same_n = 0, opposite_n = 0, any_n = 0;
  for (std::size_t k = 0; k < n; ++k) {
    same_n += same[k];
    opposite_n += opposite[k];
    any_n += (same[k] | opposite[k]);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  nlohmann::json j;
  j["sensor"] = lidar.name;
  j["route"] = config.route.name;
  j["hand_held"] = config.route.hand_held;
  j["seed"] = o.seed;
  j["scans"] = n;
  j["rate_hz"] = lidar.rate_hz;
  j["start_time"] = stamps.empty() ? 0.0 : stamps.front();
  j["duration_s"] = static_cast<double>(n) / lidar.rate_hz;
  j["length_m"] = seq.trajectory().length();
  j["topic"] = lidar.topic;
  j["frame_id"] = lidar.frame_id;
  j["odom_frame"] = "odom";
  j["moving_cars"] = o.traffic;
  j["valid_fraction_mean"] = n ? valid_sum / static_cast<double>(n) : 0.0;
  j["revisits"] = {{"radius_m", 5.0},
                   {"min_separation_scans", min_sep},
                   {"scans_with_revisit", any_n},
                   {"same_direction", same_n},
                   {"opposite_direction", opposite_n}};
  j["files"] = {{"ground_truth_tum", o.out + "/ground_truth_tum.txt"},
                {"ground_truth_kitti", o.out + "/ground_truth_kitti.txt"},
                {"odometry_tum", o.out + "/odometry_tum.txt"}};
  if (bag) j["files"]["bag"] = bag_path;
  if (kitti) j["files"]["kitti_sequence"] = kitti->sequenceDir();
  j["time_s"] = seconds;
  j["scans_per_second"] = seconds > 0.0 ? static_cast<double>(n) / seconds : 0.0;
  const std::string text = j.dump(2) + "\n";
  writeFileAtomic(o.out + "/summary.json", std::vector<uint8_t>(text.begin(), text.end()));
  if (o.json) {
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "simulated " << n << " " << lidar.name << " scans (" << config.route.name << ", "
              << static_cast<int>(seq.trajectory().length()) << " m, " << any_n
              << " scans revisit a place: " << same_n << " same direction, " << opposite_n
              << " opposite) in " << formatSeconds(seconds) << ", written to " << o.out << "\n";
  }
}

}  // namespace

void addSimulateCommand(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Simulate a LiDAR drive through a procedural town: bag + exact ground truth");
  std::string sensors, routes;
  for (const auto& s : lidarPresetNames()) sensors += (sensors.empty() ? "" : ", ") + s;
  for (const auto& r : routeNames()) routes += (routes.empty() ? "" : ", ") + r;
  cmd->add_option("--sensor", o->sensor, "Simulated sensor: " + sensors)->default_val("os1-64");
  auto* route =
      cmd->add_option("--route", o->route, "Built-in route: " + routes)->default_val("town");
  auto* file = cmd->add_option("--route-file", o->route_file,
                               "Route file (lines: node I J [OFFSET], speed, offset, handheld)")
                   ->check(CLI::ExistingFile);
  route->excludes(file);
  cmd->add_option("--seed", o->seed, "Seed of the town, the noise and the traffic")->default_val(1);
  cmd->add_option("--out,-o", o->out, "Output folder")->required();
  cmd->add_option("--scans", o->max_scans, "Stop after this many scans (0 = whole route)")
      ->default_val(0);
  cmd->add_option("--traffic", o->traffic, "Moving cars")
      ->default_val(0)
      ->check(CLI::Range(0, 500));
  cmd->add_option("--blocks", o->blocks, "Town size: blocks per side (routes need >= 4)")
      ->default_val(4)
      ->check(CLI::Range(4, 40));
  cmd->add_option("--speed", o->speed, "Cruise speed, m/s (default: the route's)")
      ->check(CLI::Range(0.0, 40.0));
  cmd->add_flag("--hand-held", o->hand_held,
                "Walk the route on the sidewalk with roll/pitch wobble");
  cmd->add_flag("--kitti", o->kitti, "Also write a KITTI-style sequence folder (out/kitti)");
  cmd->add_flag("--no-bag", o->no_bag, "Do not write the bag");
  cmd->add_flag("--no-distortion", o->no_distortion,
                "Cast a whole scan from one pose (its points all have time 0)");
  cmd->add_flag("--no-noise", o->no_noise, "Exact ranges and intensities");
  cmd->add_flag(
      "--organize-cloud", o->organize_cloud,
      "Velodyne sensors: velodyne_pointcloud's organised layout (organize_cloud:=true): a "
      "row per firing, a column per beam, NaN where a beam had no return");
  cmd->add_option("--odometry-noise", o->odometry_noise,
                  "Noisy odometry: translation std, m per sqrt(m) travelled (yaw: 5x in degrees)")
      ->default_val(0.01)
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_option("--compression", o->compression, "Bag compression")
      ->default_val("lz4")
      ->check(CLI::IsMember({"none", "lz4", "bz2"}));
  cmd->add_flag("--json", o->json, "Print the summary as one JSON line");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress line");
  cmd->callback([o]() { runSimulate(*o); });
}

}  // namespace tools
}  // namespace ilc
