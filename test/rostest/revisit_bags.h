#pragma once
/// @file revisit_bags.h
/// @brief Two small bags of a simulated drive that revisits a street (the package's simulator,
/// route "short": one block, then its first street again): the first bag holds scans of the
/// street, the second the scans of the revisit, restamped to follow the first at 10 Hz.
/// Ground truth: /tf odom -> sensor frame at each scan's stamp (odom = the sensor pose of the
/// first scan), and the poses returned here.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace ilc {
namespace test {

/// @brief Which scans go into the bags.
struct RevisitSpec {
  std::string sensor = "os1-64";
  std::size_t first_begin = 0, first_count = 30;      ///< scans 0-29: 30 m of the first street
  std::size_t second_begin = 480, second_count = 30;  ///< scans 480-509: the same street again
  bool motion_distortion = false;  ///< off: the ground truth is the pose of the whole scan
  /// > 0: the bags also carry a drifting odometry of the sensor frame on /odometry/noisy
  /// (nav_msgs/Odometry in odom), the simulator's model with this translation noise (m per
  /// sqrt(m); yaw 5x in degrees, as `ilc simulate --odometry-noise`), accumulated over every
  /// scan of the drive, also the ones between the two bags.
  double odometry_noise = 0.0;
  /// Non-empty: tf and odometry are of this robot base, as a robot publishes them: /tf odom ->
  /// base_frame, /tf_static base_frame -> the sensor (mounting()), and the odometry's
  /// child_frame_id is base_frame. The truth and SimulatedBag::odometry stay the sensor's poses.
  std::string base_frame;
  /// Velodyne sensors: velodyne_pointcloud's organised layout (organize_cloud:=true, a row per
  /// firing and a column per beam) instead of its list of returns.
  bool organise_cloud = false;
};

/// @brief One bag and the ground truth of its scans, in order.
struct SimulatedBag {
  std::string path;
  std::vector<double> stamps;               ///< seconds, header.stamp of each cloud
  std::vector<Eigen::Isometry3d> poses;     ///< sensor frame in odom at each stamp
  std::vector<std::size_t> scan_indices;    ///< index of each scan in the simulated drive
  std::vector<Eigen::Isometry3d> odometry;  ///< drifting odometry at each stamp (when written)
};

struct RevisitBags {
  SimulatedBag first, second;
  std::string topic;     ///< e.g. /os_cloud_node/points
  std::string frame_id;  ///< e.g. os_sensor
  std::string odom_frame = "odom";
};

/// @brief Renders the scans of @p spec and writes @p dir/first.bag and @p dir/second.bag
/// (lz4). Throws on failure.
RevisitBags writeRevisitBags(const std::string& dir, const RevisitSpec& spec = {});

/// @brief The sensor in the base frame when RevisitSpec::base_frame is set: 0.4 m forward, 1.6 m
/// up, pitched down by 2 degrees and turned by 90 degrees (a sensor mounted sideways).
Eigen::Isometry3d mounting();

/// @brief Index (in @p poses) of the pose nearest to @p position.
std::size_t nearestPose(const std::vector<Eigen::Isometry3d>& poses,
                        const Eigen::Vector3d& position);

}  // namespace test
}  // namespace ilc
