#pragma once
/// @file test_data.h
/// @brief Locating the shared real recordings (../shared/data or $ILC_DATA_DIR) and the learned
/// models (../shared/models or $ILC_MODELS_DIR) from tests and benchmarks.
///
/// When the environment variable is set and the folder is missing, the lookup throws (the test
/// fails and says why); when it is unset and the default folder is missing, it returns "" and
/// the test skips (use ILC_SHARED_DATA_OR_SKIP).

#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "intensity_loop_closure/image/point_buffer.h"
#include "intensity_loop_closure/image/projection_config.h"

namespace ilc {
namespace test {

/// @brief The shared data folder, "" when unavailable; throws std::runtime_error when
/// $ILC_DATA_DIR is set but does not hold the data.
std::string sharedDataDir();
/// @brief The shared models folder, same rules with $ILC_MODELS_DIR.
std::string sharedModelsDir();
/// @brief The package's source folder (for config/ files).
std::string sourceDir();

/// @brief KITTI sequence 00 scan @p frame (0..5 or 15) from the shared data; throws if absent.
PointBuffer loadKittiScan(int frame);
/// @brief Scan @p frame of the real KITTI 00 revisit folder (kitti00_revisit: 52, 88, 850, 4501);
/// throws if absent.
PointBuffer loadKittiRevisitScan(int frame);
/// @brief KITTI 00's LiDAR pose of @p frame in the first LiDAR frame (poses/00.txt with
/// calib.txt's Tr, as kittiCameraToLidarPoses()); throws if the data is absent.
Eigen::Isometry3d kittiLidarPose(std::size_t frame);
/// @brief Projection configuration of a sensor preset from config/sensors/<name>.yaml
/// (e.g. "hdl64e", "os1_64", "vlp16").
ProjectionConfig sensorPreset(const std::string& name);
/// @brief A planar pose: translation (@p x, @p y, 0) metres, yaw @p yaw_deg degrees about z.
Eigen::Isometry3d poseXYYaw(double x, double y, double yaw_deg);
/// @brief @p scan as a sensor at @p pose (in the scan's own sensor frame) sees it: every point
/// moved by pose^-1, everything else kept.
PointBuffer seenFrom(const PointBuffer& scan, const Eigen::Isometry3d& pose);

}  // namespace test
}  // namespace ilc

/// Declares `const std::string var` holding the shared data folder, or skips the test.
#define ILC_SHARED_DATA_OR_SKIP(var)                                                        \
  const std::string var = ::ilc::test::sharedDataDir();                                     \
  if (var.empty()) {                                                                        \
    GTEST_SKIP() << "shared data not found (set ILC_DATA_DIR or put it in ../shared/data)"; \
  }
