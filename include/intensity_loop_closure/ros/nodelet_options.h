#pragma once
/// @file nodelet_options.h
/// @brief The parameters of the loop-closure nodelet: the ROS-only ones (queue, frames, what to
/// publish) read and validated here, and the detector's, which share the schema of
/// config/loop_closure.yaml (ilc::detectorSettingsFromYaml).

#include <cstddef>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "intensity_loop_closure/io/config_yaml.h"

namespace ilc {

/// @brief What the subscriber does when scans arrive faster than the detector processes them.
enum class QueuePolicy {
  kDropOldest,  ///< live sensors: the oldest waiting scan is dropped and counted as skipped
  kProcessAll,  ///< offline bags: every scan is kept (up to queue_size, then as drop-oldest)
};
QueuePolicy parseQueuePolicy(const std::string& text);
std::string toString(QueuePolicy policy);

/// @brief The ROS-only parameters (everything that is not a detector key).
struct NodeletOptions {
  /// Scans waiting for the worker at most. Default: 2 for drop_oldest, 1000 for process_all.
  int queue_size = 2;
  QueuePolicy queue_policy = QueuePolicy::kDropOldest;
  /// Frame in which keyframe poses are looked up with tf2 at each scan's stamp ("" = no
  /// lookups: keyframes carry no pose and loop_markers are not published).
  std::string fixed_frame;
  /// Seconds to wait for the transform at a scan's stamp to arrive.
  double tf_timeout = 0.1;
  bool publish_panorama = true;
  bool publish_matches = true;
  bool publish_markers = true;
  /// Publish `local_map` (sensor_msgs/PointCloud2: the points a local-map keyframe was rendered
  /// from, in fixed_frame when tf has it, else in the sensor frame) while someone subscribes.
  bool publish_local_map = false;
  /// Megabytes of PNG-compressed keyframe panoramas kept for the `matches` image (the oldest are
  /// dropped first; a match whose panorama is gone is drawn with its keypoints only). 0 = none.
  /// Measured: 34 KB per simulated OS1-64 panorama, 97 KB for the real OS2-128 street scan, so
  /// 128 MB hold about 3800 OS1-64 keyframes (6 minutes at 10 Hz).
  double match_image_cache_mb = 128.0;
  /// Processed scans the timings of get_status are taken over.
  int status_window = 200;
  /// Seconds between two loop_markers messages at most (a loop closure publishes at once).
  double marker_period = 0.5;

  /// @brief Problems, each naming the parameter, its value and the allowed values.
  std::vector<std::string> validate() const;
};

/// @brief Names of the ROS-only parameters.
const std::vector<std::string>& nodeletOptionNames();

/// @brief Everything the nodelet is configured with.
struct NodeletSettings {
  NodeletOptions options;
  DetectorSettings detector;
};

/// @brief The sub-namespace of the private one where the nodelet's dynamic_reconfigure server
/// keeps its values (~reconfigure); nodeletSettingsFromYaml() ignores it.
constexpr const char* kReconfigureNamespace = "reconfigure";

/// @brief Reads the ROS-only keys of @p params (a map: the private parameter namespace as YAML)
/// and hands the remaining keys to detectorSettingsFromYaml. @p what names the source in errors
/// (e.g. "parameter namespace /loop_closure"). Throws ConfigError naming the parameter, its
/// value and the allowed values, for the ROS-only keys and for the detector's (unknown keys
/// too).
NodeletSettings nodeletSettingsFromYaml(const YAML::Node& params, const std::string& what);

}  // namespace ilc
