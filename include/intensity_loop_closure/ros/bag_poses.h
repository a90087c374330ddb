#pragma once
/// @file bag_poses.h
/// @brief The poses a bag carries, for tools that run the detector without ROS running: tf
/// (/tf and /tf_static) looked up as a live tf2 buffer would, and nav_msgs/Odometry topics.
/// The header is free of ROS types (the implementation uses rosbag and tf2).

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace ilc {

/// @brief The bag's tf, read forward in time as the lookups ask for it.
///
/// Every /tf_static message is read first (static transforms hold at any time). /tf messages are
/// read in the bag's order up to @p lookahead seconds of bag time past the latest time asked
/// for, into a tf2 buffer that keeps @p cache seconds (as a live tf2_ros::Buffer keeps 10 s):
/// lookups stay cheap on long bags. Lookups follow tf2's rules: each link of the chain is
/// interpolated between the two transforms that bracket the time (translation linearly,
/// rotation by slerp); a time outside a link's transforms has no pose (no extrapolation).
class BagTransforms {
 public:
  /// Throws std::runtime_error when the bag cannot be opened.
  explicit BagTransforms(const std::string& bag, double lookahead = 1.0, double cache = 30.0);
  ~BagTransforms();
  BagTransforms(const BagTransforms&) = delete;
  BagTransforms& operator=(const BagTransforms&) = delete;

  /// @brief The pose of @p frame in @p fixed at @p stamp (seconds); nullopt with the reason in
  /// @p why (tf2's message) when tf does not give it.
  std::optional<Eigen::Isometry3d> lookup(const std::string& fixed, const std::string& frame,
                                          double stamp, std::string* why = nullptr);

  /// @brief Transforms read so far (static and dynamic).
  std::size_t transformsRead() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// @brief One nav_msgs/Odometry message: the pose of @p child_frame_id in @p frame_id.
struct BagOdometryPose {
  double stamp = 0.0;  ///< header.stamp, seconds
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::string frame_id;
  std::string child_frame_id;
};

/// @brief Every nav_msgs/Odometry message of @p topic, in the bag's order; a message whose pose
/// is not finite or whose quaternion is not a unit one (within 0.01) is left out and counted in
/// @p left_out. Throws std::runtime_error when the bag cannot be opened, or @p topic is missing
/// or of another type (naming the bag's Odometry topics).
std::vector<BagOdometryPose> readBagOdometry(const std::string& bag, const std::string& topic,
                                             std::size_t* left_out = nullptr);

}  // namespace ilc
