#pragma once
/// @file lidar_simulator.h
/// @brief Renders one revolution of a simulated LiDAR in a SimWorld: every beam of every column
/// is cast from the sensor pose at its own time (motion distortion, as real drivers publish
/// it), shaded (sim_surface.h) and measured (lidar_model.h: range noise, Eq. 1 intensity with
/// noise and quantisation, reflectivity, ambient).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/image/point_view.h"
#include "intensity_loop_closure/sim/lidar_model.h"
#include "intensity_loop_closure/sim/ray_caster.h"

namespace ilc {

/// @brief One simulated revolution, as an image of rows x cols pixels (row 0 = top beam).
/// Ouster: columns are destaggered (column = azimuth, as ouster_ros publishes); Velodyne:
/// columns are firing columns. Column c looks at azimuth pi * (1 - 2c/cols) (panorama.h).
struct SimScan {
  int rows = 0;
  int cols = 0;
  double stamp = 0.0;  ///< seconds: the time of the first measurement column
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< world <- cloud frame at stamp
  std::vector<float> x, y, z;          ///< metres, cloud frame at each pixel's time; NaN: none
  std::vector<float> range;            ///< metres from the lidar origin, 0 = no return
  std::vector<float> intensity;        ///< quantised signal, sensor units (0 = no return)
  std::vector<uint16_t> reflectivity;  ///< Ouster calibrated reflectivity byte
  std::vector<uint16_t> ambient;       ///< Ouster near-infrared background, photons
  /// Seconds after stamp at which the pixel was measured (all 0 without motion distortion: the
  /// scan is then cast from one pose, as if at one instant).
  std::vector<float> time;
  std::vector<uint8_t> valid;    ///< 1 = return
  std::vector<uint8_t> surface;  ///< SurfaceKind of the hit (ground-truth label), 255 = none

  /// @brief Allocates every channel for @p r x @p c pixels.
  void resize(int r, int c);
  std::size_t size() const { return valid.size(); }
  std::size_t index(int row, int col) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cols) +
           static_cast<std::size_t>(col);
  }
  /// @brief Number of pixels with a return.
  std::size_t validCount() const;
  /// @brief The scan as the core takes it: a point per pixel (x, y, z, intensity, valid, time),
  /// organised rows x cols. Valid while the scan is neither resized nor destroyed.
  PointView view() const;
};

/// @brief Options of the simulation that are not properties of the sensor.
struct SimulatorConfig {
  bool motion_distortion = true;  ///< cast each column from the pose at its own time
  bool noise = true;              ///< range and intensity noise; false: exact values (tests)
  uint64_t seed = 1;              ///< sensor noise and the fixed per-beam gain/offset errors
  Eigen::Vector3f sun_direction = Eigen::Vector3f(0.35f, 0.45f, 0.82f);  ///< world, towards the sun
  double sunlight = 2500.0;  ///< ambient photons from a sunlit white surface
  double skylight = 400.0;   ///< ambient photons from a white surface in the shade
};

/// @brief World pose of the sensor's cloud frame at time t (seconds).
using PoseFunction = std::function<Eigen::Isometry3d(double)>;

/// @brief Renders scans of one sensor. The caster (and its world) must outlive the simulator.
class LidarSimulator {
 public:
  /// @brief Throws std::invalid_argument when @p lidar is invalid.
  LidarSimulator(const RayCaster& caster, LidarConfig lidar, SimulatorConfig config = {});

  /// @brief Renders the revolution starting at @p stamp; @p scan_index seeds its noise.
  void scan(const PoseFunction& pose_at, double stamp, uint64_t scan_index, SimScan& out) const;
  SimScan scan(const PoseFunction& pose_at, double stamp, uint64_t scan_index) const;

  const LidarConfig& lidar() const { return lidar_; }
  const SimulatorConfig& config() const { return config_; }
  /// @brief The fixed per-beam gain errors (1 = none), one per row.
  const std::vector<double>& beamGain() const { return gain_; }
  /// @brief The fixed per-beam offset errors (output units), one per row.
  const std::vector<double>& beamOffset() const { return offset_; }
  /// @brief Unit direction of pixel (row, col) in the cloud frame.
  Eigen::Vector3f direction(int row, int col) const {
    return dirs_[static_cast<std::size_t>(row) * static_cast<std::size_t>(lidar_.columns) +
                 static_cast<std::size_t>(col)];
  }

 private:
  const RayCaster& caster_;
  LidarConfig lidar_;
  SimulatorConfig config_;
  std::vector<Eigen::Vector3f> dirs_;
  std::vector<double> gain_;
  std::vector<double> offset_;
};

}  // namespace ilc
