#pragma once
/// @file bag_writer.h
/// @brief Writing simulated sequences as ROS 1 bags (rosbag::Bag, no roscore): point clouds as
/// sensor_msgs/PointCloud2 on the driver's topic, ground truth on /tf (tf2_msgs/TFMessage),
/// noisy odometry (nav_msgs/Odometry) and
/// strings such as the Ouster metadata.

#include <cstddef>
#include <memory>
#include <string>

#include <sensor_msgs/PointCloud2.h>
#include <Eigen/Geometry>

#include "intensity_loop_closure/sim/sim_output.h"

namespace rosbag {
class Bag;
}

namespace ilc {

/// @brief The PointCloud2 message of a packed cloud (header stamp and frame from the cloud).
sensor_msgs::PointCloud2 toPointCloud2(const PackedCloud& cloud);

/// @brief Bag options.
struct BagWriterOptions {
  std::string compression = "lz4";  ///< "none", "lz4" (as the shared real bags) or "bz2"
  uint32_t chunk_size = 1U << 22;   ///< bytes per chunk
};

/// @brief Appends messages to a new bag. Throws std::runtime_error when the bag cannot be
/// opened or written, std::invalid_argument for a bad option.
class BagWriter {
 public:
  BagWriter(const std::string& path, const BagWriterOptions& options = {});
  ~BagWriter();
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  /// @brief A PointCloud2 at the cloud's stamp.
  void writeCloud(const std::string& topic, const PackedCloud& cloud);
  /// @brief A /tf message with one transform parent -> child (child frame in the parent frame).
  void writeTransform(const std::string& topic, double stamp, const std::string& parent,
                      const std::string& child, const Eigen::Isometry3d& pose);
  /// @brief A nav_msgs/Odometry: the pose of @p child in @p frame with a diagonal covariance (x y
  /// z roll pitch yaw variances, m^2 and rad^2); no twist.
  void writeOdometry(const std::string& topic, double stamp, const std::string& frame,
                     const std::string& child, const Eigen::Isometry3d& pose,
                     const Eigen::Matrix<double, 6, 1>& variances);
  /// @brief A std_msgs/String (e.g. /os_node/metadata).
  void writeString(const std::string& topic, double stamp, const std::string& text);
  /// @brief Closes the bag (also done by the destructor).
  void close();
  std::size_t messageCount() const { return messages_; }

 private:
  std::unique_ptr<rosbag::Bag> bag_;
  std::size_t messages_ = 0;
};

}  // namespace ilc
