#pragma once
/// @file sim_output.h
/// @brief Simulated scans in the real drivers' byte layouts (ouster_ros PointOS organised
/// clouds, velodyne_pointcloud XYZIRT), as ROS-free packed clouds with a RawCloud view;
/// ground-truth pose files (TUM, KITTI); a KITTI-style sequence folder; and the Ouster
/// metadata JSON that ouster_ros publishes on /os_node/metadata.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/sim/lidar_model.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"

namespace ilc {

/// @brief An owning packed point cloud: the content of a sensor_msgs/PointCloud2 without ROS.
struct PackedCloud {
  std::vector<CloudField> fields;
  uint32_t height = 0;      ///< rows (1 when unorganised)
  uint32_t width = 0;       ///< points per row
  uint32_t point_step = 0;  ///< bytes per point
  uint32_t row_step = 0;    ///< bytes per row
  bool is_dense = false;    ///< false when some points are NaN
  std::vector<uint8_t> data;
  std::string frame_id;
  double stamp = 0.0;  ///< header.stamp, seconds

  /// @brief A non-owning view for decodeCloud(); valid while this cloud lives unchanged.
  RawCloud raw() const;
};

/// @brief ouster_ros "original" PointOS layout (48 bytes: x y z [1.0f] intensity t reflectivity
/// ring ambient [pad] range [pad]), organised rows x columns, destaggered, NaN xyz where there
/// is no return, is_dense false; header.stamp = the scan's first column.
PackedCloud packOusterCloud(const SimScan& scan, const LidarConfig& lidar);

/// @brief velodyne_pointcloud PointXYZIRT (22 bytes: x y z intensity ring time), returns only,
/// column by column in firing order, ring 0 = lowest beam, time = seconds after header.stamp,
/// header.stamp = the earliest point's time, is_dense true. With @p organised, the layout of its
/// `organize_cloud: true`: one row per firing (height = columns), one column per beam at its
/// ring (width = beams), NaN x y z and intensity where a beam had no return (ring and time still
/// set), is_dense false.
PackedCloud packVelodyneCloud(const SimScan& scan, const LidarConfig& lidar,
                              bool organised = false);

/// @brief The layout of the sensor's family.
PackedCloud packCloud(const SimScan& scan, const LidarConfig& lidar);

/// @brief One TUM trajectory line: "stamp x y z qx qy qz qw" (seconds, metres).
std::string formatTumPose(double stamp, const Eigen::Isometry3d& pose);
/// @brief One KITTI pose line: the top 3 x 4 of the matrix, row-major.
std::string formatKittiPose(const Eigen::Isometry3d& pose);
/// @brief Writes a TUM trajectory file (atomically). Throws IoError, std::invalid_argument.
void writeTumPoses(const std::string& path, const std::vector<double>& stamps,
                   const std::vector<Eigen::Isometry3d>& poses);
/// @brief Writes a KITTI pose file (atomically), each pose relative to the first when
/// @p relative_to_first (as KITTI's poses/NN.txt are).
void writeKittiPoses(const std::string& path, const std::vector<Eigen::Isometry3d>& poses,
                     bool relative_to_first = true);
/// @brief Reads a TUM trajectory file. Throws IoError, FormatError.
std::vector<std::pair<double, Eigen::Isometry3d>> readTumPoses(const std::string& path);
/// @brief Reads a KITTI pose file. Throws IoError, FormatError.
std::vector<Eigen::Isometry3d> readKittiPoses(const std::string& path);

/// @brief Writes a KITTI-odometry-style folder: ROOT/sequences/NN/{velodyne/NNNNNN.bin,
/// times.txt, calib.txt, poses.txt} and ROOT/poses/NN.txt. The .bin files hold the returns as
/// float32 x, y, z, intensity (8-bit sensors divided by 255, as KITTI's reflectance; Ouster
/// signal unchanged). The poses are of the LiDAR frame, so calib.txt's Tr is the identity.
class KittiSequenceWriter {
 public:
  /// @brief Creates the folders. Throws IoError.
  KittiSequenceWriter(const std::string& root, int sequence = 0);
  /// @brief Writes scan number size() and remembers its time and pose.
  void add(const SimScan& scan, const LidarConfig& lidar, double stamp,
           const Eigen::Isometry3d& pose);
  /// @brief Writes times.txt, calib.txt and the pose files.
  void finish();
  std::size_t size() const { return stamps_.size(); }
  /// @brief The folder of the sequence (ROOT/sequences/NN).
  const std::string& sequenceDir() const { return sequence_dir_; }

 private:
  std::string root_;
  std::string sequence_dir_;
  std::string name_;
  std::vector<double> stamps_;
  std::vector<Eigen::Isometry3d> poses_;
};

/// @brief The metadata JSON ouster_ros publishes on /os_node/metadata for this sensor (beam
/// angles, lidar mode, pixel shifts, lidar_to_sensor_transform). Empty for Velodyne sensors.
std::string ousterMetadataJson(const LidarConfig& lidar);

}  // namespace ilc
