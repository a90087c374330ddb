// `ilc detect`: the detector on any recording, without ground truth, as the nodelet runs it: every
// scan queried, then kept as a keyframe; closures.csv for a backend, and with poses (--odometry,
// --odometry-topic or --tf-frame) the pose graph (g2o) and the trajectory the reference backend
// makes of the closures. With --database the keyframes persist (or continue a database) exactly
// as in the nodelet, including the memory fallback when the database stops taking writes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bag_io.h"
#include "commands.h"
#include "input_loader.h"
#include "intensity_loop_closure/backend/closure_graph.h"
#include "intensity_loop_closure/common/statistics.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "keyframe_options.h"
#include "local_map_run.h"

namespace ilc {
namespace tools {
namespace {

struct DetectOptions {
  std::string input;
  std::string topic;
  std::string sensor;
  std::string config;
  std::string database;
  bool read_only = false;
  bool no_deskew = false;            ///< leave the scans as measured even with --odometry
  std::string local_map = "preset";  ///< "preset", "on" or "off": keyframe images from a local map
  std::string odometry;              ///< TUM file of the poses the scans come with ("" = none)
  std::string odometry_topic;        ///< nav_msgs/Odometry topic of the bag ("" = none)
  std::string tf_frame;              ///< the bag's tf: poses of the scans' frame in this frame
  double stamp_tolerance = 0.05;
  double rate = 10.0;  ///< Hz, for inputs without stamps (KITTI .bin, PCD)
  int exclusion_window = -1;
  KeyframeOptions keyframes;
  std::size_t max_scans = 0;
  std::string out;
  bool json = false;
  bool quiet = false;
};

void writePose(std::ostream& out, const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  out << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
      << ' ' << q.w();
}

void writeTum(const std::string& path,
              const std::vector<std::pair<double, Eigen::Isometry3d>>& poses) {
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> trajectory;
  for (const auto& [stamp, pose] : poses) {
    stamps.push_back(stamp);
    trajectory.push_back(pose);
  }
  writeTumPoses(path, stamps, trajectory);
}

/// The upper triangle of g2o's information matrix for EDGE_SE3:QUAT. g2o's rotation error is
/// the quaternion's vector part, about half the rotation angle, so the information of the
/// rotation block (ours: roll, pitch, yaw in radians) is scaled by 2 per axis.
void writeG2oInformation(std::ostream& out, const Eigen::Matrix<double, 6, 6>& covariance) {
  Eigen::Matrix<double, 6, 6> symmetric = 0.5 * (covariance + covariance.transpose());
  Eigen::Matrix<double, 6, 6> info = symmetric.inverse();
  const Eigen::Matrix<double, 6, 1> scale =
      (Eigen::Matrix<double, 6, 1>() << 1, 1, 1, 2, 2, 2).finished();
  info = scale.asDiagonal() * info * scale.asDiagonal();
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) out << ' ' << info(i, j);
  }
}

/// The pose graph of the keyframes (odometry edges between consecutive ones, loop edges) in
/// g2o's format: VERTEX_SE3:QUAT id x y z qx qy qz qw, EDGE_SE3:QUAT a b (pose of b in a) info.
void writeG2o(const std::string& path,
              const std::vector<std::pair<uint64_t, Eigen::Isometry3d>>& keyframes,
              const std::vector<LoopClosure>& closures, const OdometryNoise& noise) {
  std::ofstream out(path);
  out << std::setprecision(9);
  for (const auto& [id, pose] : keyframes) {
    out << "VERTEX_SE3:QUAT " << id << ' ';
    writePose(out, pose);
    out << '\n';
  }
  if (!keyframes.empty()) out << "FIX " << keyframes.front().first << '\n';
  for (std::size_t i = 1; i < keyframes.size(); ++i) {
    const Eigen::Isometry3d motion = keyframes[i - 1].second.inverse() * keyframes[i].second;
    out << "EDGE_SE3:QUAT " << keyframes[i - 1].first << ' ' << keyframes[i].first << ' ';
    writePose(out, motion);
    writeG2oInformation(out, odometryCovariance(motion, noise));
    out << '\n';
  }
  for (const LoopClosure& c : closures) {
    out << "EDGE_SE3:QUAT " << c.match_id << ' ' << c.query_id << ' ';
    writePose(out, c.transform);
    writeG2oInformation(out, c.covariance);
    out << '\n';
  }
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
}

/// Where the scans' poses come from: a pose track of the sensor frame (--odometry's TUM file,
/// or the bag's --odometry-topic, moved to the scans' frame by the bag's tf when its child frame
/// is another), taken as associatePose() and sweepMotion() say; or the bag's tf (--tf-frame),
/// looked up as the nodelet looks up its tf buffer.
class ScanPoses {
 public:
  explicit ScanPoses(const DetectOptions& o) : o_(o) {
    const int sources = (o.odometry.empty() ? 0 : 1) + (o.odometry_topic.empty() ? 0 : 1) +
                        (o.tf_frame.empty() ? 0 : 1);
    if (sources > 1) {
      throw std::invalid_argument(
          "--odometry, --odometry-topic and --tf-frame are three sources of the scans' poses: "
          "give one");
    }
    if ((!o.odometry_topic.empty() || !o.tf_frame.empty()) && !isBagPath(o.input)) {
      throw std::invalid_argument(
          std::string(o.tf_frame.empty() ? "--odometry-topic" : "--tf-frame") +
          " reads the poses from the bag, and '" + o.input +
          "' is not a .bag (give --odometry with a TUM file)");
    }
    if (!o.odometry.empty()) {
      track_ = sortedByStamp(readGroundTruth(o.odometry, PoseFormat::kTum));
      source_ = "TUM file " + o.odometry;
    }
    if (!o.tf_frame.empty()) {
      tf_ = openBagTf(o.input);
      source_ = "the bag's tf in '" + o.tf_frame + "'";
    }
  }

  bool enabled() const { return !o_.odometry.empty() || !o_.odometry_topic.empty() || tf_; }

  /// Before the first scan: the odometry topic's poses, in the scans' frame @p frame.
  void start(const std::string& frame, double stamp) {
    if (o_.odometry_topic.empty()) return;
    const BagOdometryTrack odometry = readBagOdometryTopic(o_.input, o_.odometry_topic);
    odometry_left_out_ = odometry.left_out;
    source_ = "odometry topic " + o_.odometry_topic + " (" + odometry.child_frame_id + " in " +
              odometry.frame_id + ")";
    Eigen::Isometry3d extrinsic = Eigen::Isometry3d::Identity();  // scans' frame in the child's
    if (!odometry.child_frame_id.empty() && odometry.child_frame_id != frame) {
      // The sensor's mounting from the bag's tf (static in practice), at the first scan.
      const std::unique_ptr<BagTf> tf = openBagTf(o_.input);
      std::string why;
      const std::optional<Eigen::Isometry3d> mount =
          tf->lookup(odometry.child_frame_id, frame, stamp, &why);
      if (!mount) {
        throw std::runtime_error("odometry topic '" + o_.odometry_topic + "' gives the pose of '" +
                                 odometry.child_frame_id + "', the scans are in '" + frame +
                                 "', and the bag's tf does not relate them (" + why + ")");
      }
      extrinsic = *mount;
      source_ += ", scans' frame " + frame + " by the bag's tf";
    }
    std::vector<StampedPose> poses = odometry.poses;
    for (StampedPose& p : poses) p.pose = p.pose * extrinsic;
    track_ = sortedByStamp(std::move(poses));
  }

  /// The sensor's motion over the sweep that starts at @p t.
  std::optional<SweepMotion> sweep(const std::string& frame, double t, double period) {
    if (!tf_) return sweepMotion(track_, t, period, o_.stamp_tolerance);
    // The nodelet's rule: the pose at the end of the sweep, else constant velocity from the
    // previous scan's pose.
    const std::optional<Eigen::Isometry3d> a = lookup(frame, t, false);
    if (!a) return std::nullopt;
    std::optional<SweepMotion> motion;
    if (const std::optional<Eigen::Isometry3d> b = lookup(frame, t + period, false)) {
      motion = SweepMotion::between(*a, t, *b, t + period);
    } else if (last_ && t - last_->first > 1e-3 && t - last_->first <= 3.0 * period) {
      motion = SweepMotion::between(last_->second, last_->first, *a, t);
    }
    last_ = std::make_pair(t, *a);
    return motion;
  }

  /// The scan's pose at @p t (counted in counts()).
  std::optional<Eigen::Isometry3d> at(const std::string& frame, double t) {
    if (!tf_) return associatePose(track_, t, o_.stamp_tolerance, counts_);
    return lookup(frame, t, true);
  }

  const PoseAssociation& counts() const { return counts_; }

  nlohmann::json summary() const {
    nlohmann::json j = {{"source", source_},
                        {"scans_with_pose", counts_.exact + counts_.interpolated + counts_.nearest},
                        {"scans_without_pose", counts_.missing}};
    if (tf_) {
      j["last_tf_error"] = last_tf_error_;
    } else {
      j["exact"] = counts_.exact;
      j["interpolated"] = counts_.interpolated;
      j["nearest"] = counts_.nearest;
      j["max_offset_s"] = counts_.max_offset;
    }
    if (!o_.odometry_topic.empty()) j["odometry_messages_left_out"] = odometry_left_out_;
    return j;
  }

 private:
  std::optional<Eigen::Isometry3d> lookup(const std::string& frame, double t, bool count) {
    std::string why;
    std::optional<Eigen::Isometry3d> pose = tf_->lookup(o_.tf_frame, frame, t, &why);
    if (count) {
      if (pose) {
        ++counts_.exact;
      } else {
        ++counts_.missing;
        if (last_tf_error_.empty() && !o_.quiet) {
          std::ostringstream line;
          line << "ilc detect: tf: no pose of '" << frame << "' in '" << o_.tf_frame << "' at "
               << std::fixed << std::setprecision(3) << t << " (" << why
               << "); such scans get no pose (counted in summary.json)\n";
          std::cerr << line.str();
        }
        last_tf_error_ = why;
      }
    }
    return pose;
  }

  const DetectOptions& o_;
  std::vector<StampedPose> track_;
  std::unique_ptr<BagTf> tf_;
  std::string source_ = "none";
  PoseAssociation counts_;
  std::optional<std::pair<double, Eigen::Isometry3d>> last_;  // tf: the last sweep start's pose
  std::string last_tf_error_;
  std::size_t odometry_left_out_ = 0;
};

void runDetect(DetectOptions o) {
  DetectorSettings settings = loadDetectorSettings(o.config);
  if (o.sensor.empty() && !o.config.empty() && settings.sensor_given) {
    o.sensor = settings.preset.name;
  }
  LoopDetectorConfig config = settings.detector;
  config.database_dir = o.database;
  config.read_only = o.read_only;
  if (o.read_only && o.database.empty()) {
    throw std::invalid_argument("--read-only needs --database (a database to localise against)");
  }
  if (o.exclusion_window >= 0) config.exclusion_window = o.exclusion_window;
  applyKeyframeOptions(o.keyframes, config);
  if (o.no_deskew) config.deskew.enabled = false;
  std::filesystem::create_directories(o.out);

  ScanPoses poses(o);

  const std::string csv_path = o.out + "/closures.csv";
  std::ofstream csv(csv_path);
  csv << "query_id,query_stamp,query_session,match_id,match_stamp,match_session,score,matches,"
         "inliers,rmse,x,y,z,qx,qy,qz,qw,persisted";
  const char* axes[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) csv << ",cov_" << axes[i] << "_" << axes[j];
  }
  csv << '\n' << std::setprecision(9);

  std::unique_ptr<LoopDetector> detector;
  std::vector<std::string> warnings;
  const std::size_t total = countScans(o.input, o.topic);
  const std::size_t planned = o.max_scans > 0 ? std::min(total, o.max_scans) : total;
  Progress progress("detecting", !o.quiet);
  std::size_t scans = 0, rejected = 0, kept = 0, persisted = 0;
  std::size_t with_closure = 0;
  std::vector<double> total_ms;
  std::vector<LoopClosure> closures;
  std::vector<std::pair<uint64_t, Eigen::Isometry3d>> keyframe_poses;
  std::vector<std::pair<double, Eigen::Isometry3d>> keyframe_tum;
  std::string sensor;
  ClosureGraph graph;
  bool stamps_synthetic = false;
  std::map<std::string, std::size_t> deskew_outcomes;
  DeskewedScan deskewed;
  std::optional<LocalMapRun> local_map;  // sparse sensors: keyframe images from the last scans
  forEachScan(o.input, o.topic, o.sensor, o.max_scans, [&](LoadedScan& scan, std::size_t i) {
    if (!detector) {
      config.projection = scan.preset.projection;
      sensor = scan.preset.name;
      poses.start(scan.frame_id, scan.stamp);
      local_map.emplace(localMapChoice(scan.preset.local_map, o.local_map), scan.preset.projection);
      detector = std::make_unique<LoopDetector>(
          config,
          [&](const std::string& line) {
            if (!o.quiet) std::cerr << "ilc detect: " << line << "\n";
          },
          [&](const std::string& line) {
            warnings.push_back(line);
            std::cerr << "ilc detect: warning: " << line << "\n";
          });
    }
    // KITTI scans and PCD files have no stamps: the sensor's rate gives them.
    if (i == 0) stamps_synthetic = scan.stamp == 0.0;
    const double scan_stamp = stamps_synthetic ? static_cast<double>(i) / o.rate : scan.stamp;
    // A keyframe is taken at the start of its sweep, deskewed to it when the odometry gives the
    // motion over the sweep (deskew.h).
    const PointView view = scan.points.view();
    const double start = scan_stamp + sweepReferenceOffset(view, config.deskew);
    std::optional<SweepMotion> motion;
    if (poses.enabled()) motion = poses.sweep(scan.frame_id, start, config.deskew.sweep_period);
    deskew(view, motion, config.deskew, deskewed);  // its arrays reused scan after scan
    ++deskew_outcomes[toString(deskewed.outcome)];
    const double stamp = scan_stamp + deskewed.reference_offset;
    std::optional<Eigen::Isometry3d> pose;
    if (poses.enabled()) pose = poses.at(scan.frame_id, stamp);
    ++scans;
    if (detector->frameId() != scan.frame_id) detector->setFrameId(scan.frame_id);
    DetectionResult r;
    try {
      if (local_map->enabled()) {
        const double ms = local_map->add(deskewed.view, stamp, pose);
        r = detector->processPanorama(local_map->panorama(), stamp, pose);
        r.timings.projection_ms = ms;
        r.timings.total_ms += ms;
      } else {
        r = detector->process(deskewed.view, stamp, pose);
      }
    } catch (const std::invalid_argument& e) {
      ++rejected;
      std::cerr << "ilc detect: rejected " << scan.source << ": " << e.what() << "\n";
      return;
    }
    total_ms.push_back(r.timings.total_ms);
    if (r.inserted) {
      ++kept;
      if (pose) {
        keyframe_poses.emplace_back(r.keyframe_id, *pose);
        keyframe_tum.emplace_back(stamp, *pose);
        graph.addKeyframe(r.keyframe_id, stamp, *pose);
      }
    }
    if (r.persisted) ++persisted;
    if (!r.loop_closures.empty()) ++with_closure;
    for (const LoopClosure& c : r.loop_closures) {
      csv << c.query_id << ',' << std::fixed << std::setprecision(6) << c.query_stamp << ','
          << c.query_session << ',' << c.match_id << ',' << c.match_stamp << ','
          << std::defaultfloat << std::setprecision(9) << c.match_session << ',' << c.score << ','
          << c.matches << ',' << c.inliers << ',' << c.rmse;
      const Eigen::Quaterniond q(c.transform.linear());
      const Eigen::Vector3d t = c.transform.translation();
      csv << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.x() << ',' << q.y() << ','
          << q.z() << ',' << q.w() << ',' << (r.persisted ? 1 : 0);
      for (int a = 0; a < 6; ++a) {
        for (int b = a; b < 6; ++b) csv << ',' << c.covariance(a, b);
      }
      csv << '\n';
      closures.push_back(c);
      if (c.verified) graph.addClosure(c.query_id, c.match_id, c.transform, c.covariance);
    }
    progress.update(planned > 0 ? static_cast<double>(i + 1) / static_cast<double>(planned) : 1.0,
                    std::to_string(closures.size()) + " closures");
  });
  progress.finish();
  csv.close();
  if (!csv) throw std::runtime_error("cannot write '" + csv_path + "'");
  if (!detector) throw std::runtime_error("'" + o.input + "' holds no scan");

  const DetectorStatus status = detector->status();
  nlohmann::json j;
  j["input"] = o.input;
  j["sensor"] = sensor;
  j["extractor"] = detector->extractorName();
  j["index"] = toString(config.index);
  j["scans"] = scans;
  j["rejected"] = rejected;
  j["keyframes_kept"] = kept;
  j["keyframe_policy"] = {{"min_distance_m", config.keyframe.min_distance},
                          {"min_rotation_deg", config.keyframe.min_rotation_deg},
                          {"max_interval_s", config.keyframe.max_interval},
                          {"query_all", config.keyframe.query_all},
                          {"max_closures", config.keyframe.max_closures},
                          {"closure_order", toString(config.closure_order)},
                          {"place",
                           {{"radius_m", config.place.radius},
                            {"keyframes", config.place.keyframes},
                            {"min_interval_s", config.place.min_interval}}},
                          {"retarget_radius_m", config.retarget_radius},
                          {"max_closure_distance_m", config.max_closure_distance},
                          {"non_keyframes", status.non_keyframes},
                          {"promoted", status.keyframes_promoted},
                          {"closures_handed_on", status.closures_handed_on},
                          {"closures_retargeted", status.closures_retargeted},
                          {"closures_suppressed", status.closures_suppressed}};
  j["scans_with_closure"] = with_closure;
  j["closures"] = closures.size();
  j["stamps"] = stamps_synthetic ? "from --rate (the input has none)" : "the input's";
  j["deskew"] = {{"enabled", config.deskew.enabled},
                 {"reference", "start of the sweep"},
                 {"outcomes", deskew_outcomes}};
  j["poses"] = poses.summary();
  j["local_map"] = local_map->summary(poses.enabled() ? "the scans' poses"
                                                      : "none (every keyframe from its own scan)");
  j["median_ms"] = total_ms.empty() ? 0.0 : quantile(total_ms, 0.5);
  j["p95_ms"] = total_ms.empty() ? 0.0 : quantile(total_ms, 0.95);
  nlohmann::json db;
  db["directory"] = o.database;
  db["read_only"] = o.read_only;
  db["session"] = status.session;
  db["keyframes"] = status.keyframes;
  db["persisted_this_run"] = persisted;
  db["unpersisted_keyframes"] = status.unpersisted_keyframes;
  db["dropped_keyframes"] = status.dropped_keyframes;
  db["persist_failures"] = status.persist_failures;
  db["last_persist_error"] = status.last_persist_error;
  j["database"] = db;
  if (poses.enabled()) {
    j["keyframes_without_pose"] = poses.counts().missing;
    writeTum(o.out + "/keyframes_tum.txt", keyframe_tum);
    writeG2o(o.out + "/graph.g2o", keyframe_poses, closures, OdometryNoise{});
    if (graph.counts().keyframes > 1) {
      const PoseGraphSummary s = graph.optimise();
      writeTum(o.out + "/optimised_tum.txt", graph.path());
      j["backend"] = {{"keyframes", graph.counts().keyframes},
                      {"loop_edges", s.loop_edges},
                      {"loop_edges_downweighted", s.loop_edges_downweighted},
                      {"closures_to_keyframes_without_pose", graph.counts().unknown_keyframes},
                      {"converged", s.converged},
                      {"solve_ms", s.solve_ms}};
    }
  }
  detector.reset();  // writes the held keyframes and the snapshot, or says what was not written
  j["warnings"] = warnings;
  {
    std::ofstream out(o.out + "/summary.json");
    out << j.dump(2) << "\n";
    if (!out) throw std::runtime_error("cannot write '" + o.out + "/summary.json'");
  }
  if (o.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << o.input << " (" << sensor << ", " << j["extractor"].get<std::string>() << " + "
            << j["index"].get<std::string>() << "): " << scans
            << (scans == 1 ? " scan, " : " scans, ") << with_closure << " with a loop closure, "
            << closures.size() << " closures; median " << std::setprecision(3)
            << j["median_ms"].get<double>() << " ms per scan\n";
  if (!o.database.empty()) {
    std::cout << "database " << o.database << ", session " << status.session << ": " << persisted
              << " of the " << kept << " keyframes of this run written";
    if (status.unpersisted_keyframes > 0) {
      std::cout << "; " << status.unpersisted_keyframes
                << " were not (the database took no more writes: see the warnings)";
    }
    if (status.dropped_keyframes > 0) {
      std::cout << "; " << status.dropped_keyframes
                << " scans were queried but not kept (memory_fallback_keyframes)";
    }
    std::cout << "\n";
  }
  std::cout << "wrote " << o.out << "/closures.csv"
            << (poses.enabled() ? ", keyframes_tum.txt, graph.g2o, optimised_tum.txt" : "")
            << " and summary.json\n";
}

}  // namespace

void addDetectCommand(CLI::App& app) {
  auto o = std::make_shared<DetectOptions>();
  CLI::App* cmd = app.add_subcommand(
      "detect",
      "Run the detector over a recording (no ground truth needed) and write its loop closures");
  cmd->add_option("input", o->input,
                  "A .bag, a KITTI sequence folder (velodyne/*.bin) or one scan file")
      ->required();
  cmd->add_option("--topic", o->topic, "Bag topic (default: the bag's PointCloud2 topic)");
  cmd->add_option("--sensor", o->sensor,
                  "Sensor preset name or YAML file (default: the configuration's, else guessed "
                  "from the cloud)");
  cmd->add_option("--config", o->config,
                  "Detector configuration YAML (default: the package's config/loop_closure.yaml)");
  cmd->add_option("--database", o->database,
                  "Keep the keyframes in a persistent database in DIR, or continue the one there "
                  "(default: in memory)");
  cmd->add_flag("--no-deskew", o->no_deskew,
                "With poses: leave the scans as measured instead of moving every point to "
                "the start of its sweep (deskew: in the configuration)");
  cmd->add_option("--local-map", o->local_map,
                  "Keyframe images from a local map of the last scans, registered by the poses "
                  "(local_map: in the sensor preset, on for the VLP-16): preset, on or off")
      ->check(CLI::IsMember({"preset", "on", "off"}));
  cmd->add_flag("--read-only", o->read_only,
                "Query the --database without adding keyframes (localisation against a map)");
  cmd->add_option("--odometry", o->odometry,
                  "TUM file of the poses the scans come with (odometry): keyframes get poses, "
                  "and graph.g2o / optimised_tum.txt are written");
  cmd->add_option("--odometry-topic", o->odometry_topic,
                  "The bag's nav_msgs/Odometry topic as the poses (as --odometry; its child frame "
                  "moved to the scans' frame by the bag's tf when they differ)");
  cmd->add_option("--tf-frame", o->tf_frame,
                  "The bag's tf as the poses: the scans' frame in this fixed frame (e.g. odom), "
                  "looked up as the nodelet's fixed_frame");
  cmd->add_option("--stamp-tolerance", o->stamp_tolerance,
                  "Seconds between a scan's stamp and the odometry pose it takes (--odometry, "
                  "--odometry-topic; tf interpolates between any two of its transforms)")
      ->default_val(0.05)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--rate", o->rate, "Hz: stamps for inputs that have none (KITTI .bin, PCD)")
      ->default_val(10.0)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--exclusion-window", o->exclusion_window,
                  "Scans of the recent past that are no loop (default: the configuration's)")
      ->check(CLI::NonNegativeNumber);
  addKeyframeOptions(cmd, o->keyframes);
  cmd->add_option("--max-scans", o->max_scans, "Process at most this many scans (0 = all)")
      ->default_val(0);
  cmd->add_option("--out,-o", o->out, "Output folder")->required();
  cmd->add_flag("--json", o->json, "Print summary.json as one line");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress on stderr");
  cmd->callback([o]() { runDetect(*o); });
}

}  // namespace tools
}  // namespace ilc
