#pragma once
/// @file local_map_run.h
/// @brief The local map of a tool's run over a sequence (ilc evaluate, ilc detect): each scan
/// added with its odometry pose, the keyframe's panorama rendered, and what it did counted for
/// the summary.

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "intensity_loop_closure/image/local_map.h"

namespace ilc {

/// @brief "preset", "on" or "off" (a tool's --local-map) applied to the preset's configuration.
LocalMapConfig localMapChoice(LocalMapConfig preset, const std::string& choice);

class LocalMapRun {
 public:
  /// @brief Off unless @p config.enabled. Throws std::invalid_argument for a bad configuration.
  LocalMapRun(const LocalMapConfig& config, const ProjectionConfig& projection);
  bool enabled() const { return map_.has_value(); }
  /// @brief Adds the (deskewed) scan with its pose and renders the map into panorama();
  /// returns the milliseconds both took.
  double add(const PointView& scan, double stamp, const std::optional<Eigen::Isometry3d>& pose);
  Panorama& panorama() { return panorama_; }
  /// @brief `local_map` of a summary.json: the configuration, the pose source, the outcomes and
  /// the median time, scans and points, the most bytes held.
  nlohmann::json summary(const std::string& pose_source) const;

 private:
  LocalMapConfig config_;
  std::optional<LocalMap> map_;
  Panorama panorama_;
  std::map<std::string, std::size_t> outcomes_;
  std::vector<double> ms_, scans_, points_;
  std::size_t max_bytes_ = 0;
};

}  // namespace ilc
