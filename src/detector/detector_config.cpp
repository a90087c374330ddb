#include "intensity_loop_closure/detector/detector_config.h"

#include <cmath>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/common/enum_names.h"

namespace ilc {
namespace {

constexpr EnumName<IndexType> kIndexNames[] = {{"hbst", IndexType::kHbst},
                                               {"bow", IndexType::kBow}};

constexpr EnumName<MatchDirections> kDirectionNames[] = {{"query", MatchDirections::kQuery},
                                                         {"either", MatchDirections::kEither},
                                                         {"both", MatchDirections::kBoth}};

constexpr EnumName<ClosureOrder> kOrderNames[] = {{"inliers", ClosureOrder::kInliers},
                                                  {"nearest", ClosureOrder::kNearest}};

}  // namespace

ClosureOrder parseClosureOrder(const std::string& text) {
  return parseEnum(text, "closure_order", kOrderNames);
}
std::string toString(ClosureOrder order) { return enumName(order, kOrderNames); }

std::vector<std::string> PlaceConfig::validate() const {
  std::vector<std::string> problems;
  if (!(radius >= 0.0) || !std::isfinite(radius)) {
    problems.push_back(
        describeProblem("place.radius", formatDouble(radius), "metres, 0 (off) or more"));
  }
  if (keyframes < 0) {
    problems.push_back(
        describeProblem("place.keyframes", std::to_string(keyframes), "0 (off) or more keyframes"));
  }
  if (!(min_interval >= 0.0) || !std::isfinite(min_interval)) {
    problems.push_back(describeProblem("place.min_interval", formatDouble(min_interval),
                                       "seconds, 0 (off) or more"));
  } else if (min_interval > 0.0 && radius <= 0.0 && keyframes <= 0) {
    problems.push_back(describeProblem("place.min_interval", formatDouble(min_interval),
                                       "0 while place.radius and place.keyframes are both 0 "
                                       "(no rule says which keyframes are one place)"));
  }
  return problems;
}

std::vector<std::string> OdometryCheckConfig::validate() const {
  std::vector<std::string> problems;
  if (!(max_drift >= 0.0) || !std::isfinite(max_drift)) {
    problems.push_back(describeProblem("odometry_check.max_drift", formatDouble(max_drift),
                                       "a fraction of the path, 0 (off) or more"));
  }
  if (!(min_error >= 0.0) || !std::isfinite(min_error)) {
    problems.push_back(
        describeProblem("odometry_check.min_error", formatDouble(min_error), "metres, 0 or more"));
  }
  return problems;
}

bool PlaceConfig::samePlace(uint32_t session_a, uint64_t id_a, const Eigen::Isometry3d* pose_a,
                            uint32_t session_b, uint64_t id_b,
                            const Eigen::Isometry3d* pose_b) const {
  if (session_a != session_b) return false;  // poses of two sessions are in unrelated frames
  if (pose_a && pose_b) {
    return radius > 0.0 && (pose_a->translation() - pose_b->translation()).norm() <= radius;
  }
  const uint64_t apart = id_a > id_b ? id_a - id_b : id_b - id_a;
  return keyframes > 0 && apart <= static_cast<uint64_t>(keyframes);
}

MatchDirections parseMatchDirections(const std::string& text) {
  return parseEnum(text, "matcher.directions", kDirectionNames);
}
std::string toString(MatchDirections directions) { return enumName(directions, kDirectionNames); }

IndexType parseIndexType(const std::string& text) { return parseEnum(text, "index", kIndexNames); }
std::string toString(IndexType type) { return enumName(type, kIndexNames); }

std::vector<std::string> KeyframeConfig::validate() const {
  std::vector<std::string> problems;
  const auto check = [&](const char* name, double value, const char* allowed) {
    if (!(value >= 0.0) || !std::isfinite(value))
      problems.push_back(
          describeProblem(std::string("keyframe.") + name, formatDouble(value), allowed));
  };
  check("min_distance", min_distance, "metres, 0 (off) or more");
  check("min_rotation_deg", min_rotation_deg, "degrees, 0 (off) or more");
  check("max_interval", max_interval, "seconds, 0 (off) or more");
  if (max_closures < 0) {
    problems.push_back(describeProblem("keyframe.max_closures", std::to_string(max_closures),
                                       "0 (no limit) or more"));
  }
  return problems;
}

std::vector<std::string> LoopDetectorConfig::validate() const {
  std::vector<std::string> problems;
  auto add = [&](const std::string& p) { problems.push_back(p); };
  for (const std::string& p : features.validate()) add("features." + p);
  if (index == IndexType::kHbst) {
    for (const std::string& p : hbst.validate()) add("hbst." + p);
    if (features.type == ExtractorType::kSurf || features.type == ExtractorType::kLearned) {
      add(describeProblem(
          "index", "hbst",
          "bow (" + toString(features.type) + " descriptors are float; HBST needs binary ones)"));
    }
  } else if (vocabulary_path.empty()) {
    add(describeProblem("vocabulary", "''",
                        "a vocabulary file (index bow needs one; make it "
                        "with `ilc train-vocabulary`)"));
  }
  for (const std::string& p : verifier.validate()) add("verifier." + p);
  for (const std::string& p : icp.validate()) add(p);
  for (const std::string& p : bev.validate()) add(p);
  for (const std::string& p : deskew.validate()) add(p);
  if (exclusion_window < 0) {
    add(describeProblem("exclusion_window", std::to_string(exclusion_window), "0 or more scans"));
  }
  if (!(exclusion_seconds >= 0.0) || !std::isfinite(exclusion_seconds)) {
    add(describeProblem("exclusion_seconds", formatDouble(exclusion_seconds),
                        "seconds, 0 (off) or more"));
  }
  if (!(exclusion_distance >= 0.0) || !std::isfinite(exclusion_distance)) {
    add(describeProblem("exclusion_distance", formatDouble(exclusion_distance),
                        "metres, 0 (off) or more"));
  }
  for (const std::string& p : keyframe.validate()) add(p);
  if (top_k < 1) add(describeProblem("top_k", std::to_string(top_k), "1 or more"));
  if (max_closures_per_scan < 0) {
    add(describeProblem("max_closures_per_scan", std::to_string(max_closures_per_scan),
                        "0 (all) or more"));
  }
  for (const std::string& p : place.validate()) add(p);
  for (const std::string& p : odometry_check.validate()) add(p);
  if (!(retarget_radius >= 0.0) || !std::isfinite(retarget_radius)) {
    add(describeProblem("retarget_radius", formatDouble(retarget_radius),
                        "metres, 0 (off) or more"));
  }
  if (!(max_closure_distance >= 0.0) || !std::isfinite(max_closure_distance)) {
    add(describeProblem("max_closure_distance", formatDouble(max_closure_distance),
                        "metres, 0 (off) or more"));
  }
  if (!(nearest_min_inlier_ratio >= 0.0 && nearest_min_inlier_ratio <= 1.0)) {
    add(describeProblem("nearest_min_inlier_ratio", formatDouble(nearest_min_inlier_ratio),
                        "0..1"));
  }
  if (!(min_score >= 0.0 && min_score <= 1.0)) {
    add(describeProblem("min_score", formatDouble(min_score), "0..1"));
  }
  if (!(matcher.ratio > 0.0 && matcher.ratio <= 1.0)) {
    add(describeProblem("matcher.ratio", formatDouble(matcher.ratio), "(0, 1]"));
  }
  if (matcher.max_hamming < 0) {
    add(describeProblem("matcher.max_hamming", std::to_string(matcher.max_hamming), "0 or more"));
  }
  if (!(matcher.max_l2 > 0.0)) {
    add(describeProblem("matcher.max_l2", formatDouble(matcher.max_l2), "more than 0"));
  }
  if (snapshot_interval < 0) {
    add(describeProblem("snapshot_interval", std::to_string(snapshot_interval),
                        "0 (only on shutdown) or more keyframes"));
  }
  if (memory_fallback_keyframes < 1) {
    add(describeProblem("memory_fallback_keyframes", std::to_string(memory_fallback_keyframes),
                        "1 or more keyframes"));
  }
  if (!(database_retry_max_interval >= 1.0)) {
    add(describeProblem("database_retry_max_interval", formatDouble(database_retry_max_interval),
                        "1 s or more"));
  }
  if (read_only && database_dir.empty()) {
    add(describeProblem("read_only", "true", "false without a database_dir (nothing to read)"));
  }
  return problems;
}

}  // namespace ilc
