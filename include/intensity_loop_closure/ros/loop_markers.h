#pragma once
/// @file loop_markers.h
/// @brief The `loop_markers` MarkerArray: keyframe positions (one colour per session), the
/// trajectory through them, the loop-closure edges and the latest keyframe, in the fixed frame.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>
#include <Eigen/Core>

namespace ilc {

/// @brief One keyframe as drawn; the vector index is the keyframe id.
struct MarkerKeyframe {
  uint32_t session = 0;
  std::optional<Eigen::Vector3d> position;  ///< metres in the fixed frame; none without tf
};

/// @brief Marker namespaces.
constexpr const char* kKeyframeMarkers = "keyframes";
constexpr const char* kTrajectoryMarkers = "trajectory";
constexpr const char* kLoopMarkers = "loop_closures";
constexpr const char* kLatestMarker = "latest";

/// @brief Builds the markers: per session a SPHERE_LIST of its keyframes and a LINE_STRIP
/// through them (marker id = session), one LINE_LIST with a segment per loop edge (query id,
/// match id) whose two keyframes have positions, and a SPHERE at the last keyframe with a
/// position. Markers that would be empty are left out.
visualization_msgs::MarkerArray buildLoopMarkers(
    const std::vector<MarkerKeyframe>& keyframes,
    const std::vector<std::pair<uint64_t, uint64_t>>& loop_edges, const std::string& frame,
    const ros::Time& stamp);

}  // namespace ilc
