#pragma once
/// @file deskew.h
/// @brief Motion within a sweep: every point of a scan moved to where the sensor was at the start
/// of its sweep, the one time that a keyframe's stamp and pose refer to everywhere in the package.
///
/// A spinning LiDAR takes a sweep (0.1 s at 10 Hz) to measure one scan; a car at town speed moves
/// about 1 m meanwhile, and each point is measured in the sensor frame of its own time. Deskewing
/// expresses every point in the sensor frame at the **start of the sweep** (the earliest point
/// time), using a constant velocity over the sweep: the twist that carries the pose at the start
/// to the pose at the end, from the odometry or tf the scans come with. The start is the stamp
/// ouster_ros and velodyne_pointcloud give a cloud (and ilc simulate its ground truth), so for
/// them a keyframe's stamp is the cloud's. Per-point times come from the driver (decodeCloud
/// reads them) or, for clouds without them (KITTI), from each point's azimuth and the direction
/// of rotation.

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "intensity_loop_closure/image/point_view.h"

namespace ilc {

/// @brief Constant velocity of the sensor over one sweep, in its frame at the sweep's start.
struct SweepMotion {
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();   ///< m/s
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();  ///< rad/s

  /// @brief The constant twist that carries pose @p a (at @p t_a) to pose @p b (at @p t_b);
  /// poses are world_T_sensor. Throws std::invalid_argument when t_b == t_a.
  static SweepMotion between(const Eigen::Isometry3d& a, double t_a, const Eigen::Isometry3d& b,
                             double t_b);
  /// @brief The sensor pose @p dt seconds later in the frame at time 0 (the twist's exponential).
  Eigen::Isometry3d displacement(double dt) const;
};

/// @brief How scans are deskewed (`deskew:` in the configuration).
struct DeskewConfig {
  bool enabled = true;  ///< deskew whenever a motion is known (a pose source and point times)
  /// Clouds without per-point time: times from the azimuth (false: such scans are not deskewed).
  bool azimuth_times = true;
  bool clockwise = true;  ///< rotation seen from above (Velodyne and Ouster spin clockwise)
  /// Azimuth-derived times: where the sweep starts and ends (deg, x forward, y left), and the
  /// azimuth the sensor faces at the cloud's stamp. The defaults are KITTI's: its sweeps start
  /// and end at the rear, and a scan is stamped when the sensor faces forward (the camera
  /// trigger), so its times run from -period/2 to +period/2.
  double start_azimuth_deg = 180.0;
  double stamp_azimuth_deg = 0.0;
  double sweep_period = 0.1;  ///< seconds per revolution (azimuth times and the motion's span)
  double max_speed = 60.0;    ///< m/s: a faster motion is taken for a bad pose, scan undeskewed
  double max_turn_rate_deg = 180.0;  ///< deg/s: same for the rotation

  /// @brief Problems with the values; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief What deskew() did with a scan.
enum class DeskewOutcome {
  kApplied,    ///< points moved to the start of the sweep
  kDisabled,   ///< deskew.enabled is false
  kNoMotion,   ///< no pose source for the sweep: the scan is used as measured
  kNoTimes,    ///< no per-point times and azimuth_times off
  kBadMotion,  ///< the motion is faster than max_speed / max_turn_rate_deg, or not finite
};

/// @brief Short name ("applied", "disabled", "no_motion", "no_times", "bad_motion").
std::string toString(DeskewOutcome outcome);

/// @brief A deskewed scan: its own x, y, z and the input's other arrays.
struct DeskewedScan {
  DeskewedScan() = default;
  DeskewedScan(DeskewedScan&&) = default;  // the arrays keep their storage: view stays valid
  DeskewedScan& operator=(DeskewedScan&&) = default;
  DeskewedScan(const DeskewedScan&) = delete;  // a copy's view would point at the original
  DeskewedScan& operator=(const DeskewedScan&) = delete;

  DeskewOutcome outcome = DeskewOutcome::kNoMotion;
  bool times_from_azimuth = false;
  /// Seconds from the cloud's stamp to the time the points refer to, a keyframe's stamp being the
  /// cloud's plus this: the start of the sweep (the earliest point time: 0 for ouster_ros,
  /// velodyne_pointcloud and ilc simulate) whenever the driver gives times, deskewed or not; for
  /// azimuth times (KITTI: -sweep_period/2) only when deskewed, else 0 (the cloud's stamp).
  double reference_offset = 0.0;
  double span = 0.0;           ///< seconds between the earliest and the latest point time
  double max_shift = 0.0;      ///< metres: the largest correction of a point (of every 8th point)
  std::vector<float> x, y, z;  ///< deskewed coordinates (empty unless applied)
  /// The scan to process: the input view, with x, y, z pointing at the arrays above when applied.
  /// Valid while this object and the input's arrays live.
  PointView view;
};

/// @brief Seconds from the cloud's stamp per point: the driver's times when @p scan has them,
/// else from the azimuth (config.azimuth_times), else empty. Points without a finite time get
/// the earliest time.
std::vector<float> pointTimes(const PointView& scan, const DeskewConfig& config,
                              bool* from_azimuth = nullptr);

/// @brief Seconds from the cloud's stamp to the start of the sweep of @p scan: the earliest of its
/// per-point times, or where azimuth-derived times start, or 0 when it has neither (the stamp
/// is then all there is): where to look up the motion. A keyframe's stamp is the cloud's plus
/// DeskewedScan::reference_offset, the same except for azimuth times left undeskewed.
double sweepReferenceOffset(const PointView& scan, const DeskewConfig& config);

/// @brief Moves the points of @p scan to the start of its sweep with @p motion (nullopt: no pose
/// source). Never throws for a bad motion: the outcome says why the scan was left as it is.
DeskewedScan deskew(const PointView& scan, const std::optional<SweepMotion>& motion,
                    const DeskewConfig& config);
/// @brief Same into @p out, reusing its arrays (a caller that deskews scan after scan).
void deskew(const PointView& scan, const std::optional<SweepMotion>& motion,
            const DeskewConfig& config, DeskewedScan& out);

}  // namespace ilc
