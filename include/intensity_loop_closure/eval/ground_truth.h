#pragma once
/// @file ground_truth.h
/// @brief Ground-truth trajectories for the evaluation: the pose file formats (TUM, KITTI with a
/// times file, Newer College CSV), KITTI's camera-to-LiDAR calibration, and the association of
/// scan stamps to poses within a tolerance.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/image/deskew.h"

namespace ilc {

/// @brief The ground-truth file formats.
enum class PoseFormat {
  kTum,           ///< "t x y z qx qy qz qw" per line, '#' comments
  kKitti,         ///< 3x4 row-major matrix per line, stamps from a separate times file
  kNewerCollege,  ///< "sec,nsec,x,y,z,qx,qy,qz,qw" per line, optional header line
};
/// @brief "tum", "kitti", "newer-college"; throws std::invalid_argument otherwise.
PoseFormat parsePoseFormat(const std::string& text);
std::string toString(PoseFormat format);

/// @brief A pose with its time.
struct StampedPose {
  double stamp = 0.0;  ///< seconds
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

/// @brief Reads a Newer College ground-truth CSV: "sec,nsec,x,y,z,qx,qy,qz,qw" (seconds,
/// nanoseconds, metres, unit quaternion). The first line may be a header (any line that does not
/// start with a number, e.g. "#sec,nsec,..."); later '#' lines are comments. Throws IoError,
/// FormatError naming the file and the line.
std::vector<StampedPose> readNewerCollegePoses(const std::string& path);

/// @brief Reads a KITTI times file: one number (seconds) per line. Throws IoError, FormatError.
std::vector<double> readKittiTimes(const std::string& path);

/// @brief The "Tr:" entry of a KITTI calib.txt: the transform from the Velodyne frame to the
/// left camera frame (p_cam = Tr * p_velo), its rotation made exactly orthonormal (the nearest
/// rotation; the file's is orthonormal to about 1e-7). Throws IoError, FormatError (no or a
/// malformed Tr).
Eigen::Isometry3d readKittiCalibTr(const std::string& path);

/// @brief KITTI's poses/NN.txt give the left camera in the first camera frame; the LiDAR poses in
/// the first LiDAR frame are Tr^-1 * P_k * Tr.
std::vector<Eigen::Isometry3d> kittiCameraToLidarPoses(const std::vector<Eigen::Isometry3d>& poses,
                                                       const Eigen::Isometry3d& tr);

/// @brief Reads a ground-truth trajectory of @p format. KITTI needs @p times_path (its line count
/// must equal the pose count). Throws std::invalid_argument for a missing times file, IoError,
/// FormatError naming the file and the line.
std::vector<StampedPose> readGroundTruth(const std::string& path, PoseFormat format,
                                         const std::string& times_path = "");

/// @brief @p poses sorted by stamp, equal stamps in their given order (the order associatePose()
/// and sweepMotion() expect).
std::vector<StampedPose> sortedByStamp(std::vector<StampedPose> poses);

/// @brief Poses for a sequence of scan stamps.
struct PoseAssociation {
  std::vector<std::optional<Eigen::Isometry3d>> poses;  ///< per stamp, nullopt: no pose
  std::size_t exact = 0;         ///< a pose with the very stamp (within 1 microsecond)
  std::size_t interpolated = 0;  ///< between two poses that bracket the stamp
  std::size_t nearest = 0;       ///< the nearest pose (only one side within tolerance)
  std::size_t missing = 0;       ///< no pose within tolerance
  double max_offset = 0.0;       ///< seconds, largest |stamp - pose stamp| used
};

/// @brief Gives each stamp a pose from @p trajectory (sorted by stamp here if it is not).
///
/// Rule: when a pose lies within 1 microsecond of the stamp it is taken as is; otherwise when the
/// poses just before and just after the stamp are both within @p tolerance seconds, the pose is
/// interpolated between them (translation linearly, rotation by slerp); otherwise the nearer of
/// the two is taken if it is within @p tolerance; otherwise the stamp has no pose.
/// Throws std::invalid_argument for a negative or non-finite tolerance.
PoseAssociation associatePoses(const std::vector<double>& stamps,
                               std::vector<StampedPose> trajectory, double tolerance);

/// @brief The same rule for one stamp, for stamps that come one at a time: @p sorted must be
/// sorted by stamp (not checked). Counts the kind of association (and max_offset) in
/// @p counts; does not append to counts.poses.
std::optional<Eigen::Isometry3d> associatePose(const std::vector<StampedPose>& sorted, double stamp,
                                               double tolerance, PoseAssociation& counts);

/// @brief The sensor's motion over the sweep that starts at @p t and lasts @p period seconds, from
/// a pose track (@p sorted by stamp, not checked): the constant velocity between the poses at t
/// and t + period; where the track does not reach t + period yet, between t - period and t. A
/// pose is taken only at a stamp of the track or between two that bracket it within
/// @p tolerance (never the nearest alone: that would read as standing still). nullopt when the
/// track has neither pair.
std::optional<SweepMotion> sweepMotion(const std::vector<StampedPose>& sorted, double t,
                                       double period, double tolerance);

}  // namespace ilc
