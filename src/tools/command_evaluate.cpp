// `ilc evaluate`: the paper's offline evaluation (Sec. V) of one detector configuration or of the
// paper's five, on a bag with a ground-truth file or on a KITTI odometry sequence. Scans are read
// once, in order, projected once and given to every configuration; vocabularies are read from a
// folder or trained on scans kept out of the evaluation. Writes summary.json, queries.csv,
// pr_curves.csv and trajectory.csv (scripts/plot_evaluation.py draws them).
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "input_loader.h"
#include "intensity_loop_closure/backend/pose_graph.h"
#include "intensity_loop_closure/common/statistics.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "intensity_loop_closure/eval/detector_evaluation.h"
#include "intensity_loop_closure/eval/evaluation.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/eval/trajectory_error.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "keyframe_options.h"
#include "local_map_run.h"

namespace ilc {
namespace tools {
namespace {

struct EvaluateOptions {
  std::string input;
  std::string topic;
  std::string sensor;
  std::string ground_truth;
  std::string gt_format;  ///< "" = tum for bags, kitti for KITTI folders
  std::string times;
  std::string odometry;              ///< TUM file of the odometry the scans come with ("" = none)
  bool no_deskew = false;            ///< leave the scans as measured even with --odometry
  std::string local_map = "preset";  ///< "preset", "on" or "off": keyframe images from a local map
  OdometryNoise odometry_noise;
  PoseGraphConfig backend;
  double stamp_tolerance = 0.05;
  double stamp_offset = 0.0;  ///< seconds from a scan's stamp to the time its pose is taken at
  std::string config;
  std::string sweep;
  std::string vocabulary_dir;
  double train_split = 0.0;
  std::string train_input;
  std::size_t train_max = 3000;
  int voc_k = 10;
  int voc_levels = 5;
  std::size_t voc_min_split = 50;
  std::size_t voc_max_descriptors = 0;
  double gt_distance = 5.0;
  RevisitCategoryConfig categories;
  int exclusion_window = -1;  ///< -1 = the configuration's
  KeyframeOptions keyframes;  ///< unset = the configuration's
  std::size_t max_scans = 0;
  std::string database;
  std::string model;
  std::string out;
  bool json = false;
  bool quiet = false;
};

bool isDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool isFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// A KITTI odometry sequence folder: its scans, times, calibration and poses.
struct KittiSequence {
  std::string dir;    ///< the folder holding velodyne/
  std::string times;  ///< times.txt
  std::string calib;  ///< calib.txt ("" = none: the poses are of the LiDAR)
  std::string poses;  ///< poses: DIR/poses.txt or ROOT/poses/NN.txt
};

KittiSequence findKittiSequence(const std::string& input, const std::string& ground_truth) {
  KittiSequence k;
  k.dir = input;
  while (k.dir.size() > 1 && k.dir.back() == '/') k.dir.pop_back();
  if (std::filesystem::path(k.dir).filename() == "velodyne")
    k.dir = std::filesystem::path(k.dir).parent_path().string();
  k.times = k.dir + "/times.txt";
  if (!isFile(k.times)) throw std::runtime_error("KITTI sequence '" + k.dir + "' has no times.txt");
  if (isFile(k.dir + "/calib.txt")) k.calib = k.dir + "/calib.txt";
  if (!ground_truth.empty()) {
    k.poses = ground_truth;
  } else {
    // KITTI's layout: ROOT/sequences/NN and ROOT/poses/NN.txt; the simulator also writes
    // sequences/NN/poses.txt.
    const std::filesystem::path seq(k.dir);
    const std::string nn = seq.filename().string();
    const std::string root_poses =
        seq.parent_path().parent_path().string() + "/poses/" + nn + ".txt";
    if (isFile(k.dir + "/poses.txt")) {
      k.poses = k.dir + "/poses.txt";
    } else if (isFile(root_poses)) {
      k.poses = root_poses;
    } else {
      throw std::runtime_error("KITTI sequence '" + k.dir + "': no poses.txt and no " + root_poses +
                               "; give --ground-truth");
    }
  }
  return k;
}

/// The number of a KITTI scan file "NNNNNN.bin"; @p fallback when the name is not a number.
std::size_t kittiScanNumber(const std::string& file, std::size_t fallback) {
  const std::string stem = std::filesystem::path(file).stem().string();
  if (stem.empty() || stem.find_first_not_of("0123456789") != std::string::npos) return fallback;
  return static_cast<std::size_t>(std::stoull(stem));
}

/// loadDetectorSettings(), except that a bag-of-words configuration may leave `vocabulary` out:
/// the evaluation then takes it from --vocabulary-dir or trains it on held-out scans.
DetectorSettings loadEvaluationSettings(const std::string& path) {
  DetectorConfigFile file = readDetectorConfigFile(path);
  YAML::Node& root = file.root;
  const bool later = root.IsMap() && root["index"] && root["index"].IsScalar() &&
                     root["index"].as<std::string>() == "bow" && !root["vocabulary"];
  // A stand-in that passes validation; cleared below (nothing opens it).
  if (later) root["vocabulary"] = "/vocabulary-given-or-trained-by-ilc-evaluate";
  DetectorSettings s = detectorSettingsFromYaml(root, "'" + file.path + "'", file.dir);
  if (later) s.detector.vocabulary_path.clear();
  return s;
}

/// One evaluated row: a configuration under one protocol.
struct Row {
  std::size_t entry = 0;
  Protocol protocol = Protocol::kRetrieval;
  bool verification = false;  ///< the row's verification setting (what the paper calls it)
  std::string label;          ///< "FAST-ORB-HBST verified"
};

struct RowResult {
  std::vector<QueryRecord> records;
  std::map<double, PrCurve> curves;  ///< per gt distance
  std::map<double, PrSummary> summaries;
  LoopTruthConfig truth;              ///< at --gt-distance, with the entry's window
  std::vector<RevisitInfo> revisits;  ///< per scan, by that truth
};

/// @p poses_judged: the records say whether each transform is wrong (verified, with ground truth).
nlohmann::json summaryJson(const PrSummary& s, const PrCurve& c, bool poses_judged) {
  nlohmann::json j;
  j["max_f1"] = s.max_f1;
  j["precision_at_max_f1"] = s.precision_at_max_f1;
  j["recall_at_max_f1"] = s.recall_at_max_f1;
  j["threshold_at_max_f1"] = s.threshold_at_max_f1;
  j["recall_at_100_precision"] = s.recall_at_100_precision;
  j["recall_at_zero_wrong"] =
      poses_judged ? nlohmann::json(s.recall_at_zero_wrong) : nlohmann::json(nullptr);
  j["auc"] = s.auc;
  j["queries"] = s.queries;
  j["queries_with_loop"] = s.queries_with_loop;
  // Every candidate accepted: the detector's own operating point (verification on: everything
  // the verifier accepted).
  if (!c.points.empty()) {
    const PrPoint& p = c.points.back();
    j["all_accepted"] = {{"tp", p.tp},         {"fp", p.fp},
                         {"fn", p.fn},         {"precision", p.precision},
                         {"recall", p.recall}, {"f1", p.f1}};
  }
  return j;
}

nlohmann::json timingJson(const std::vector<double>& ms) {
  const TimingSummary t = summariseTimings(ms);
  return {{"median_ms", t.median}, {"p95_ms", t.p95}, {"mean_ms", t.mean}, {"max_ms", t.max}};
}

nlohmann::json quantilesJson(const ErrorQuantiles& q) {
  return {{"p50", q.p50}, {"p95", q.p95}, {"max", q.max}};
}

/// NaN is not JSON: null.
nlohmann::json numberOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json closurePoseJson(const ClosurePoseSummary& s) {
  return {{"accepted", s.accepted},
          {"wrong_2m_10deg", s.wrong_2m_10deg},
          {"wrong_05m_2deg", s.wrong_05m_2deg},
          {"translation_m", quantilesJson(s.translation_m)},
          {"rotation_deg", quantilesJson(s.rotation_deg)},
          {"nees_mean", numberOrNull(s.nees_mean)},
          {"nees_closures", s.nees_count}};
}

/// The pose error of every accepted closure of @p outcomes whose query and match have a
/// ground-truth pose (T_truth = P_match^-1 P_query), and the query of each.
struct JudgedClosures {
  std::vector<ClosurePoseError> errors;
  std::vector<std::size_t> queries;
  std::size_t without_ground_truth = 0;
};

/// The ground truth of a closure from scan @p query to scan @p match, P_match^-1 P_query;
/// nullopt when either has no ground-truth pose.
std::optional<Eigen::Isometry3d> trueRelativePose(
    std::size_t query, std::size_t match,
    const std::vector<std::optional<Eigen::Isometry3d>>& poses) {
  if (!poses.at(query) || !poses.at(match)) return std::nullopt;
  return poses[match]->inverse() * *poses[query];
}

/// The pose error of closure @p c against the truth between its query keyframe (the scan
/// itself, or the keyframe it was handed on to) and its match; nullopt without ground truth.
std::optional<ClosurePoseError> judgeClosure(
    const AcceptedClosure& c, const std::vector<std::optional<Eigen::Isometry3d>>& poses) {
  const std::optional<Eigen::Isometry3d> truth = trueRelativePose(c.query, c.match, poses);
  if (!truth) return std::nullopt;
  return closurePoseError(c.closure.transform, *truth, c.closure.covariance);
}

JudgedClosures judgeClosures(const std::vector<QueryOutcome>& outcomes,
                             const std::vector<std::optional<Eigen::Isometry3d>>& poses) {
  JudgedClosures j;
  for (const QueryOutcome& o : outcomes) {
    for (const AcceptedClosure& c : o.closures) {
      const std::optional<ClosurePoseError> e = judgeClosure(c, poses);
      if (!e) {
        ++j.without_ground_truth;
        continue;
      }
      j.errors.push_back(*e);
      j.queries.push_back(o.query);
    }
  }
  return j;
}

/// A pose graph of @p odometry: a node per scan, odometry edges between consecutive ones.
PoseGraph odometryGraph(const std::vector<Eigen::Isometry3d>& odometry, const EvaluateOptions& o) {
  PoseGraph graph(o.backend);
  for (std::size_t i = 0; i < odometry.size(); ++i) {
    graph.addPose(odometry[i]);
    if (i > 0) {
      graph.addOdometryEdge(
          i - 1, i, odometryCovariance(odometry[i - 1].inverse() * odometry[i], o.odometry_noise));
    }
  }
  return graph;
}

/// The reference backend on one configuration's closures: a node per evaluated scan at its
/// odometry pose, odometry edges between consecutive scans, a loop edge per accepted closure,
/// one full solve; the absolute trajectory errors (evo's APE with SE(3) alignment) of the
/// odometry and of the optimised trajectory against the ground truth.
nlohmann::json optimiseTrajectory(const std::vector<QueryOutcome>& outcomes,
                                  const std::vector<Eigen::Isometry3d>& odometry,
                                  const std::vector<std::optional<Eigen::Isometry3d>>& truth,
                                  const std::vector<RevisitInfo>& revisits,
                                  const std::vector<double>& stamps, const EvaluateOptions& o,
                                  const std::string& file) {
  PoseGraph graph = odometryGraph(odometry, o);
  Eigen::Matrix<double, 6, 6> typical = Eigen::Matrix<double, 6, 6>::Zero();
  std::size_t closures = 0;
  for (const QueryOutcome& q : outcomes) {
    for (const AcceptedClosure& c : q.closures) {
      graph.addLoopEdge(c.match, c.query, c.closure.transform, c.closure.covariance);
      typical += c.closure.covariance;
      ++closures;
    }
  }
  const PoseGraphSummary summary = graph.optimiseAll();
  // The reference the detector is measured against: the same backend given the true relative
  // pose of every query with a true loop (to its nearest earlier scan), with the mean
  // covariance of the detector's closures: one exact closure per revisit. (Several closures per
  // scan, as the detector gives, can come out slightly better.)
  PoseGraph oracle = odometryGraph(odometry, o);
  if (closures > 0) typical /= static_cast<double>(closures);
  if (closures == 0) typical = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  std::size_t oracle_edges = 0;
  for (std::size_t i = 0; i < revisits.size(); ++i) {
    if (!revisits[i].nearest || !truth[i]) continue;
    const std::size_t j = *revisits[i].nearest;
    oracle.addLoopEdge(j, i, truth[j]->inverse() * *truth[i], typical);
    ++oracle_edges;
  }
  oracle.optimiseAll();
  const std::vector<Eigen::Isometry3d> optimised = graph.poses();
  writeTumPoses(file, stamps, optimised);
  const TrajectoryError before = absoluteTrajectoryError(odometry, truth);
  const TrajectoryError after = absoluteTrajectoryError(optimised, truth);
  const TrajectoryError best = absoluteTrajectoryError(oracle.poses(), truth);
  return {{"ate_odometry_m", before.rmse},
          {"ate_optimised_m", after.rmse},
          {"ate_true_closures_m", best.rmse},
          {"true_closures", oracle_edges},
          {"ate_optimised_max_m", after.max},
          {"ate_poses", after.count},
          {"loop_edges", summary.loop_edges},
          {"loop_edges_downweighted", summary.loop_edges_downweighted},
          {"solve_ms", summary.solve_ms},
          {"iterations", summary.iterations},
          {"converged", summary.converged},
          {"optimised_tum", std::filesystem::absolute(file).string()},
          {"ate", "RMSE of positions after SE(3) alignment to the ground truth (evo_ape --align)"}};
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

void runEvaluate(const EvaluateOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  if (!(o.train_split >= 0.0 && o.train_split < 1.0))
    throw std::invalid_argument("--train-split = " + std::to_string(o.train_split) +
                                " is not allowed (a fraction, 0 <= f < 1)");
  if (o.train_split > 0.0 && !o.train_input.empty())
    throw std::invalid_argument("give --train-split or --train-input, not both");
  std::filesystem::create_directories(o.out);

  // Configuration.
  DetectorSettings settings = loadEvaluationSettings(o.config);
  // The sensor: --sensor, else that of a configuration given with --config, else guessed from
  // the first cloud (as ilc detect and ilc match do: the package's configuration names os1-64
  // only as its default).
  SensorPreset preset = settings.preset;
  if (!o.sensor.empty()) {
    preset = loadSensorPreset(o.sensor);
  } else if (o.config.empty() || !settings.sensor_given) {
    forEachScan(o.input, o.topic, nullptr, 0, 1,
                [&](LoadedScan& scan, std::size_t) { preset = scan.preset; });
  }
  LoopDetectorConfig base = settings.detector;
  if (o.exclusion_window >= 0) base.exclusion_window = o.exclusion_window;
  applyKeyframeOptions(o.keyframes, base);
  std::string model = o.model;
  if (model.empty() && !base.features.learned.model_path.empty())
    model = base.features.learned.model_path;
  if (model.empty()) {
    if (const char* dir = std::getenv("ILC_MODELS_DIR")) {
      model = std::string(dir) + "/alike_t/alike_t.onnx";
    }
  }
  std::vector<EvaluationEntry> entries;
  if (o.sweep == "paper") {
    entries = paperSweep(base, model);
    for (auto& e : entries) e.detector.verification = true;
  } else {
    EvaluationEntry e;
    e.detector = base;
    e.name = configurationName(base);
    if (base.features.type == ExtractorType::kLearned &&
        e.detector.features.learned.model_path.empty())
      e.detector.features.learned.model_path = model;
    entries.push_back(e);
  }
  for (auto& e : entries) {
    if (e.detector.features.type == ExtractorType::kLearned &&
        e.detector.features.learned.model_path.empty())
      throw std::invalid_argument(
          "the learned extractor needs a model: give --model FILE.onnx or set ILC_MODELS_DIR");
    e.detector.database_dir = o.database.empty() ? "" : o.database + "/" + e.name;
  }

  // Input and ground truth.
  const bool kitti = isDirectory(o.input);
  const std::string format_name = !o.gt_format.empty() ? o.gt_format : kitti ? "kitti" : "tum";
  const PoseFormat format = parsePoseFormat(format_name);
  std::vector<StampedPose> trajectory;
  std::vector<double> kitti_times;
  if (kitti) {
    const KittiSequence seq = findKittiSequence(o.input, o.ground_truth);
    kitti_times = readKittiTimes(seq.times);
    if (format == PoseFormat::kKitti) {
      trajectory = readGroundTruth(seq.poses, format, o.times.empty() ? seq.times : o.times);
      // KITTI's poses are of the left camera; the calibration's Tr gives the LiDAR's.
      if (!seq.calib.empty()) {
        const Eigen::Isometry3d tr = readKittiCalibTr(seq.calib);
        std::vector<Eigen::Isometry3d> poses;
        for (const auto& p : trajectory) poses.push_back(p.pose);
        poses = kittiCameraToLidarPoses(poses, tr);
        for (std::size_t k = 0; k < poses.size(); ++k) trajectory[k].pose = poses[k];
      }
    } else {
      trajectory = readGroundTruth(seq.poses, format, o.times);
    }
  } else {
    if (o.ground_truth.empty())
      throw std::invalid_argument(
          "a bag needs --ground-truth FILE (--gt-format tum|kitti|"
          "newer-college)");
    trajectory = readGroundTruth(o.ground_truth, format, o.times);
  }
  if (trajectory.empty()) throw std::runtime_error("the ground truth holds no pose");

  const std::size_t total = countScans(o.input, o.topic);
  const std::size_t n_train =
      o.train_input.empty()
          ? static_cast<std::size_t>(std::floor(o.train_split * static_cast<double>(total)))
          : 0;
  if (n_train >= total) throw std::invalid_argument("--train-split leaves no scan to evaluate");
  const std::size_t n_eval =
      o.max_scans == 0 ? total - n_train : std::min(o.max_scans, total - n_train);

  // Vocabularies: given, or trained on scans that are not evaluated.
  nlohmann::json vocabularies = nlohmann::json::object();
  std::vector<FeatureConfig> to_train;
  std::vector<std::string> train_keys;
  for (auto& e : entries) {
    if (e.detector.index != IndexType::kBow || !e.detector.vocabulary_path.empty()) continue;
    const std::string key = vocabularyKey(e.detector.features.type);
    const std::string given = o.vocabulary_dir.empty() ? "" : o.vocabulary_dir + "/" + key + ".voc";
    if (!given.empty() && isFile(given)) {
      e.detector.vocabulary_path = given;
      vocabularies[key] = {{"file", given}, {"trained", false}};
    } else if (std::find(train_keys.begin(), train_keys.end(), key) == train_keys.end()) {
      train_keys.push_back(key);
      to_train.push_back(e.detector.features);
    }
  }
  std::size_t trained_on = 0;
  if (!to_train.empty()) {
    if (n_train == 0 && o.train_input.empty())
      throw std::invalid_argument(
          "the bag-of-words configurations need vocabularies (" + train_keys.front() +
          ".voc, ...): give --vocabulary-dir DIR, or --train-split F / --train-input PATH to "
          "train them on scans that are not evaluated");
    VocabularyTrainingSet set(to_train);
    Progress progress("training scans", !o.quiet);
    const std::string train_path = o.train_input.empty() ? o.input : o.train_input;
    const std::size_t train_total =
        o.train_input.empty() ? n_train : std::min(o.train_max, countScans(o.train_input, o.topic));
    const PanoramaBuilder builder(preset.projection);
    forEachScan(train_path, o.topic, &preset, 0, train_total, [&](LoadedScan& scan, std::size_t) {
      set.add(builder.build(scan.points.view()));
      progress.update(static_cast<double>(set.images()) / static_cast<double>(train_total),
                      std::to_string(set.images()) + " scans");
    });
    progress.finish();
    trained_on = set.images();
    std::filesystem::create_directories(o.out + "/vocabularies");
    for (std::size_t k = 0; k < to_train.size(); ++k) {
      VocabularyTrainingConfig vc;
      vc.branching = o.voc_k;
      vc.levels = o.voc_levels;
      vc.min_split = o.voc_min_split;
      vc.max_descriptors = o.voc_max_descriptors;
      Progress training("training " + train_keys[k] + " vocabulary", !o.quiet);
      const auto t0 = std::chrono::steady_clock::now();
      const BowVocabulary voc = set.train(k, vc, [&](double f) { training.update(f); });
      training.finish();
      const std::string file = o.out + "/vocabularies/" + train_keys[k] + ".voc";
      voc.save(file);
      vocabularies[train_keys[k]] = {{"file", file},
                                     {"trained", true},
                                     {"images", set.images()},
                                     {"descriptors", set.descriptorCount(k)},
                                     {"words", voc.wordCount()},
                                     {"k", o.voc_k},
                                     {"levels", o.voc_levels},
                                     {"min_split", o.voc_min_split},
                                     {"training_s", secondsSince(t0)}};
      for (auto& e : entries) {
        if (e.detector.index == IndexType::kBow && e.detector.vocabulary_path.empty() &&
            vocabularyKey(e.detector.features.type) == train_keys[k])
          e.detector.vocabulary_path = file;
      }
    }
  }

  // The evaluation: every configuration sees every scan, in order.
  std::vector<std::string> log_lines;
  DetectorEvaluation evaluation(preset.projection, entries,
                                [&](const std::string& line) { log_lines.push_back(line); });
  Progress progress("evaluating " + std::to_string(entries.size()) + " configuration" +
                        (entries.size() == 1 ? "" : "s"),
                    !o.quiet);
  // The odometry the scans come with: the motion within each sweep, and the reference backend.
  std::vector<StampedPose> odometry_track;
  if (!o.odometry.empty()) {
    odometry_track = sortedByStamp(readGroundTruth(o.odometry, PoseFormat::kTum));
  }
  DeskewConfig deskew_config = entries.front().detector.deskew;
  if (o.no_deskew) deskew_config.enabled = false;
  std::map<std::string, std::size_t> deskew_outcomes;
  std::vector<double> deskew_ms, deskew_shift;
  DeskewedScan deskewed;
  // Sparse sensors: each keyframe's panorama from the last scans, registered by the odometry.
  LocalMapRun local_map(localMapChoice(preset.local_map, o.local_map), preset.projection);
  PoseAssociation odometry_poses;
  std::vector<double> stamps;
  forEachScan(o.input, o.topic, &preset, n_train, n_eval, [&](LoadedScan& scan, std::size_t i) {
    double stamp = scan.stamp;
    if (kitti) {
      // KITTI scans are numbered by their file name (a folder may hold a subset).
      const std::size_t n = kittiScanNumber(scan.source, i);
      if (n >= kitti_times.size())
        throw std::runtime_error("times.txt has " + std::to_string(kitti_times.size()) +
                                 " lines, too few for scan " + scan.source);
      stamp = kitti_times[n];
    }
    // Every scan is taken at the start of its sweep, deskewed to it when the odometry gives the
    // motion over the sweep (deskew.h).
    const PointView view = scan.points.view();
    const double start = stamp + sweepReferenceOffset(view, deskew_config);
    const auto t_deskew = std::chrono::steady_clock::now();
    std::optional<SweepMotion> motion;
    if (!odometry_track.empty()) {
      motion = sweepMotion(odometry_track, start, deskew_config.sweep_period, o.stamp_tolerance);
    }
    deskew(view, motion, deskew_config, deskewed);  // its arrays reused scan after scan
    if (deskewed.outcome == DeskewOutcome::kApplied) {
      deskew_ms.push_back(secondsSince(t_deskew) * 1e3);
      deskew_shift.push_back(deskewed.max_shift);
    }
    ++deskew_outcomes[toString(deskewed.outcome)];
    const double keyframe_stamp = stamp + deskewed.reference_offset;
    // The odometry pose: for the local map, the keyframe policy and the exclusion by distance.
    std::optional<Eigen::Isometry3d> pose;
    if (!odometry_track.empty())
      pose = associatePose(odometry_track, keyframe_stamp, o.stamp_tolerance, odometry_poses);
    if (local_map.enabled()) {
      const double ms = local_map.add(deskewed.view, keyframe_stamp, pose);
      evaluation.processPanorama(local_map.panorama(), keyframe_stamp, ms, pose);
    } else {
      evaluation.process(deskewed.view, keyframe_stamp, pose);
    }
    progress.update(static_cast<double>(evaluation.scans()) / static_cast<double>(n_eval),
                    std::to_string(evaluation.scans()) + "/" + std::to_string(n_eval) + " scans");
  });
  progress.finish();

  // Ground truth of the evaluated scans.
  // A scan's pose is taken at its stamp plus the offset: for a sweep stamped at its start, half
  // the sweep gives the time whose pose the undistorted points agree with best.
  std::vector<double> pose_times = evaluation.stamps();
  for (double& t : pose_times) t += o.stamp_offset;
  const PoseAssociation association = associatePoses(pose_times, trajectory, o.stamp_tolerance);
  ScanPositions positions;
  for (const auto& p : association.poses)
    positions.push_back(p ? std::optional<Eigen::Vector3d>(p->translation()) : std::nullopt);

  // The odometry the scans come with, for the reference backend.
  std::vector<Eigen::Isometry3d> odometry;
  if (!o.odometry.empty()) {
    const PoseAssociation odo = associatePoses(pose_times, odometry_track, o.stamp_tolerance);
    if (odo.missing > 0)
      throw std::runtime_error("--odometry '" + o.odometry + "' has no pose within " +
                               std::to_string(o.stamp_tolerance) + " s of " +
                               std::to_string(odo.missing) + " of the evaluated scans");
    for (const auto& p : odo.poses) odometry.push_back(*p);
  }

  std::set<double> distances = {3.0, 5.0, 10.0, o.gt_distance};
  std::vector<Row> rows;
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const bool verification = entries[k].detector.verification;
    rows.push_back({k, Protocol::kRetrieval, false, entries[k].name});
    if (verification) rows.push_back({k, Protocol::kVerified, true, entries[k].name});
  }
  std::vector<RowResult> results(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const EvaluationEntry& e = evaluation.entry(rows[r].entry);
    const std::vector<QueryOutcome>& outcomes = evaluation.outcomes(rows[r].entry);
    results[r].records = toRecords(outcomes, rows[r].protocol, e.detector.verification);
    if (rows[r].protocol == Protocol::kVerified) {
      // Whether each query's closure has a wrong transform, for the recall at zero wrong.
      for (std::size_t i = 0; i < outcomes.size(); ++i) {
        QueryRecord& rec = results[r].records[i];
        if (!rec.has_candidate) continue;
        const auto truth = trueRelativePose(rec.query, rec.match, association.poses);
        if (truth) {
          rec.wrong_pose = isWrongClosure(closurePoseError(outcomes[i].accepted_transform, *truth));
        }
      }
    }
    for (const double d : distances) {
      LoopTruthConfig truth;
      truth.distance = d;
      truth.exclusion_window = e.detector.exclusion_window;
      results[r].curves[d] = computePrCurve(results[r].records, positions, truth);
      results[r].summaries[d] = summarisePrCurve(results[r].curves[d]);
    }
    results[r].truth.distance = o.gt_distance;
    results[r].truth.exclusion_window = e.detector.exclusion_window;
    results[r].revisits = classifyRevisits(association.poses, results[r].truth, o.categories);
  }

  // summary.json
  nlohmann::json j;
  j["input"] = o.input;
  j["scans_total"] = total;
  j["scans_train"] = o.train_input.empty() ? n_train : 0;
  j["train_input"] = o.train_input;
  j["training_scans_used"] = trained_on;
  j["scans_evaluated"] = evaluation.scans();
  j["ground_truth"] = {{"format", toString(format)},
                       {"poses", trajectory.size()},
                       {"stamp_tolerance_s", o.stamp_tolerance},
                       {"stamp_offset_s", o.stamp_offset},
                       {"association",
                        "exact within 1 us, else interpolated between the bracketing "
                        "poses when both are within tolerance, else the nearest "
                        "within tolerance"},
                       {"exact", association.exact},
                       {"interpolated", association.interpolated},
                       {"nearest", association.nearest},
                       {"without_pose", association.missing},
                       {"max_offset_s", association.max_offset}};
  {
    nlohmann::json d = {{"enabled", deskew_config.enabled},
                        {"reference", "start of the sweep"},
                        {"outcomes", deskew_outcomes}};
    if (!deskew_ms.empty()) {
      d["ms_per_scan_p50"] = quantile(deskew_ms, 0.5);
      d["max_shift_m_p50"] = quantile(deskew_shift, 0.5);
      d["max_shift_m_max"] = *std::max_element(deskew_shift.begin(), deskew_shift.end());
    }
    j["deskew"] = d;
  }
  j["local_map"] = local_map.summary(o.odometry.empty() ? "none (every keyframe from its own scan)"
                                                        : "--odometry");
  j["gt_distance_m"] = o.gt_distance;
  if (!o.odometry.empty()) {
    j["backend"] = {{"odometry", std::filesystem::absolute(o.odometry).string()},
                    {"odometry_translation_std_m_per_sqrt_m", o.odometry_noise.translation_std},
                    {"odometry_rotation_std_rad_per_sqrt_m", o.odometry_noise.rotation_std},
                    {"loop_loss", toString(o.backend.loop_loss)},
                    {"loss_scale", o.backend.loss_scale}};
  }
  j["revisit_categories"] = {
      {"lateral_offset_m", o.categories.lateral_offset},
      {"heading_change_deg", o.categories.heading_deg},
      {"rule",
       "by the nearest earlier scan outside the exclusion window within gt_distance_m: other lane "
       "when the query lies more than lateral_offset_m to its side, opposite direction when the "
       "headings differ by more than heading_change_deg"}};
  j["closure_pose_error_thresholds"] = {
      {"wrong", {{"translation_m", kWrongTranslationM}, {"rotation_deg", kWrongRotationDeg}}},
      {"imprecise",
       {{"translation_m", kImpreciseTranslationM}, {"rotation_deg", kImpreciseRotationDeg}}},
      {"truth", "P_match^-1 P_query of the ground-truth poses"},
      {"nees", "e^T cov^-1 e, e = (t_est - t_true, Log(R_est R_true^T)), over closures not wrong"}};
  j["gt_distances_m"] = std::vector<double>(distances.begin(), distances.end());
  j["sensor"] = preset.name;
  j["vocabularies"] = vocabularies;
  j["detector_log"] = log_lines;
  nlohmann::json configs = nlohmann::json::array();
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Row& row = rows[r];
    const EvaluationEntry& e = evaluation.entry(row.entry);
    const std::vector<QueryOutcome>& out = evaluation.outcomes(row.entry);
    const bool judged = row.protocol == Protocol::kVerified;
    nlohmann::json c =
        summaryJson(results[r].summaries[o.gt_distance], results[r].curves[o.gt_distance], judged);
    c["name"] = e.name;
    c["verification"] = row.verification;
    c["protocol"] = toString(row.protocol);
    c["swept"] = row.protocol == Protocol::kVerified ? "inliers" : "retrieval_score";
    c["extractor"] = toString(e.detector.features.type);
    c["index"] = toString(e.detector.index);
    c["vocabulary"] = e.detector.vocabulary_path;
    c["exclusion_window"] = e.detector.exclusion_window;
    {
      // What the keyframe policy kept: keyframes and their memory against the scans.
      const LoopDetector& d = evaluation.detector(row.entry);
      const DetectorStatus st = d.status();
      std::size_t bytes = 0;
      for (std::size_t id = 0; id < d.size(); ++id) bytes += d.keyframe(id).heldBytes();
      const KeyframeConfig& kc = e.detector.keyframe;
      c["keyframes"] = {
          {"policy",
           {{"min_distance_m", kc.min_distance},
            {"min_rotation_deg", kc.min_rotation_deg},
            {"max_interval_s", kc.max_interval},
            {"query_all", kc.query_all},
            {"max_closures", kc.max_closures}}},
          {"closure_order", toString(e.detector.closure_order)},
          {"place",
           {{"radius_m", e.detector.place.radius},
            {"keyframes", e.detector.place.keyframes},
            {"min_interval_s", e.detector.place.min_interval}}},
          {"retarget_radius_m", e.detector.retarget_radius},
          {"max_closure_distance_m", e.detector.max_closure_distance},
          {"exclusion_seconds", e.detector.exclusion_seconds},
          {"exclusion_distance_m", e.detector.exclusion_distance},
          {"pose_source", o.odometry.empty() ? "none" : "odometry"},
          {"scans", st.scans},
          {"keyframes", d.size()},
          {"fraction",
           st.scans > 0 ? static_cast<double>(d.size()) / static_cast<double>(st.scans) : 0.0},
          {"non_keyframes", st.non_keyframes},
          {"promoted", st.keyframes_promoted},
          {"closures_handed_on", st.closures_handed_on},
          {"closures_retargeted", st.closures_retargeted},
          {"closures_suppressed", st.closures_suppressed},
          {"index_entries", st.index_entries},
          {"feature_bytes", bytes}};
    }
    // Entries with the same feature settings share one extraction (and report its time).
    c["features_from"] = evaluation.entry(evaluation.featureSource(row.entry)).name;
    if (row.protocol == Protocol::kRetrieval && e.detector.verification)
      c["note"] =
          "retrieval-only figures from the verified run: the best retrieved candidate; "
          "time without the verification stage";
    nlohmann::json at = nlohmann::json::object();
    for (const double d : distances) {
      at[fixed(d, d == std::floor(d) ? 0 : 2)] =
          summaryJson(results[r].summaries[d], results[r].curves[d], judged);
    }
    c["at_distance_m"] = at;
    // Per revisit category: the queries with a loop of each, and those found at the
    // configuration's own max-F1 threshold.
    {
      const LoopTruthConfig& truth = results[r].truth;
      const std::vector<RevisitInfo>& revisits = results[r].revisits;
      const double threshold = results[r].summaries[o.gt_distance].threshold_at_max_f1;
      const bool any_found = results[r].summaries[o.gt_distance].max_f1 > 0.0;
      nlohmann::json cats = nlohmann::json::object();
      for (const RevisitCategory cat : kRevisitCategories) {
        std::size_t with_loop = 0, found = 0;
        for (const QueryRecord& rec : results[r].records) {
          if (revisits[rec.query].category != cat) continue;
          ++with_loop;
          if (any_found && rec.has_candidate && rec.score >= threshold &&
              isTrueLoop(positions, rec.query, rec.match, truth))
            ++found;
        }
        cats[toString(cat)] = {
            {"queries_with_loop", with_loop},
            {"found_at_max_f1", found},
            {"recall_at_max_f1",
             with_loop > 0 ? static_cast<double>(found) / static_cast<double>(with_loop) : 0.0}};
      }
      // The pose of every closure the detector accepted (its own operating point).
      if (row.protocol == Protocol::kVerified) {
        const JudgedClosures judged = judgeClosures(out, association.poses);
        nlohmann::json pose = closurePoseJson(summariseClosurePoses(judged.errors));
        pose["without_ground_truth"] = judged.without_ground_truth;
        c["closure_pose_error"] = pose;
        std::vector<RevisitCategory> all(kRevisitCategories.begin(), kRevisitCategories.end());
        all.push_back(RevisitCategory::kNone);
        for (const RevisitCategory cat : all) {
          std::vector<ClosurePoseError> mine;
          for (std::size_t i = 0; i < judged.errors.size(); ++i) {
            if (revisits[judged.queries[i]].category == cat) mine.push_back(judged.errors[i]);
          }
          const std::string key = cat == RevisitCategory::kNone ? "no_revisit" : toString(cat);
          cats[key]["closure_pose_error"] = closurePoseJson(summariseClosurePoses(mine));
        }
      }
      c["categories"] = cats;
    }
    if (!odometry.empty() && row.protocol == Protocol::kVerified) {
      c["trajectory"] =
          optimiseTrajectory(out, odometry, association.poses, results[r].revisits,
                             evaluation.stamps(), o, o.out + "/optimised_" + e.name + ".tum");
    }
    const std::vector<double> total_ms = totalMilliseconds(out, row.protocol);
    const TimingSummary t = summariseTimings(total_ms);
    c["median_ms_per_scan"] = t.median;
    c["p95_ms_per_scan"] = t.p95;
    c["mean_ms_per_scan"] = t.mean;
    std::vector<double> projection, extraction, query, verification, insertion;
    std::vector<double> keypoints;
    for (const QueryOutcome& q : out) {
      projection.push_back(q.timings.projection_ms);
      extraction.push_back(q.timings.extraction_ms);
      query.push_back(q.timings.query_ms);
      verification.push_back(row.protocol == Protocol::kRetrieval ? 0.0
                                                                  : q.timings.verification_ms);
      insertion.push_back(q.timings.insertion_ms);
      keypoints.push_back(static_cast<double>(q.keypoints));
    }
    c["stages"] = {
        {"projection", timingJson(projection)}, {"extraction", timingJson(extraction)},
        {"query", timingJson(query)},           {"verification", timingJson(verification)},
        {"insertion", timingJson(insertion)},   {"total", timingJson(total_ms)}};
    c["keypoints_median"] = quantile(keypoints, 0.5);
    const DetectorStatus st = evaluation.detector(row.entry).status();
    c["database"] = {{"keyframes", st.keyframes},
                     {"index_entries", st.index_entries},
                     {"dir", e.detector.database_dir}};
    configs.push_back(c);
  }
  j["configurations"] = configs;
  j["wall_time_s"] = secondsSince(t_start);

  // queries.csv: one line per configuration, protocol and query.
  {
    std::ofstream q(o.out + "/queries.csv");
    q << "config,verification,query,stamp,x,y,z,has_loop,nearest_m,category,lateral_offset_m,"
         "heading_change_deg,has_candidate,match,score,correct,retrieval_score,inliers,candidates,"
         "keypoints,total_ms,closures,translation_error_m,rotation_error_deg,nees\n";
    q << std::setprecision(10);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const EvaluationEntry& e = evaluation.entry(rows[r].entry);
      const LoopTruthConfig& truth = results[r].truth;
      const LoopTruth lt = computeLoopTruth(positions, truth);
      const std::vector<RevisitInfo>& revisits = results[r].revisits;
      const std::vector<QueryOutcome>& out = evaluation.outcomes(rows[r].entry);
      const std::vector<double> total_ms = totalMilliseconds(out, rows[r].protocol);
      for (std::size_t i = 0; i < out.size(); ++i) {
        const QueryRecord& rec = results[r].records[i];
        const auto& p = positions[i];
        q << e.name << ',' << (rows[r].verification ? "on" : "off") << ',' << i << ',' << std::fixed
          << std::setprecision(6) << out[i].stamp << std::defaultfloat << std::setprecision(10)
          << ',';
        if (p) {
          q << p->x() << ',' << p->y() << ',' << p->z() << ',';
        } else {
          q << ",,,";
        }
        q << (lt.has_loop[i] ? 1 : 0) << ',';
        if (std::isfinite(lt.nearest_distance[i])) q << lt.nearest_distance[i];
        q << ',' << toString(revisits[i].category) << ',';
        if (revisits[i].nearest)
          q << revisits[i].lateral_offset << ',' << revisits[i].heading_change_deg;
        else
          q << ',';
        q << ',' << (rec.has_candidate ? 1 : 0) << ',';
        if (rec.has_candidate) {
          q << rec.match << ',' << rec.score << ','
            << (isTrueLoop(positions, i, rec.match, truth) ? 1 : 0);
        } else {
          q << ",,";
        }
        q << ',' << out[i].retrieval_score << ',' << out[i].inliers << ',' << out[i].candidates
          << ',' << out[i].keypoints << ',' << total_ms[i];
        // The best accepted closure's pose error (verified rows; the record's candidate).
        const bool verified = rows[r].protocol == Protocol::kVerified;
        const std::optional<ClosurePoseError> pe =
            verified && !out[i].closures.empty()
                ? judgeClosure(out[i].closures[0], association.poses)
                : std::nullopt;
        q << ',' << (verified ? out[i].closures.size() : 0) << ',';
        if (pe) {
          q << pe->translation_m << ',' << pe->rotation_deg << ',' << pe->nees;
        } else {
          q << ",,";
        }
        q << '\n';
      }
    }
  }
  // closures.csv: every accepted closure of the verified rows, with its pose error and the
  // verifier's figures (what a backend would have received).
  {
    std::ofstream f(o.out + "/closures.csv");
    f << "config,query,match,category,correct_place,inliers,score,translation_error_m,"
         "rotation_error_deg,nees,rotation_sd_deg,near_fraction,azimuth_span_deg,line_spread_m,"
         "height_spread_m,keypoint_overlap,x,y,z,roll,pitch,yaw,source\n";
    f << std::setprecision(8);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      if (rows[r].protocol != Protocol::kVerified) continue;
      const EvaluationEntry& e = evaluation.entry(rows[r].entry);
      const LoopTruthConfig& truth = results[r].truth;
      const std::vector<RevisitInfo>& revisits = results[r].revisits;
      for (const QueryOutcome& q : evaluation.outcomes(rows[r].entry)) {
        for (const AcceptedClosure& c : q.closures) {
          f << e.name << ',' << q.query << ',' << c.match << ','
            << toString(revisits[q.query].category) << ','
            << (isTrueLoop(positions, q.query, c.match, truth) ? 1 : 0) << ',' << c.closure.inliers
            << ',' << c.closure.score << ',';
          if (const auto pe = judgeClosure(c, association.poses)) {
            f << pe->translation_m << ',' << pe->rotation_deg << ',' << pe->nees;
          } else {
            f << ",,";
          }
          const Eigen::Vector3d t = c.closure.transform.translation();
          const Eigen::Vector3d rpy = c.closure.transform.linear().eulerAngles(2, 1, 0).reverse();
          f << ',' << c.closure.rotation_sd << ',' << c.closure.geometry.near_fraction << ','
            << c.closure.geometry.azimuth_span_deg << ',' << c.closure.geometry.line_spread << ','
            << c.closure.geometry.height_spread << ',' << c.closure.keypoint_overlap << ',' << t.x()
            << ',' << t.y() << ',' << t.z() << ',' << rpy.x() << ',' << rpy.y() << ',' << rpy.z()
            << ',' << closureSource(c.closure) << '\n';
        }
      }
    }
  }
  // pr_curves.csv
  {
    std::ofstream p(o.out + "/pr_curves.csv");
    p << "config,verification,gt_distance,threshold,tp,fp,fn,precision,recall,f1,wrong\n";
    p << std::setprecision(10);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      for (const auto& [d, curve] : results[r].curves) {
        for (const PrPoint& pt : curve.points) {
          p << evaluation.entry(rows[r].entry).name << ',' << (rows[r].verification ? "on" : "off")
            << ',' << d << ',' << pt.threshold << ',' << pt.tp << ',' << pt.fp << ',' << pt.fn
            << ',' << pt.precision << ',' << pt.recall << ',' << pt.f1 << ',' << pt.wrong << '\n';
        }
      }
    }
  }
  {
    std::ofstream f(o.out + "/summary.json");
    f << j.dump(2) << "\n";
  }

  if (o.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  std::printf("%-16s %-5s %7s %7s %7s %7s %8s %7s %6s %9s\n", "config", "verif", "maxF1", "P", "R",
              "R@100P", "R@0wrong", "AUC", "loops", "ms/scan");
  for (const auto& c : configs) {
    const auto& zero = c["recall_at_zero_wrong"];
    std::printf("%-16s %-5s %7.3f %7.3f %7.3f %7.3f %8s %7.3f %6zu %9.1f\n",
                c["name"].get<std::string>().c_str(), c["verification"].get<bool>() ? "on" : "off",
                c["max_f1"].get<double>(), c["precision_at_max_f1"].get<double>(),
                c["recall_at_max_f1"].get<double>(), c["recall_at_100_precision"].get<double>(),
                zero.is_null() ? "-" : fixed(zero.get<double>(), 3).c_str(), c["auc"].get<double>(),
                c["queries_with_loop"].get<std::size_t>(), c["median_ms_per_scan"].get<double>());
  }
  // Per revisit category (found at max F1 / queries with a loop) and the accepted closures'
  // pose errors (verified rows).
  std::printf("\n%-16s %-5s %9s %9s %9s %9s %8s %6s %6s %7s %7s %6s %8s %8s\n", "config", "verif",
              "same/same", "other/same", "same/opp", "other/opp", "accepted", ">2m10", ">.5m2",
              "t50 m", "t95 m", "NEES", "ATE odo", "ATE opt");
  for (const auto& c : configs) {
    std::printf("%-16s %-5s", c["name"].get<std::string>().c_str(),
                c["verification"].get<bool>() ? "on" : "off");
    for (const RevisitCategory cat : kRevisitCategories) {
      const auto& k = c["categories"][toString(cat)];
      const std::string cell = std::to_string(k["found_at_max_f1"].get<std::size_t>()) + "/" +
                               std::to_string(k["queries_with_loop"].get<std::size_t>());
      std::printf(" %9s", cell.c_str());
    }
    if (c.contains("closure_pose_error")) {
      const auto& pe = c["closure_pose_error"];
      std::printf(
          " %8zu %6zu %6zu %7.3f %7.3f %6s", pe["accepted"].get<std::size_t>(),
          pe["wrong_2m_10deg"].get<std::size_t>(), pe["wrong_05m_2deg"].get<std::size_t>(),
          pe["translation_m"]["p50"].get<double>(), pe["translation_m"]["p95"].get<double>(),
          pe["nees_mean"].is_null() ? "-" : fixed(pe["nees_mean"].get<double>(), 1).c_str());
      if (c.contains("trajectory")) {
        std::printf(" %8.3f %8.3f", c["trajectory"]["ate_odometry_m"].get<double>(),
                    c["trajectory"]["ate_optimised_m"].get<double>());
      }
      std::printf("\n");
    } else {
      std::printf("\n");
    }
  }
  std::printf("%zu scans evaluated (%zu without a ground-truth pose), gt distance %.1f m; %s\n",
              evaluation.scans(), association.missing, o.gt_distance,
              (o.out + "/summary.json").c_str());
}

}  // namespace

void addEvaluateCommand(CLI::App& app) {
  auto o = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate",
      "Evaluate loop detection against ground truth as the paper does (PR curve, max F1)");
  cmd->add_option("input", o->input,
                  "A ROS 1 bag (with --ground-truth) or a KITTI odometry sequence folder "
                  "(velodyne/*.bin, times.txt, calib.txt, poses)")
      ->required();
  cmd->add_option("--topic", o->topic, "Bag topic (default: the bag's PointCloud2 topic)");
  cmd->add_option("--sensor", o->sensor,
                  "Sensor preset or YAML file (default: the --config's `sensor`, else guessed from "
                  "the first cloud)");
  cmd->add_option(
      "--ground-truth", o->ground_truth,
      "Ground-truth poses (bags: required; KITTI: default poses.txt or ../../poses/NN.txt)");
  cmd->add_option("--gt-format", o->gt_format,
                  "tum, kitti or newer-college (default: tum for "
                  "bags, kitti for KITTI folders)")
      ->check(CLI::IsMember({"tum", "kitti", "newer-college"}));
  cmd->add_option("--times", o->times, "KITTI ground truth: times file (one stamp per pose)");
  cmd->add_option("--odometry", o->odometry,
                  "TUM file of the odometry the scans come with: runs the reference pose-graph "
                  "backend on each verified configuration's closures and reports the trajectory "
                  "error before and after (ilc simulate writes odometry_tum.txt)");
  cmd->add_flag("--no-deskew", o->no_deskew,
                "With --odometry: leave the scans as measured instead of moving every point to "
                "the start of its sweep (deskew: in the configuration)");
  cmd->add_option("--local-map", o->local_map,
                  "Keyframe images from a local map of the last scans, registered by --odometry "
                  "(local_map: in the sensor preset, on for the VLP-16): preset, on or off")
      ->check(CLI::IsMember({"preset", "on", "off"}));
  cmd->add_option("--odometry-noise", o->odometry_noise.translation_std,
                  "Backend: odometry translation std, metres per sqrt(metre) travelled")
      ->default_val(o->odometry_noise.translation_std)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--odometry-rotation-noise", o->odometry_noise.rotation_std,
                  "Backend: odometry rotation std, radians per sqrt(metre) travelled")
      ->default_val(o->odometry_noise.rotation_std)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--loop-loss", o->backend.loop_loss, "Backend: robust loss of the loop edges")
      ->transform(
          CLI::CheckedTransformer(std::map<std::string, RobustLoss>{{"cauchy", RobustLoss::kCauchy},
                                                                    {"huber", RobustLoss::kHuber},
                                                                    {"none", RobustLoss::kNone}},
                                  CLI::ignore_case))
      ->default_str("cauchy");
  cmd->add_option("--stamp-offset", o->stamp_offset,
                  "Seconds added to a keyframe's stamp to get the time of its ground-truth pose. "
                  "A keyframe's stamp is the start of its sweep (deskew.h; the cloud's stamp for "
                  "ilc simulate and ouster_ros), the time its points are deskewed to with "
                  "--odometry: 0 then. Without deskewing, the points of a moving sensor agree "
                  "best with the pose in the middle of the sweep (0.05 at 10 Hz)")
      ->default_val(0.0)
      ->check(CLI::Range(-1.0, 1.0));
  cmd->add_option("--stamp-tolerance", o->stamp_tolerance,
                  "Seconds between a scan's stamp and the ground-truth poses used for it")
      ->default_val(0.05)
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--config", o->config,
                  "Detector configuration (default: the package's config/loop_closure.yaml)");
  cmd->add_option("--sweep", o->sweep,
                  "paper: the paper's five configurations (FAST-ORB-HBST, FAST-BRISK-HBST, "
                  "FAST-ORB-BoW, learned-BoW, FAST-SURF-BoW; panoramas only) and "
                  "FAST-ORB-HBST+BEV (with the bird's-eye view), each with and without "
                  "verification")
      ->check(CLI::IsMember({"paper"}));
  cmd->add_option("--vocabulary-dir", o->vocabulary_dir,
                  "Folder with orb.voc, surf.voc, learned.voc (missing ones are trained)");
  cmd->add_option("--train-split", o->train_split,
                  "Train missing vocabularies on this first fraction of the input's scans, which "
                  "are then not evaluated")
      ->default_val(0.0);
  cmd->add_option("--train-input", o->train_input,
                  "Train missing vocabularies on this bag or KITTI folder instead");
  cmd->add_option("--train-max", o->train_max, "At most this many --train-input scans")
      ->default_val(3000);
  cmd->add_option("--voc-k", o->voc_k, "Vocabulary branching factor")
      ->default_val(10)
      ->check(CLI::Range(2, 1024));
  cmd->add_option("--voc-levels", o->voc_levels, "Vocabulary depth")
      ->default_val(5)
      ->check(CLI::Range(1, 16));
  cmd->add_option("--voc-min-split", o->voc_min_split,
                  "Split a vocabulary node only when it holds at least this many training "
                  "descriptors (2: DBoW2's rule)")
      ->default_val(50)
      ->check(CLI::Range(std::size_t{2}, std::numeric_limits<std::size_t>::max()));
  cmd->add_option("--voc-max-descriptors", o->voc_max_descriptors,
                  "Cluster a random subset of this many descriptors (0 = all)")
      ->default_val(0);
  cmd->add_option("--gt-distance", o->gt_distance,
                  "Metres within which two scans are a true loop (3, 5 and 10 are always reported)")
      ->default_val(5.0)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lateral-offset", o->categories.lateral_offset,
                  "Metres to the side of the earlier scan beyond which a revisit is from the "
                  "other lane")
      ->default_val(2.0)
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--heading-change", o->categories.heading_deg,
                  "Degrees of heading change beyond which a revisit is in the opposite direction")
      ->default_val(90.0)
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--exclusion-window", o->exclusion_window,
                  "Scans of the recent past that are no loop (default: the configuration's, 120)")
      ->check(CLI::NonNegativeNumber);
  addKeyframeOptions(cmd, o->keyframes);
  cmd->add_option("--max-scans", o->max_scans, "Evaluate at most this many scans (0 = all)")
      ->default_val(0);
  cmd->add_option("--database", o->database,
                  "Keep each configuration's database in DIR/<name> (default: in memory)");
  cmd->add_option("--model", o->model,
                  "ONNX model of the learned extractor (default: the configuration's, else "
                  "$ILC_MODELS_DIR/alike_t/alike_t.onnx)");
  cmd->add_option("--out,-o", o->out, "Output folder")->required();
  cmd->add_flag("--json", o->json, "Print summary.json as one line instead of the table");
  cmd->add_flag("--quiet,-q", o->quiet, "No progress on stderr");
  cmd->callback([o]() { runEvaluate(*o); });
}

}  // namespace tools
}  // namespace ilc
