#pragma once
/// @file test_poses.h
/// @brief A rigid pose from a position (metres) and yaw, pitch, roll (radians, applied in that
/// order: R = Rz(yaw) Ry(pitch) Rx(roll)), for tests that build transforms by hand.

#include <Eigen/Geometry>

namespace ilc {
namespace test {

inline Eigen::Isometry3d pose(double x, double y, double z, double yaw, double pitch = 0.0,
                              double roll = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

}  // namespace test
}  // namespace ilc
