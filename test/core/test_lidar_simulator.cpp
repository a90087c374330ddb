// Rendering scans: exact ranges and Eq. 1 intensities in analytic scenes, Ouster timing and
// destaggering, motion distortion, and a scan of the town.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "intensity_loop_closure/image/spherical_projection.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace ilc {
namespace {

SimWorld plainWorld() {
  SimWorld w;
  w.open_ground = SurfaceKind::kPlain;
  w.plain_ground_beta = 0.3f;
  SimMaterial wall;
  wall.kind = SurfaceKind::kPlain;
  wall.beta = 0.5f;
  w.addMaterial(wall);
  w.finalize();
  return w;
}

PoseFunction still(double x, double y, double z, double yaw = 0.0) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, z);
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return [p](double) { return p; };
}

SimulatorConfig exact() {
  SimulatorConfig c;
  c.noise = false;
  c.motion_distortion = false;
  return c;
}

TEST(LidarSimulator, GroundRangesAreExact) {
  const SimWorld w = plainWorld();
  const RayCaster caster(w);
  const LidarConfig l = lidarPreset("os1-64");
  const LidarSimulator sim(caster, l, exact());
  const double h = 1.8;  // cloud frame above the ground; the lidar origin is 36.18 mm higher
  const SimScan s = sim.scan(still(0, 0, h), 100.0, 0);
  ASSERT_EQ(s.rows, 64);
  ASSERT_EQ(s.cols, 1024);
  int checked = 0;
  for (int r = 32; r < 64; ++r) {
    const double el = l.elevation_deg[static_cast<std::size_t>(r)] * M_PI / 180.0;
    const double expected = (h + l.lidar_origin_z) / std::sin(-el);
    for (int c = 0; c < 1024; c += 97) {
      const std::size_t i = s.index(r, c);
      // Eq. 1 at the pixel's incidence: cos = sin(-elevation) for the flat ground.
      const double signal = expectedSignal(l.intensity, 0.3, std::sin(-el), expected, false);
      if (expected > l.max_range || signal < l.intensity.detection_threshold) {
        EXPECT_EQ(s.valid[i], 0) << r;  // too far, or too weak at grazing incidence
        continue;
      }
      ASSERT_EQ(s.valid[i], 1) << r << " " << c;
      EXPECT_NEAR(s.range[i], expected, 0.5e-3 + 1e-6 * expected);  // 1 mm resolution
      EXPECT_NEAR(s.z[i], -h, 1e-3 + 1e-5 * expected);
      EXPECT_NEAR(s.intensity[i], std::round(signal), 1.0);
      ++checked;
    }
  }
  EXPECT_GT(checked, 250);  // 286 of the 352 sampled ground pixels are detected
  // The upper half sees the empty sky: no returns, NaN.
  EXPECT_EQ(s.valid[s.index(10, 100)], 0);
  EXPECT_TRUE(std::isnan(s.x[s.index(10, 100)]));
}

TEST(LidarSimulator, WallRangesAndIntensityOverDistance) {
  SimWorld w = plainWorld();
  w.has_ground = false;
  SimBox wall;
  wall.center = Eigen::Vector3f(20.5f, 0.0f, 0.0f);
  wall.half = Eigen::Vector3f(0.5f, 200.0f, 100.0f);
  w.boxes.push_back(wall);
  const RayCaster caster(w);
  LidarConfig l = lidarPreset("os1-64");
  l.intensity.near_range = 0.0;  // pure Eq. 1
  l.intensity.attenuation = 0.0;
  const LidarSimulator sim(caster, l, exact());
  // Column 512 looks along +x: the wall is 20 m ahead of the lidar origin.
  const SimScan near = sim.scan(still(0, 0, 0), 100.0, 0);
  const SimScan far = sim.scan(still(-20, 0, 0), 100.0, 0);  // twice as far
  for (const int r : {0, 20, 31, 32, 50, 63}) {
    const double el = l.elevation_deg[static_cast<std::size_t>(r)] * M_PI / 180.0;
    const std::size_t i = near.index(r, 512);
    ASSERT_EQ(near.valid[i], 1);
    EXPECT_NEAR(near.range[i], 20.0 / std::cos(el), 0.5e-3);
    EXPECT_NEAR(far.range[i], 40.0 / std::cos(el), 0.5e-3);
    EXPECT_NEAR(near.x[i], 20.0f, 1e-3f);
    // 1/rho^2 (and the cosine term is the same for both): a quarter of the signal.
    EXPECT_NEAR(far.intensity[i] / near.intensity[i], 0.25, 0.25 * 2.0 / far.intensity[i] + 1e-3);
  }
  // Off-axis columns: incidence grows, signal falls as cos(incidence) / rho^2 = cos^3 at fixed x.
  const std::size_t a = near.index(32, 512), b = near.index(32, 512 + 128);  // 45 degrees right
  const double ratio = near.intensity[b] / near.intensity[a];
  EXPECT_NEAR(ratio, std::pow(std::cos(M_PI / 4.0), 3.0), 0.01);
}

TEST(LidarSimulator, OusterColumnsAreDestaggeredAndTimed) {
  const SimWorld w = plainWorld();
  const RayCaster caster(w);
  const LidarConfig l = lidarPreset("os1-64");
  SimulatorConfig timed = exact();
  timed.motion_distortion = true;  // each column at its own time (a still sensor here)
  const LidarSimulator sim(caster, l, timed);
  const SimScan s = sim.scan(still(0, 0, 1.8), 100.0, 0);
  const double dt = l.columnPeriod();
  // Pixel (r, c) was measured at measurement column (c - shift[r]) mod 1024, like ouster_ros's
  // destaggered clouds: row 0 has shift 18, so column 0 of row 0 is the measurement 1006.
  EXPECT_NEAR(s.time[s.index(0, 0)], 1006 * dt, 1e-7);
  EXPECT_NEAR(s.time[s.index(3, 0)], 0.0, 1e-9);
  EXPECT_NEAR(s.time[s.index(1, 500)], (500 - 12) * dt, 1e-7);
  // Column 256 looks left (+y), 768 right, whatever the shifts.
  const std::size_t left = s.index(40, 256), right = s.index(41, 768);
  EXPECT_NEAR(std::atan2(s.y[left], s.x[left]), M_PI / 2.0, 1e-4);
  EXPECT_NEAR(std::atan2(s.y[right], s.x[right]), -M_PI / 2.0, 1e-4);
  EXPECT_EQ(azimuthToColumn(std::atan2(s.y[left], s.x[left]), 1024), 256);
  // Cast from one pose, a scan is taken at one instant.
  const SimScan one = LidarSimulator(caster, l, exact()).scan(still(0, 0, 1.8), 100.0, 0);
  EXPECT_EQ(*std::max_element(one.time.begin(), one.time.end()), 0.0f);
}

TEST(LidarSimulator, MovingSensorDistortsTheScanLikeARealOne) {
  SimWorld w = plainWorld();
  w.has_ground = false;
  SimBox wall;
  wall.center = Eigen::Vector3f(30.5f, 0.0f, 0.0f);
  wall.half = Eigen::Vector3f(0.5f, 200.0f, 100.0f);
  w.boxes.push_back(wall);
  const RayCaster caster(w);
  LidarConfig l = lidarPreset("os1-64");
  l.pixel_shift.clear();
  SimulatorConfig c = exact();
  c.motion_distortion = true;
  const LidarSimulator sim(caster, l, c);
  // 10 m/s towards the wall: the forward column (512) is measured 50 ms into the sweep, 0.5 m
  // closer than at the start; the points stay in the sensor frame of their own time.
  const PoseFunction moving = [](double t) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation().x() = 10.0 * (t - 100.0);
    return p;
  };
  const SimScan s = sim.scan(moving, 100.0, 0);
  const std::size_t i = s.index(32, 512);
  EXPECT_NEAR(s.time[i], 0.05, 1e-6);
  EXPECT_NEAR(s.x[i], 30.0f - 0.5f, 2e-3f);
  EXPECT_TRUE(s.pose.isApprox(moving(100.0)));
}

TEST(LidarSimulator, NoiseIsSeededAndRealistic) {
  const SimWorld w = plainWorld();
  const RayCaster caster(w);
  const LidarConfig l = lidarPreset("os1-64");
  SimulatorConfig c;
  c.motion_distortion = false;
  const LidarSimulator sim(caster, l, c);
  const SimScan a = sim.scan(still(0, 0, 1.8), 100.0, 7);
  const SimScan b = sim.scan(still(0, 0, 1.8), 100.0, 7);
  const SimScan other = sim.scan(still(0, 0, 1.8), 100.0, 8);
  EXPECT_EQ(a.range, b.range);  // the same scan index gives the same noise
  EXPECT_NE(a.range, other.range);
  const LidarSimulator exact_sim(caster, l, exact());
  const SimScan e = exact_sim.scan(still(0, 0, 1.8), 100.0, 7);
  double sq = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a.valid[i] && e.valid[i]) {
      sq += std::pow(a.range[i] - e.range[i], 2.0);
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(sq / n), l.range_noise, 0.1 * l.range_noise);  // 2 cm std
}

TEST(LidarSimulator, ScansOfTheTownLookLikeStreets) {
  SequenceConfig c;
  c.max_scans = 200;
  SequenceSimulator seq(c);
  SimScan s;
  seq.render(100, s);
  const double valid = static_cast<double>(s.validCount()) / static_cast<double>(s.size());
  // Measured 0.73..0.82 along the default route (sky above the streets gives no returns).
  EXPECT_GT(valid, 0.6);
  EXPECT_LT(valid, 0.95);
  std::map<SurfaceKind, int> seen;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.valid[i]) ++seen[static_cast<SurfaceKind>(s.surface[i])];
  }
  EXPECT_GT(seen[SurfaceKind::kFacade], 5000);
  EXPECT_GT(seen[SurfaceKind::kAsphalt], 3000);
  EXPECT_GT(seen[SurfaceKind::kMarking], 50);
  EXPECT_GT(seen[SurfaceKind::kSidewalk], 500);
  // The reflectivity channel: diffuse below 100, retro-reflectors above.
  int retro = 0;
  for (std::size_t i = 0; i < s.size(); ++i) retro += s.reflectivity[i] > 100 ? 1 : 0;
  EXPECT_GT(retro, 20);
  EXPECT_DOUBLE_EQ(s.stamp, seq.scanStamp(100));
  EXPECT_TRUE(s.pose.isApprox(seq.poseAt(s.stamp)));
}

}  // namespace
}  // namespace ilc
