/// `ilc match A B`: one scan against another, through the detector's own extraction and
/// verification: the retrieval score, the descriptor pairs, the RANSAC inliers and the pose of
/// B's sensor frame in A's.
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "input_loader.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/image/local_map.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "local_map_run.h"

namespace ilc {
namespace tools {
namespace {

struct MatchOptions {
  InputSpec a;
  InputSpec b;
  std::string config;
  std::vector<double> velocity_a, velocity_b;  ///< vx,vy,wz or vx,vy,vz,wx,wy,wz (m/s, rad/s)
  std::string odometry_a, odometry_b;          ///< TUM poses of the scans of A's / B's input
  double stamp_tolerance = 0.05;
  std::string local_map = "preset";  ///< "preset", "on" or "off"
  bool json = false;
};

/// The motion of a scan's sweep from --velocity-a/-b (empty: none).
std::optional<SweepMotion> motionOf(const std::vector<double>& v, const std::string& name) {
  SweepMotion m;
  if (v.empty()) return std::nullopt;
  if (v.size() == 3) {
    m.linear = Eigen::Vector3d(v[0], v[1], 0.0);
    m.angular = Eigen::Vector3d(0.0, 0.0, v[2]);
  } else if (v.size() == 6) {
    m.linear = Eigen::Vector3d(v[0], v[1], v[2]);
    m.angular = Eigen::Vector3d(v[3], v[4], v[5]);
  } else {
    throw std::invalid_argument(name + " takes vx,vy,wz or vx,vy,vz,wx,wy,wz (m/s, rad/s), not " +
                                std::to_string(v.size()) + " values");
  }
  if (!m.linear.allFinite() || !m.angular.allFinite())
    throw std::invalid_argument(name + " must be finite");
  return m;
}

/// One side of the match: its scan deskewed, and its panorama (of the scan, or of the local
/// map of the scans up to it).
struct Side {
  LoadedScan scan;
  DeskewedScan deskewed;
  double stamp = 0.0;  ///< the keyframe's: the start of the sweep
  std::optional<Panorama> map_panorama;
  std::size_t map_scans = 0, map_points = 0;
  std::string map_note;
};

/// Loads scan @p spec, deskews it (with @p velocity, else with the odometry's motion) and, with
/// a local map, renders the map of the preset's last scans of the same bag topic up to it,
/// registered by the odometry.
Side loadSide(const InputSpec& spec, const std::vector<double>& velocity, const std::string& name,
              const std::string& odometry_file, const MatchOptions& o, const DeskewConfig& d) {
  std::vector<StampedPose> odometry;
  if (!odometry_file.empty())
    odometry = sortedByStamp(readGroundTruth(odometry_file, PoseFormat::kTum));
  const auto prepare = [&](const LoadedScan& scan, DeskewedScan& out) {
    const PointView view = scan.points.view();
    std::optional<SweepMotion> motion = motionOf(velocity, name);
    if (!motion && !odometry.empty()) {
      const double start = scan.stamp + sweepReferenceOffset(view, d);
      motion = sweepMotion(odometry, start, d.sweep_period, o.stamp_tolerance);
    }
    deskew(view, motion, d, out);
    return scan.stamp + out.reference_offset;
  };
  Side side;
  side.scan = loadScan(spec);
  side.stamp = prepare(side.scan, side.deskewed);
  const LocalMapConfig lc = localMapChoice(side.scan.preset.local_map, o.local_map);
  if (!lc.enabled) return side;
  LocalMap map(lc, side.scan.preset.projection);
  const bool bag = spec.path.size() > 4 && spec.path.compare(spec.path.size() - 4, 4, ".bag") == 0;
  PoseAssociation counts;
  const auto poseAt = [&](double t) -> std::optional<Eigen::Isometry3d> {
    if (odometry.empty()) return std::nullopt;
    return associatePose(odometry, t, o.stamp_tolerance, counts);
  };
  if (bag && !odometry.empty()) {
    // The scans before this one on the same topic, oldest first.
    const auto before = static_cast<std::size_t>(lc.scans - 1);
    const std::size_t first = spec.index >= before ? spec.index - before : 0;
    for (std::size_t k = first; k < spec.index; ++k) {
      InputSpec earlier = spec;
      earlier.index = k;
      const LoadedScan s = loadScan(earlier);
      DeskewedScan ds;
      const double t = prepare(s, ds);
      map.add(ds.view, t, poseAt(t));
    }
  }
  const LocalMapOutcome outcome = map.add(side.deskewed.view, side.stamp, poseAt(side.stamp));
  side.map_panorama = map.render();
  side.map_scans = map.scans();
  side.map_points = map.points();
  side.map_note = outcome == LocalMapOutcome::kNoPose
                      ? "no pose (--odometry): the map holds this scan alone"
                  : !bag ? "not a bag: the map holds this scan alone"
                         : toString(outcome);
  return side;
}

void runMatch(MatchOptions o) {
  DetectorSettings settings = loadDetectorSettings(o.config);
  // The sensor: --sensor, else that of a configuration given with --config, else guessed from
  // the clouds (the package's default configuration names os1-64 only as its default).
  if (o.a.sensor.empty() && !o.config.empty() && settings.sensor_given) {
    o.a.sensor = settings.preset.name;
  }
  if (o.b.sensor.empty()) o.b.sensor = o.a.sensor;
  // Each scan at the start of its sweep, deskewed there when its velocity or the odometry gives
  // the motion; a local map's panorama for sensors that form keyframes from one.
  const DeskewConfig& d = settings.detector.deskew;
  const Side sa = loadSide(o.a, o.velocity_a, "--velocity-a", o.odometry_a, o, d);
  const Side sb = loadSide(o.b, o.velocity_b, "--velocity-b",
                           o.odometry_b.empty() ? o.odometry_a : o.odometry_b, o, d);
  const LoadedScan& a = sa.scan;
  const LoadedScan& b = sb.scan;
  if (a.preset.name != b.preset.name) {
    throw std::invalid_argument("the scans need one sensor preset: A is " + a.preset.name +
                                ", B is " + b.preset.name + " (give --sensor)");
  }
  LoopDetectorConfig config = settings.detector;
  config.projection = a.preset.projection;
  config.database_dir.clear();
  config.read_only = false;
  config.exclusion_window = 0;
  LoopDetector detector(config);
  const DeskewedScan& da = sa.deskewed;
  const DeskewedScan& db = sb.deskewed;
  if (sa.map_panorama) {
    detector.processPanorama(*sa.map_panorama, sa.stamp);
  } else {
    detector.process(da.view, sa.stamp);
  }
  const DetectionResult r = sb.map_panorama
                                ? detector.comparePanorama(*sb.map_panorama, sb.stamp, 0)
                                : detector.compare(db.view, sb.stamp, 0);
  const LoopCandidate& c = r.candidates.at(0);
  const bool accepted = !r.loop_closures.empty();
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rmse = 0.0;
  if (accepted) {
    t = r.loop_closures[0].transform.matrix();
    covariance = r.loop_closures[0].covariance;
    rmse = r.loop_closures[0].rmse;
  }
  if (o.json) {
    nlohmann::json j;
    j["a"] = a.source;
    j["b"] = b.source;
    j["sensor"] = a.preset.name;
    j["extractor"] = detector.extractorName();
    j["index"] = toString(config.index);
    j["keypoints_a"] = detector.keyframe(0).descriptors.rows;
    j["keypoints_b"] = r.keypoints;
    j["accepted"] = accepted;
    j["score"] = c.score;
    j["matches"] = c.matches;
    j["inliers"] = c.inliers;
    j["reason"] = c.reason;
    j["rmse"] = rmse;
    j["icp_refined"] = accepted && r.loop_closures[0].icp_refined;
    j["icp_fitness"] = c.icp_fitness;
    j["source"] = accepted ? closureSource(r.loop_closures[0]) : "";
    j["from_bev"] = c.from_bev;
    if (accepted) {
      const LoopClosure& lc = r.loop_closures[0];
      j["bev_inliers"] = lc.bev_inliers;
      j["keypoint_overlap"] = lc.keypoint_overlap;
      j["rotation_sd_deg"] = lc.rotation_sd;
      j["height_spread_m"] = lc.geometry.height_spread;
      j["azimuth_span_deg"] = lc.geometry.azimuth_span_deg;
      j["line_spread_m"] = lc.geometry.line_spread;
      // Each inlier pair of panorama keypoints: B's (pixel x, y; point x, y, z in B's frame),
      // then A's, for seeing which structure carried the pose (none for a bird's-eye planar
      // closure, whose inliers are bird's-eye features).
      nlohmann::json pairs = nlohmann::json::array();
      const StoredKeyframe& ka = detector.keyframe(0);
      for (const auto& [q, m] : lc.bev_planar ? decltype(lc.inlier_pairs){} : lc.inlier_pairs) {
        const Keypoint& kb = r.features.keypoints.at(static_cast<std::size_t>(q));
        const auto mi = static_cast<std::size_t>(m);
        if (mi >= ka.pixels.size() || mi >= ka.points.size()) continue;
        pairs.push_back({kb.pixel.x, kb.pixel.y, kb.point.x, kb.point.y, kb.point.z,
                         ka.pixels[mi].x, ka.pixels[mi].y, ka.points[mi].x, ka.points[mi].y,
                         ka.points[mi].z});
      }
      j["inlier_pairs"] = pairs;
    }
    std::vector<double> rows;
    for (int i = 0; i < 4; ++i) {
      for (int k = 0; k < 4; ++k) rows.push_back(t(i, k));
    }
    j["transform"] = rows;  // row-major: pose of B's sensor frame in A's sensor frame
    std::vector<double> cov(covariance.data(), covariance.data() + 36);  // symmetric
    j["covariance"] = cov;
    j["time_ms"] = r.timings.total_ms;
    j["deskew_a"] = toString(da.outcome);
    j["deskew_b"] = toString(db.outcome);
    for (const auto& [key, side] :
         {std::make_pair("local_map_a", &sa), std::make_pair("local_map_b", &sb)}) {
      if (!side->map_panorama) {
        j[key] = {{"enabled", false}};
        continue;
      }
      j[key] = {{"enabled", true},
                {"scans", side->map_scans},
                {"points", side->map_points},
                {"note", side->map_note}};
    }
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << b.source << " against " << a.source << " (" << detector.extractorName() << ", "
            << toString(config.index) << "): score " << c.score << ", " << c.matches
            << " descriptor pairs, " << c.inliers
            << " inliers: " << (accepted ? "accepted" : "rejected (" + c.reason + ")") << "\n";
  if (accepted) {
    const Eigen::Vector3d xyz = t.block<3, 1>(0, 3);
    const double yaw = std::atan2(t(1, 0), t(0, 0)) * 180.0 / M_PI;
    std::cout << "B in A: x " << xyz.x() << " m, y " << xyz.y() << " m, z " << xyz.z() << " m, yaw "
              << yaw << " deg, rmse " << rmse << " m\n";
  }
  if (sa.map_panorama || sb.map_panorama) {
    std::cout << "local maps: A " << sa.map_scans << " scans (" << sa.map_note << "), B "
              << sb.map_scans << " scans (" << sb.map_note << ")\n";
  }
  if (!o.velocity_a.empty() || !o.velocity_b.empty() || !o.odometry_a.empty()) {
    std::cout << "deskew: A " << toString(da.outcome) << ", B " << toString(db.outcome)
              << " (poses at the start of each sweep)\n";
  }
  std::cout << "time " << r.timings.total_ms << " ms (extraction " << r.timings.extraction_ms
            << ", verification " << r.timings.verification_ms << ")\n";
}

}  // namespace

void addMatchCommand(CLI::App& app) {
  auto o = std::make_shared<MatchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "match", "Match scan B against scan A: score, descriptor pairs, inliers, pose of B in A");
  cmd->add_option("a", o->a.path, "Scan A: .bag, .bin (KITTI), .pcd or 'synthetic'")->required();
  cmd->add_option("b", o->b.path, "Scan B (same kinds)")->required();
  cmd->add_option("--topic", o->a.topic, "Bag topic (default: the bag's PointCloud2 topic)");
  cmd->add_option("--index-a", o->a.index, "Which cloud of A's bag topic, from 0")->default_val(0);
  cmd->add_option("--index-b", o->b.index, "Which cloud of B's bag topic, from 0")->default_val(0);
  cmd->add_option("--sensor", o->a.sensor,
                  "Sensor preset or YAML file (default: the configuration's, else guessed)");
  cmd->add_option("--config", o->config,
                  "Detector configuration (default: the package's config/loop_closure.yaml)");
  cmd->add_option("--velocity-a", o->velocity_a,
                  "Scan A's velocity over its sweep, in its sensor frame: vx,vy,wz or "
                  "vx,vy,vz,wx,wy,wz (m/s, rad/s); A is deskewed to the start of its sweep")
      ->delimiter(',');
  cmd->add_option("--velocity-b", o->velocity_b, "Same for scan B")->delimiter(',');
  cmd->add_option("--odometry", o->odometry_a,
                  "TUM poses of the scans of A's input (and of B's, without --odometry-b): the "
                  "motion over each sweep, and the local map of sparse sensors (local_map: in "
                  "the sensor preset), formed from the scans of the bag topic up to A or B")
      ->check(CLI::ExistingFile);
  cmd->add_option("--odometry-b", o->odometry_b, "TUM poses of the scans of B's input")
      ->check(CLI::ExistingFile);
  cmd->add_option("--stamp-tolerance", o->stamp_tolerance,
                  "Seconds between a scan's stamp and the odometry pose it takes")
      ->default_val(0.05)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--local-map", o->local_map,
                  "Keyframe images from a local map: preset (on for the VLP-16), on "
                  "or off")
      ->check(CLI::IsMember({"preset", "on", "off"}));
  cmd->add_flag("--json", o->json, "Print one JSON object");
  cmd->callback([o]() {
    MatchOptions options = *o;
    options.b.topic = options.a.topic;
    options.b.sensor = options.a.sensor;
    runMatch(options);
  });
}

}  // namespace tools
}  // namespace ilc
