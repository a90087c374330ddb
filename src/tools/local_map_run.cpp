#include "local_map_run.h"

#include <algorithm>
#include <chrono>

#include "intensity_loop_closure/common/statistics.h"

namespace ilc {

LocalMapConfig localMapChoice(LocalMapConfig preset, const std::string& choice) {
  if (choice != "preset") preset.enabled = choice == "on";
  return preset;
}

LocalMapRun::LocalMapRun(const LocalMapConfig& config, const ProjectionConfig& projection)
    : config_(config) {
  if (config_.enabled) map_.emplace(config_, projection);
}

double LocalMapRun::add(const PointView& scan, double stamp,
                        const std::optional<Eigen::Isometry3d>& pose) {
  const auto start = std::chrono::steady_clock::now();
  ++outcomes_[toString(map_->add(scan, stamp, pose))];
  map_->render(panorama_);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ms_.push_back(ms);
  scans_.push_back(static_cast<double>(map_->scans()));
  points_.push_back(static_cast<double>(map_->points()));
  max_bytes_ = std::max(max_bytes_, map_->bytes());
  return ms;
}

nlohmann::json LocalMapRun::summary(const std::string& pose_source) const {
  nlohmann::json m = {{"enabled", enabled()}};
  if (!enabled()) return m;
  const LocalMapConfig& c = config_;
  m["config"] = {
      {"scans", c.scans}, {"distance_m", c.distance},     {"min_spacing_m", c.min_spacing},
      {"rows", c.rows},   {"range_ratio", c.range_ratio}, {"fill_gap_rows", c.fill_gap_rows}};
  m["pose_source"] = pose_source;
  m["outcomes"] = outcomes_;
  if (!ms_.empty()) {
    m["ms_per_scan_p50"] = quantile(ms_, 0.5);
    m["scans_p50"] = quantile(scans_, 0.5);
    m["points_p50"] = quantile(points_, 0.5);
  }
  m["bytes_max"] = max_bytes_;
  return m;
}

}  // namespace ilc
