// Motion within a sweep: a simulated sweep of a moving sensor, deskewed with its motion, against
// where each point truly is in the sensor frame at the start of the sweep; per-point
// times as ouster_ros and velodyne_pointcloud publish them; times from the azimuth; the cases
// where a scan is left as measured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "intensity_loop_closure/common/statistics.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/deskew.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace ilc {
namespace {

Eigen::Isometry3d pose(double x, double y, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, z);
  p.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return p;
}

TEST(SweepMotion, BetweenInvertsDisplacement) {
  SweepMotion m;
  m.linear = Eigen::Vector3d(12.0, -0.8, 0.3);
  m.angular = Eigen::Vector3d(0.05, -0.02, 0.9);
  const Eigen::Isometry3d a = pose(3.0, -2.0, 1.0, 0.1, -0.05, 2.0);
  const Eigen::Isometry3d b = a * m.displacement(0.1);
  const SweepMotion back = SweepMotion::between(a, 5.0, b, 5.1);
  EXPECT_LT((back.linear - m.linear).norm(), 1e-9);
  EXPECT_LT((back.angular - m.angular).norm(), 1e-9);
  // A constant twist: half the time is half the screw motion.
  const Eigen::Isometry3d half = m.displacement(0.05);
  EXPECT_LT(((half * half).matrix() - m.displacement(0.1).matrix()).norm(), 1e-12);
  EXPECT_THROW(SweepMotion::between(a, 1.0, b, 1.0), std::invalid_argument);
}

TEST(SweepMotion, FromAPoseTrack) {
  // Poses at 10 Hz of a sensor driving at 10 m/s along x and turning at 0.5 rad/s.
  SweepMotion truth;
  truth.linear = Eigen::Vector3d(10.0, 0.0, 0.0);
  truth.angular = Eigen::Vector3d(0.0, 0.0, 0.5);
  std::vector<StampedPose> track;
  for (int k = 0; k < 5; ++k) track.push_back({100.0 + 0.1 * k, truth.displacement(0.1 * k)});
  // A sweep from 100.15: poses at 100.15 and 100.25, interpolated.
  const auto mid = sweepMotion(track, 100.15, 0.1, 0.1);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->linear.x(), 10.0, 0.05);
  EXPECT_NEAR(mid->angular.z(), 0.5, 1e-6);
  // The last sweep (100.4 to 100.5, beyond the track): constant velocity from the one before.
  const auto last = sweepMotion(track, 100.4, 0.1, 0.1);
  ASSERT_TRUE(last);
  EXPECT_LT((last->linear - truth.linear).norm(), 1e-9);
  // Outside the track, or with only the nearest pose in reach: no motion (not "standing still").
  EXPECT_FALSE(sweepMotion(track, 99.0, 0.1, 0.1));
  EXPECT_FALSE(sweepMotion(track, 100.37, 0.1, 0.01));
}

/// One sweep in the default town (seed 1, no traffic, no noise), starting where the drive is at
/// scan @p k: along the drive itself, or at a constant velocity and yaw rate (@p constant).
struct SimulatedSweep {
  SequenceSimulator seq;
  SimScan moving;
  std::optional<SweepMotion> constant;
  PoseFunction pose_at;
  SimulatedSweep(std::size_t k, const std::string& sensor = "os1-64",
                 std::optional<SweepMotion> constant_motion = std::nullopt)
      : seq([&] {
          SequenceConfig c;
          c.lidar = lidarPreset(sensor);
          c.simulator.noise = false;
          c.traffic.cars = 0;
          c.max_scans = k + 1;
          return c;
        }()),
        constant(constant_motion) {
    const double stamp = seq.scanStamp(k);
    if (constant) {
      const Eigen::Isometry3d start = seq.poseAt(stamp);
      const SweepMotion m = *constant;
      pose_at = [start, m, stamp](double t) { return start * m.displacement(t - stamp); };
      SimulatorConfig sc;
      sc.noise = false;
      LidarSimulator(seq.caster(), seq.lidar(), sc).scan(pose_at, stamp, k, moving);
    } else {
      pose_at = [this](double t) { return seq.poseAt(t); };
      seq.render(k, moving);
    }
  }
  PointView view() const { return moving.view(); }
  /// The motion from the poses at the start and the end of the sweep, as from an odometry.
  SweepMotion motion() const {
    const double t0 = moving.stamp, t1 = moving.stamp + 0.1;
    return SweepMotion::between(pose_at(t0), t0, pose_at(t1), t1);
  }
  /// For each valid point of @p v (meant in the cloud frame at the start of the sweep): how far
  /// it is from where the point truly is in that frame, by the simulator's exact pose at the
  /// point's own time (what a sensor standing still there would measure).
  std::vector<double> errorsAgainstTruth(const PointView& v) const {
    const Eigen::Isometry3d start_inv = pose_at(moving.stamp).inverse();
    std::vector<double> errors;
    for (std::size_t i = 0; i < v.size; ++i) {
      if (!std::isfinite(v.x[i])) continue;
      const Eigen::Vector3d measured(moving.x[i], moving.y[i], moving.z[i]);
      const Eigen::Vector3d truth = start_inv * (pose_at(moving.stamp + moving.time[i]) * measured);
      errors.push_back((Eigen::Vector3d(v.x[i], v.y[i], v.z[i]) - truth).norm());
    }
    return errors;
  }
};

double fractionBelow(const std::vector<double>& v, double bound) {
  return static_cast<double>(
             std::count_if(v.begin(), v.end(), [&](double e) { return e < bound; })) /
         static_cast<double>(v.size());
}

SweepMotion turning() {
  SweepMotion m;  // 36 km/h in a 20 m radius turn
  m.linear = Eigen::Vector3d(10.0, 0.0, 0.0);
  m.angular = Eigen::Vector3d(0.0, 0.0, 0.5);
  return m;
}

TEST(Deskew, ConstantVelocitySweepAgreesWithAStillSensorAtItsStart) {
  const SimulatedSweep s(300, "os1-64", turning());
  const std::vector<double> raw = s.errorsAgainstTruth(s.view());
  // The case reaches what it tests: as measured, the points are far off (up to 1 m of driving).
  ASSERT_GT(quantile(raw, 0.5), 0.3);
  const SweepMotion m = s.motion();
  EXPECT_LT((m.linear - turning().linear).norm(), 1e-6);
  const DeskewedScan d = deskew(s.view(), m, DeskewConfig{});
  ASSERT_EQ(d.outcome, DeskewOutcome::kApplied);
  EXPECT_FALSE(d.times_from_azimuth);
  EXPECT_NEAR(d.reference_offset, 0.0, 1e-9);  // ilc simulate stamps the first column
  EXPECT_GT(d.max_shift, 0.9);
  const std::vector<double> fixed = s.errorsAgainstTruth(d.view);
  // The bound: every point within 2 cm of where a still sensor at the start sees it.
  const double worst = *std::max_element(fixed.begin(), fixed.end());
  EXPECT_LT(worst, 0.02);
  std::printf(
      "constant velocity: %zu points, worst %.4f m, median %.5f m (as measured: median "
      "%.3f m)\n",
      fixed.size(), worst, quantile(fixed, 0.5), quantile(raw, 0.5));
}

TEST(Deskew, DriveSweepWithinTheConstantVelocityModel) {
  // Scan 300 of the drive itself: its poses sway a little in roll and pitch within a sweep
  // (0.025 deg at mid-sweep), which a constant velocity cannot follow, so points at 50 m and
  // more are left up to a few cm off.
  const SimulatedSweep s(300);
  const std::vector<double> raw = s.errorsAgainstTruth(s.view());
  ASSERT_GT(quantile(raw, 0.5), 0.3);
  const DeskewedScan d = deskew(s.view(), s.motion(), DeskewConfig{});
  ASSERT_EQ(d.outcome, DeskewOutcome::kApplied);
  const std::vector<double> fixed = s.errorsAgainstTruth(d.view);
  EXPECT_GE(fractionBelow(fixed, 0.02), 0.99);
  EXPECT_LT(quantile(fixed, 0.5), 0.005);
  std::printf("drive: %.2f %% of %zu points within 2 cm (as measured %.2f %%), median %.4f m\n",
              100.0 * fractionBelow(fixed, 0.02), fixed.size(), 100.0 * fractionBelow(raw, 0.02),
              quantile(fixed, 0.5));
}

TEST(Deskew, VelodyneSweepWithPerFiringTimes) {
  const SimulatedSweep s(300, "vlp16", turning());
  const DeskewedScan d = deskew(s.view(), s.motion(), DeskewConfig{});
  ASSERT_EQ(d.outcome, DeskewOutcome::kApplied);
  const std::vector<double> raw = s.errorsAgainstTruth(s.view());
  ASSERT_GT(quantile(raw, 0.5), 0.3);
  const std::vector<double> fixed = s.errorsAgainstTruth(d.view);
  EXPECT_LT(*std::max_element(fixed.begin(), fixed.end()), 0.02);
}

TEST(Deskew, TimesFromTheAzimuth) {
  const SimulatedSweep s(300, "os1-64", turning());
  PointView v = s.view();
  v.time = nullptr;  // as KITTI: no per-point times
  DeskewConfig config;
  // The simulator's sweep starts at the rear, runs clockwise, and is stamped at its start.
  config.start_azimuth_deg = 180.0;
  config.stamp_azimuth_deg = 180.0;
  bool from_azimuth = false;
  const std::vector<float> times = pointTimes(v, config, &from_azimuth);
  ASSERT_TRUE(from_azimuth);
  ASSERT_EQ(times.size(), v.size);
  std::vector<double> errors;
  for (std::size_t i = 0; i < v.size; ++i) {
    if (std::isfinite(v.x[i])) errors.push_back(std::abs(times[i] - s.moving.time[i]));
  }
  // Ouster rows are staggered by up to a dozen columns (about 1 ms): within 2 ms, except the
  // few points whose stagger puts them across the seam.
  EXPECT_GE(fractionBelow(errors, 2e-3), 0.97);
  const DeskewedScan d = deskew(v, s.motion(), config);
  ASSERT_EQ(d.outcome, DeskewOutcome::kApplied);
  EXPECT_TRUE(d.times_from_azimuth);
  // Times off by the stagger (up to about 1.2 ms) leave the points off by up to that much
  // driving and turning (1.2 cm at 10 m/s, 3 cm at 50 m for 0.5 rad/s): at least 9/10 of the
  // distortion removed, the median within 2 cm.
  const std::vector<double> raw = s.errorsAgainstTruth(v);
  const std::vector<double> fixed = s.errorsAgainstTruth(d.view);
  EXPECT_LT(quantile(fixed, 0.5), 0.1 * quantile(raw, 0.5));
  EXPECT_LT(quantile(fixed, 0.5), 0.02);
  std::printf("azimuth times: median %.4f m (as measured %.3f m), %.1f %% within 2 cm\n",
              quantile(fixed, 0.5), quantile(raw, 0.5), 100.0 * fractionBelow(fixed, 0.02));
  // KITTI's defaults: stamped facing forward, half a sweep after its start at the rear; a scan
  // left as measured keeps its stamp.
  EXPECT_NEAR(deskew(v, s.motion(), DeskewConfig{}).reference_offset, -0.05, 1e-9);
  EXPECT_NEAR(sweepReferenceOffset(v, DeskewConfig{}), -0.05, 1e-9);
  EXPECT_EQ(deskew(v, std::nullopt, DeskewConfig{}).reference_offset, 0.0);
}

TEST(Deskew, ScansLeftAsMeasured) {
  const SimulatedSweep s(300);
  const PointView v = s.view();
  // No pose source: counted, the scan as it is.
  const DeskewedScan none = deskew(v, std::nullopt, DeskewConfig{});
  EXPECT_EQ(none.outcome, DeskewOutcome::kNoMotion);
  EXPECT_EQ(none.view.x, v.x);
  // A motion no vehicle makes (a bad pose): not applied.
  SweepMotion wild;
  wild.linear = Eigen::Vector3d(400.0, 0.0, 0.0);
  EXPECT_EQ(deskew(v, wild, DeskewConfig{}).outcome, DeskewOutcome::kBadMotion);
  wild.linear = Eigen::Vector3d(std::nan(""), 0.0, 0.0);
  EXPECT_EQ(deskew(v, wild, DeskewConfig{}).outcome, DeskewOutcome::kBadMotion);
  // No times, and azimuth times off.
  PointView untimed = v;
  untimed.time = nullptr;
  DeskewConfig no_azimuth;
  no_azimuth.azimuth_times = false;
  EXPECT_EQ(deskew(untimed, s.motion(), no_azimuth).outcome, DeskewOutcome::kNoTimes);
  DeskewConfig off;
  off.enabled = false;
  EXPECT_EQ(deskew(v, s.motion(), off).outcome, DeskewOutcome::kDisabled);
  EXPECT_FALSE(DeskewConfig{}.validate().size());
  DeskewConfig bad;
  bad.sweep_period = 0.0;
  EXPECT_EQ(bad.validate().size(), 1U);
}

TEST(Deskew, PerPointTimesOfOusterAndVelodyneClouds) {
  // ouster_ros: `t`, uint32 nanoseconds from header.stamp.
  {
    const SimulatedSweep s(10);
    const PackedCloud cloud = packOusterCloud(s.moving, s.seq.lidar());
    DecodeStats stats;
    const PointBuffer b = decodeCloud(cloud.raw(), DecodeOptions{}, &stats);
    EXPECT_EQ(stats.time_field, "t");
    ASSERT_EQ(b.time.size(), b.size());
    const auto [lo, hi] = std::minmax_element(b.time.begin(), b.time.end());
    EXPECT_NEAR(*lo, 0.0, 1e-6);
    EXPECT_NEAR(*hi, 0.1 * 1023.0 / 1024.0, 1e-6);
    DecodeOptions none;
    none.time_field = "none";
    EXPECT_TRUE(decodeCloud(cloud.raw(), none).time.empty());
  }
  // velodyne_pointcloud: `time`, float32 seconds from header.stamp.
  {
    const SimulatedSweep s(10, "vlp16");
    const PackedCloud cloud = packVelodyneCloud(s.moving, s.seq.lidar());
    DecodeStats stats;
    const PointBuffer b = decodeCloud(cloud.raw(), DecodeOptions{}, &stats);
    EXPECT_EQ(stats.time_field, "time");
    ASSERT_EQ(b.time.size(), b.size());
    const auto [lo, hi] = std::minmax_element(b.time.begin(), b.time.end());
    EXPECT_NEAR(*lo, 0.0, 1e-6);
    EXPECT_GT(*hi, 0.098);
    EXPECT_LT(*hi, 0.1);
    EXPECT_NE(b.view().time, nullptr);
  }
  // Absolute float64 seconds (e.g. Hesai's `timestamp`): relative to the stamp.
  {
    RawCloud c;
    c.fields = {{"x", 0, 7, 1},
                {"y", 4, 7, 1},
                {"z", 8, 7, 1},
                {"intensity", 12, 7, 1},
                {"timestamp", 16, 8, 1}};
    c.height = 1;
    c.width = 2;
    c.point_step = 24;
    c.row_step = 48;
    std::vector<uint8_t> data(48, 0);
    const float one = 1.0f;
    for (int k = 0; k < 2; ++k) {
      std::memcpy(data.data() + 24 * k, &one, 4);
      const double t = 1.7e9 + 0.25 + 0.05 * k;
      std::memcpy(data.data() + 24 * k + 16, &t, 8);
    }
    c.data = data.data();
    c.data_size = data.size();
    DecodeOptions o;
    o.stamp = 1.7e9 + 0.25;
    const PointBuffer b = decodeCloud(c, o);
    ASSERT_EQ(b.time.size(), 2U);
    EXPECT_NEAR(b.time[0], 0.0, 1e-6);
    EXPECT_NEAR(b.time[1], 0.05, 1e-6);
  }
}

}  // namespace
}  // namespace ilc
