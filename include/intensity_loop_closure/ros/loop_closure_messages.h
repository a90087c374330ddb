#pragma once
/// @file loop_closure_messages.h
/// @brief The detector's results as intensity_loop_closure messages.

#include <string>

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <std_msgs/Header.h>
#include <Eigen/Geometry>

#include "intensity_loop_closure/LoopClosure.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/detector/loop_detector.h"

namespace ilc {

geometry_msgs::Transform toTransformMsg(const Eigen::Isometry3d& pose);
Eigen::Isometry3d fromTransformMsg(const geometry_msgs::Transform& transform);
geometry_msgs::Pose toPoseMsg(const Eigen::Isometry3d& pose);

/// @brief One loop closure; @p header is the query scan's (its stamp and sensor frame),
/// @p pose_frame the fixed frame the keyframe poses are in ("" when there is none).
intensity_loop_closure::LoopClosure toLoopClosureMsg(const LoopClosure& closure,
                                                     const std_msgs::Header& header,
                                                     const std::string& extractor,
                                                     const std::string& index,
                                                     const std::string& pose_frame = "");

/// @brief The result of one processed scan with all its loop closures.
intensity_loop_closure::LoopClosureArray toLoopClosureArrayMsg(
    const DetectionResult& result, const std_msgs::Header& header, const std::string& extractor,
    const std::string& index, double latency_ms, const std::string& pose_frame = "");

}  // namespace ilc
