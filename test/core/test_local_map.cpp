// Local maps of sparse sensors: simulated VLP-16 scans accumulated along the drive against the
// single scan of a 64-beam sensor with the same field of view at the same pose (the panorama the
// accumulation stands in for); intensities of one surface combined; occlusion; the cases where
// the map restarts or falls back to one scan; the bounds on what it keeps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/local_map.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/image/spherical_projection.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/lidar_simulator.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace ilc {
namespace {

/// A VLP-16 drive through the default town (no traffic, no noise, no per-beam errors, each scan
/// taken at one instant), and a 64-beam sensor with the VLP-16's field of view and intensity.
struct SparseDrive {
  SequenceSimulator seq;
  LidarConfig dense;
  explicit SparseDrive(std::size_t scans)
      : seq([&] {
          SequenceConfig c;
          c.lidar = lidarPreset("vlp16");
          c.lidar.intensity.beam_gain_sigma = 0.0;
          c.lidar.intensity.beam_offset_sigma = 0.0;
          c.simulator.noise = false;
          c.simulator.motion_distortion = false;
          c.traffic.cars = 0;
          c.max_scans = scans;
          return c;
        }()),
        dense(seq.lidar()) {
    dense.elevation_deg.clear();
    dense.firing_order.clear();
    for (int r = 0; r < 64; ++r) {
      dense.elevation_deg.push_back(15.0 - 30.0 * r / 63.0);
      dense.firing_order.push_back(r);
    }
    dense.firing_offset_us.assign(64, 0.0);
  }
  Eigen::Isometry3d pose(std::size_t k) const { return seq.poseAt(seq.scanStamp(k)); }
  SimScan denseScan(std::size_t k) const {
    SimulatorConfig sc;
    sc.noise = false;
    sc.motion_distortion = false;
    const PoseFunction at = [this](double t) { return seq.poseAt(t); };
    return LidarSimulator(seq.caster(), dense, sc).scan(at, seq.scanStamp(k), k);
  }
};

ProjectionConfig vlp16Projection() { return loadSensorPreset("vlp16").projection; }

struct Agreement {
  double coverage = 0.0;   ///< dense pixels with a return that the other image has (or filled)
  double range = 0.0;      ///< of the pixels measured in both: range within 5 %
  double intensity = 0.0;  ///< of the pixels measured in both: raw intensity within 15 %
  int both = 0;
};

Agreement agreement(const Panorama& dense, const Panorama& other) {
  Agreement a;
  int dense_valid = 0, covered = 0, range_ok = 0, intensity_ok = 0;
  for (int r = 0; r < dense.rows(); ++r) {
    for (int c = 0; c < dense.cols(); ++c) {
      if (dense.mask.at<uint8_t>(r, c) != kPixelMeasured) continue;
      ++dense_valid;
      const uint8_t m = other.mask.at<uint8_t>(r, c);
      if (m == kPixelEmpty) continue;
      ++covered;
      if (m != kPixelMeasured) continue;
      ++a.both;
      const float rd = dense.range.at<float>(r, c), ro = other.range.at<float>(r, c);
      if (std::fabs(rd - ro) <= 0.05f * rd) ++range_ok;
      const float id = dense.raw_intensity.at<float>(r, c);
      const float io = other.raw_intensity.at<float>(r, c);
      if (std::fabs(id - io) <= 0.15f * id + 1.0f) ++intensity_ok;  // 1: a quantisation step
    }
  }
  a.coverage = static_cast<double>(covered) / std::max(dense_valid, 1);
  a.range = static_cast<double>(range_ok) / std::max(a.both, 1);
  a.intensity = static_cast<double>(intensity_ok) / std::max(a.both, 1);
  return a;
}

TEST(LocalMap, AccumulatedVlp16ScansReproduceTheDenseSensorsPanorama) {
  // Scan 200 of the drive (mid-street, 10 m/s): the scans of the default local map up to it
  // (eight), registered by their exact poses, against a 64-beam scan at scan 200's pose.
  constexpr std::size_t k = 200;
  SparseDrive drive(k + 1);
  LocalMapConfig lc;
  lc.enabled = true;
  ProjectionConfig projection = vlp16Projection();
  LocalMap map(lc, projection);
  SimScan s;
  const auto first = k + 1 - static_cast<std::size_t>(lc.scans);
  for (std::size_t i = first; i <= k; ++i) {
    drive.seq.render(i, s);
    EXPECT_EQ(map.add(s.view(), drive.seq.scanStamp(i), drive.pose(i)),
              LocalMapOutcome::kAccumulated)
        << i;
  }
  ASSERT_EQ(map.scans(), static_cast<std::size_t>(lc.scans));
  const Panorama accumulated = map.render();
  ASSERT_EQ(accumulated.rows(), 64);
  ASSERT_EQ(accumulated.cols(), projection.width);

  // The reference: the dense sensor's single scan on the same 64 x 1024 grid.
  const SimScan dense_scan = drive.denseScan(k);
  ProjectionConfig dense_projection = projection;
  dense_projection.mode = ProjectionMode::kSpherical;
  dense_projection.height = 64;
  const Panorama dense = PanoramaBuilder(dense_projection).build(dense_scan.view());
  // The VLP-16's own scan alone, on the same grid (rows between its beams interpolated).
  LocalMap single(lc, projection);
  EXPECT_EQ(single.add(s.view(), drive.seq.scanStamp(k), std::nullopt), LocalMapOutcome::kNoPose);
  const Panorama one = single.render();

  const Agreement a = agreement(dense, accumulated);
  const Agreement b = agreement(dense, one);
  std::printf("local map of %d scans: coverage %.3f, range %.3f, intensity %.3f (%d pixels)\n",
              lc.scans, a.coverage, a.range, a.intensity, a.both);
  std::printf("one VLP-16 scan:       coverage %.3f, range %.3f, intensity %.3f (%d pixels)\n",
              b.coverage, b.range, b.intensity, b.both);
  // Stated agreement: nine in ten of the dense sensor's returns are there, and where both
  // images measured a pixel, nine in ten agree in range within 5 % and eight in ten in
  // intensity within 15 %.
  EXPECT_GE(a.coverage, 0.90);
  EXPECT_GE(a.range, 0.90);
  EXPECT_GE(a.intensity, 0.80);
  // And the accumulation measures far more of the dense image than one scan does.
  EXPECT_GT(a.both, 2 * b.both);

  // What it is for: the package's default extractor (config/loop_closure.yaml: FAST-ORB, 300 at
  // most, rows doubled) finds keypoints on it; the goal is 150 per keyframe.
  const auto extractor = createFeatureExtractor(
      loadDetectorSettings(configDir() + "/loop_closure.yaml").detector.features);
  const std::size_t on_map = extractor->extract(accumulated).size();
  ProjectionConfig sixteen_rows = projection;  // the scan's own 16 rows, by elevation
  sixteen_rows.mode = ProjectionMode::kSpherical;
  const std::size_t on_one =
      extractor->extract(PanoramaBuilder(sixteen_rows).build(s.view())).size();
  std::printf("ORB keypoints: local map %zu, one 16-row scan %zu\n", on_map, on_one);
  EXPECT_GE(on_map, 150u);
  std::printf("ORB keypoints of the dense sensor: %zu\n", extractor->extract(dense).size());

  // Registration: where both measured a pixel, the two 3D points lie within the pixel's
  // footprint of each other (0.35 x 0.47 degrees: 0.15 m at 20 m) at the median.
  std::vector<double> apart;
  for (int r = 0; r < dense.rows(); ++r) {
    for (int c = 0; c < dense.cols(); ++c) {
      if (dense.mask.at<uint8_t>(r, c) != kPixelMeasured ||
          accumulated.mask.at<uint8_t>(r, c) != kPixelMeasured)
        continue;
      apart.push_back(
          cv::norm(dense.points.at<cv::Vec3f>(r, c) - accumulated.points.at<cv::Vec3f>(r, c)));
    }
  }
  ASSERT_FALSE(apart.empty());
  std::nth_element(apart.begin(), apart.begin() + static_cast<std::ptrdiff_t>(apart.size() / 2),
                   apart.end());
  const double median_apart = apart[apart.size() / 2];
  std::printf("3D points of a pixel: %.3f m apart at the median\n", median_apart);
  EXPECT_LE(median_apart, 0.15);
}

/// A wall 10 m ahead (a 1 m x 1 m patch of points every 5 cm), seen with intensity @p value.
PointBuffer wall(double distance, float value) {
  PointBuffer b;
  std::vector<float> x, y, z;
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 20; ++j) {
      x.push_back(static_cast<float>(distance));
      y.push_back(-0.5f + 0.05f * static_cast<float>(i));
      z.push_back(-0.5f + 0.05f * static_cast<float>(j));
    }
  }
  b.resize(x.size(), false, false);
  b.x = x;
  b.y = y;
  b.z = z;
  for (std::size_t i = 0; i < x.size(); ++i) {
    b.intensity[i] = value;
    b.valid[i] = 1;
  }
  return b;
}

Eigen::Isometry3d at(double x) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation().x() = x;
  return p;
}

/// The pixel straight ahead (azimuth 0, elevation 0) of a local map's panorama.
cv::Point ahead(const LocalMap& map) {
  const ProjectionConfig& p = map.projection();
  constexpr float kDeg = kPi / 180.0f;
  const int row = elevationToRow(0.0f, static_cast<float>(p.fov_up_deg) * kDeg,
                                 static_cast<float>(p.fov_down_deg) * kDeg, p.height);
  return {p.width / 2, row};
}

TEST(LocalMap, CombinesTheIntensitiesOfOneSurfaceAndKeepsTheNearestSurface) {
  ProjectionConfig projection = vlp16Projection();
  projection.fill_empty_rows = false;
  projection.fill_isolated_pixels = false;
  LocalMapConfig lc;
  lc.enabled = true;
  LocalMap map(lc, projection);
  // The same wall (at x = 11 in the world) seen from x = 0 with intensity 10 and from x = 1
  // with 30: the mean, 20, wherever both land in one pixel.
  const PointBuffer first = wall(11.0, 10.0f);
  const PointBuffer second = wall(10.0, 30.0f);
  map.add(first.view(), 0.0, at(0.0));
  EXPECT_EQ(map.add(second.view(), 0.1, at(1.0)), LocalMapOutcome::kAccumulated);
  ASSERT_EQ(map.scans(), 2u);
  const Panorama pano = map.render();
  const cv::Point a = ahead(map);
  ASSERT_EQ(pano.mask.at<uint8_t>(a), kPixelMeasured);
  EXPECT_NEAR(pano.range.at<float>(a), 10.0f, 0.05f);
  EXPECT_NEAR(pano.raw_intensity.at<float>(a), 20.0f, 1e-3f);
  // Something 2 m nearer in front of the wall (a third scan): it hides the wall, and its own
  // intensity is the pixel's, not mixed with the wall's.
  const PointBuffer occluder = wall(8.0 - 2.0, 200.0f);
  EXPECT_EQ(map.add(occluder.view(), 0.2, at(2.0)), LocalMapOutcome::kAccumulated);
  const Panorama occluded = map.render();
  EXPECT_NEAR(occluded.range.at<float>(a), 6.0f, 0.05f);
  EXPECT_FLOAT_EQ(occluded.raw_intensity.at<float>(a), 200.0f);
  EXPECT_GT(occluded.points_occluded, 0u);
  // The cloud for display: every kept point, in the newest scan's frame.
  const PointBuffer cloud = map.cloud();
  ASSERT_EQ(cloud.size(), map.points());
  EXPECT_NEAR(cloud.x[0], 9.0f, 1e-4f);  // the first wall point, 11 - 2 m ahead
}

TEST(LocalMap, RestartsOnAGapOrAJumpAndFallsBackToOneScanWithoutAPose) {
  LocalMapConfig lc;
  lc.enabled = true;
  LocalMap map(lc, vlp16Projection());
  const PointBuffer w = wall(10.0, 50.0f);
  EXPECT_EQ(map.add(w.view(), 0.0, at(0.0)), LocalMapOutcome::kAccumulated);  // empty map
  EXPECT_EQ(map.add(w.view(), 0.1, at(1.0)), LocalMapOutcome::kAccumulated);
  EXPECT_EQ(map.scans(), 2u);
  // No pose: the scan alone, and the next posed scan starts a new map.
  EXPECT_EQ(map.add(w.view(), 0.2, std::nullopt), LocalMapOutcome::kNoPose);
  EXPECT_EQ(map.scans(), 1u);
  EXPECT_EQ(map.add(w.view(), 0.3, at(2.0)), LocalMapOutcome::kRestarted);
  EXPECT_EQ(map.scans(), 1u);
  EXPECT_EQ(map.add(w.view(), 0.4, at(3.0)), LocalMapOutcome::kAccumulated);
  // A pose late by more than max_gap, a jump of more than max_jump, time running backwards.
  EXPECT_EQ(map.add(w.view(), 0.4 + lc.max_gap + 0.1, at(4.0)), LocalMapOutcome::kRestarted);
  EXPECT_EQ(map.scans(), 1u);
  EXPECT_EQ(map.add(w.view(), 1.6, at(4.0 + lc.max_jump + 1.0)), LocalMapOutcome::kRestarted);
  EXPECT_EQ(map.add(w.view(), 1.5, at(10.5)), LocalMapOutcome::kRestarted);
  EXPECT_EQ(map.scans(), 1u);
}

TEST(LocalMap, KeepsAtMostItsScansDistanceAndPointsAndReplacesAScanStandingStill) {
  LocalMapConfig lc;
  lc.enabled = true;
  lc.scans = 4;
  lc.distance = 2.5;
  LocalMap map(lc, vlp16Projection());
  const PointBuffer w = wall(20.0, 50.0f);
  const std::size_t n = [&] {  // the points a scan of the wall keeps: one per pixel it covers
    LocalMap one(lc, vlp16Projection());
    one.add(w.view(), 0.0, at(0.0));
    return one.points();
  }();
  ASSERT_GT(n, 20u);
  ASSERT_LT(n, w.size());
  // 0.5 m apart: five scans span 2 m, but only four are kept.
  for (int i = 0; i < 5; ++i) map.add(w.view(), 0.1 * i, at(0.5 * i));
  EXPECT_EQ(map.scans(), 4u);
  EXPECT_EQ(map.points(), 4 * n);
  EXPECT_EQ(map.bytes(), 4 * n * 16);
  EXPECT_NEAR(map.extent(), 1.5, 1e-9);
  // 1 m apart: the distance bound keeps the scans within 2.5 m of the newest.
  map.clear();
  for (int i = 0; i < 5; ++i) map.add(w.view(), 0.1 * i, at(1.0 * i));
  EXPECT_EQ(map.scans(), 3u);
  EXPECT_NEAR(map.extent(), 2.0, 1e-9);
  // Standing still: each new scan replaces the newest, the first stays.
  map.clear();
  for (int i = 0; i < 6; ++i) map.add(w.view(), 0.1 * i, at(0.01 * i));
  EXPECT_EQ(map.scans(), 2u);
  // The point bound drops the oldest scans first.
  lc.max_points = 2 * n + 1;
  LocalMap bounded(lc, vlp16Projection());
  for (int i = 0; i < 4; ++i) bounded.add(w.view(), 0.1 * i, at(0.5 * i));
  EXPECT_EQ(bounded.scans(), 2u);
  EXPECT_LE(bounded.points(), lc.max_points);
}

TEST(LocalMap, RejectsInvalidConfigurationsNamingTheKey) {
  LocalMapConfig lc;
  lc.scans = 0;
  lc.rows = 1;
  lc.range_ratio = -1.0;
  try {
    LocalMap map(lc, vlp16Projection());
    FAIL() << "an invalid configuration was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("local_map.scans"), std::string::npos) << what;
    EXPECT_NE(what.find("local_map.rows"), std::string::npos) << what;
    EXPECT_NE(what.find("local_map.range_ratio"), std::string::npos) << what;
  }
  // From YAML, with the same names.
  EXPECT_THROW(localMapConfigFromYaml(YAML::Load("{scans: -3}")), ConfigError);
  EXPECT_THROW(localMapConfigFromYaml(YAML::Load("{scan: 3}")), ConfigError);  // unknown key
  const LocalMapConfig read = localMapConfigFromYaml(YAML::Load("{enabled: true, rows: 48}"));
  EXPECT_TRUE(read.enabled);
  EXPECT_EQ(read.rows, 48);
}

TEST(LocalMap, OnInTheVlp16PresetOnlyAndOverriddenByADetectorConfiguration) {
  // Measured (doc/pipeline.md#local-maps): it helps the VLP-16, not the 32- and 64-beam sensors.
  for (const std::string& name : listSensorPresets()) {
    EXPECT_EQ(loadSensorPreset(name).local_map.enabled, name == "vlp16") << name;
  }
  const DetectorSettings s =
      detectorSettingsFromYaml(YAML::Load("{sensor: vlp16, local_map: {scans: 4}}"), "test");
  EXPECT_TRUE(s.preset.local_map.enabled);
  EXPECT_EQ(s.preset.local_map.scans, 4);
  EXPECT_EQ(s.preset.local_map.rows, 64);
  EXPECT_THROW(detectorSettingsFromYaml(YAML::Load("{local_map: {rows: 0}}"), "test"), ConfigError);
}

}  // namespace
}  // namespace ilc
