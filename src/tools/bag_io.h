#pragma once
/// @file bag_io.h
/// @brief ROS 1 bag input and output for the command-line tools. The catkin build links
/// bag_io_ros.cpp (rosbag); a core-only build (ILC_CORE_ONLY, no ROS) links bag_io_none.cpp, whose
/// functions throw BagUnavailable, so `ilc` still reads KITTI, PCD and synthetic scans there.

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/point_buffer.h"
#include "intensity_loop_closure/sim/sim_output.h"

namespace ilc {

/// @brief Thrown by every bag function of a build without ROS.
class BagUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief One decoded cloud of a bag.
struct BagScan {
  PointBuffer points;
  double stamp = 0.0;    ///< header.stamp, seconds
  std::string frame_id;  ///< header.frame_id
  std::string topic;
  std::size_t index = 0;  ///< position among the topic's PointCloud2 messages (0-based)
};

/// @brief Visits up to @p max_count clouds of @p topic (empty: the bag's PointCloud2 topic), after
/// skipping the first @p first, one at a time in one pass.
void forEachBagScan(const std::string& bag, const std::string& topic, const DecodeOptions& options,
                    std::size_t first, std::size_t max_count,
                    const std::function<void(BagScan&)>& visit);

/// @brief The cloud at position @p index of @p topic; throws std::out_of_range past the end.
BagScan readBagScan(const std::string& bag, std::size_t index, const std::string& topic,
                    const DecodeOptions& options);

/// @brief Number of PointCloud2 messages on @p topic, from the bag's index.
std::size_t countBagScans(const std::string& bag, const std::string& topic);

/// @brief A bag's tf for pose lookups (ros/bag_poses.h's BagTransforms: tf2's rules, read
/// forward in time as the lookups ask).
class BagTf {
 public:
  virtual ~BagTf() = default;
  /// @brief The pose of @p frame in @p fixed at @p stamp; nullopt with tf's reason in @p why.
  virtual std::optional<Eigen::Isometry3d> lookup(const std::string& fixed,
                                                  const std::string& frame, double stamp,
                                                  std::string* why) = 0;
};

/// @brief The tf of @p bag (/tf and /tf_static).
std::unique_ptr<BagTf> openBagTf(const std::string& bag);

/// @brief The poses of a nav_msgs/Odometry topic: @p child_frame_id in @p frame_id.
struct BagOdometryTrack {
  std::vector<StampedPose> poses;  ///< in the bag's order
  std::string frame_id, child_frame_id;
  std::size_t left_out = 0;  ///< messages whose pose is not finite or not a unit quaternion
};

/// @brief The odometry on @p topic (ros/bag_poses.h's readBagOdometry). Throws
/// std::runtime_error when its messages change frame_id or child_frame_id.
BagOdometryTrack readBagOdometryTopic(const std::string& bag, const std::string& topic);

/// @brief The messages `ilc simulate` writes: clouds, tf, odometry and sensor metadata.
class SimulationBag {
 public:
  virtual ~SimulationBag() = default;
  virtual void writeCloud(const std::string& topic, const PackedCloud& cloud) = 0;
  /// @param pose child in parent (metres, quaternion)
  virtual void writeTransform(const std::string& topic, double stamp, const std::string& parent,
                              const std::string& child, const Eigen::Isometry3d& pose) = 0;
  /// @param variances x y z (m^2) and roll pitch yaw (rad^2) of the pose covariance
  /// @param child the frame whose pose it is (nav_msgs/Odometry child_frame_id)
  virtual void writeOdometry(const std::string& topic, double stamp, const std::string& frame,
                             const std::string& child, const Eigen::Isometry3d& pose,
                             const Eigen::Matrix<double, 6, 1>& variances) = 0;
  virtual void writeString(const std::string& topic, double stamp, const std::string& text) = 0;
  virtual void close() = 0;
};

/// @brief A new bag at @p path with @p compression ("none", "lz4", "bz2").
std::unique_ptr<SimulationBag> openSimulationBag(const std::string& path,
                                                 const std::string& compression);

}  // namespace ilc
