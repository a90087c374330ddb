#include <gtest/gtest.h>

#include <cmath>

#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/image/point_buffer.h"
#include "intensity_loop_closure/image/spherical_projection.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "sim_scan.h"

namespace ilc {
namespace {

TEST(ProjectionConfig, ValidateNamesEveryProblem) {
  EXPECT_TRUE(ProjectionConfig{}.validate().empty());
  ProjectionConfig c;
  c.width = 0;
  c.fov_up_deg = -10.0;
  c.fov_down_deg = 5.0;
  c.intensity.low_percentile = 99.0;
  c.intensity.high_percentile = 1.0;
  const auto problems = c.validate();
  ASSERT_EQ(problems.size(), 3U);
  EXPECT_NE(problems[0].find("width = 0"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("fov_up_deg + fov_down_deg"), std::string::npos) << problems[1];
  EXPECT_NE(problems[2].find("percentile"), std::string::npos) << problems[2];
  EXPECT_THROW(PanoramaBuilder{c}, std::invalid_argument);
}

TEST(ProjectionConfig, ParsesNamesAndRejectsOthers) {
  EXPECT_EQ(parseProjectionMode("organized"), ProjectionMode::kOrganised);
  EXPECT_EQ(parseRingOrder("top_to_bottom"), RingOrder::kTopToBottom);
  EXPECT_EQ(parseIntensityMapping("clahe"), IntensityMapping::kClahe);
  EXPECT_THROW(parseProjectionMode("cylinder"), std::invalid_argument);
  for (auto m : {ProjectionMode::kAuto, ProjectionMode::kOrganised, ProjectionMode::kRing,
                 ProjectionMode::kSpherical}) {
    EXPECT_EQ(parseProjectionMode(toString(m)), m);
  }
}

/// A spherical scan of a cylinder wall 10 m away whose beams skip every fourth row, like a
/// sensor with uneven beam spacing: the empty rows are found and filled.
TEST(PanoramaBuilder, FillsRowsLeftEmptyByBeamSpacing) {
  ProjectionConfig c;
  c.width = 256;
  c.height = 16;
  c.fov_up_deg = 10.0;
  c.fov_down_deg = 20.0;
  PointBuffer b;
  std::vector<float> x, y, z, in;
  for (int r = 0; r < 16; ++r) {
    if (r % 4 == 2) continue;
    for (int col = 0; col < 256; ++col) {
      const float el = rowToElevation(r, 10.0f * kPi / 180, 20.0f * kPi / 180, 16);
      const float az = columnToAzimuth(col, 256);
      const float range = 10.0f / std::cos(el);
      x.push_back(range * std::cos(el) * std::cos(az));
      y.push_back(range * std::cos(el) * std::sin(az));
      z.push_back(range * std::sin(el));
      in.push_back(static_cast<float>(r * 10));
    }
  }
  b.resize(x.size(), false, false);
  b.x = x;
  b.y = y;
  b.z = z;
  b.intensity = in;
  const Panorama p = PanoramaBuilder(c).build(b.view());
  EXPECT_EQ(p.mode, ProjectionMode::kSpherical);
  EXPECT_EQ(p.empty_rows_filled, 4);  // rows 2, 6, 10, 14
  EXPECT_EQ(p.pixels_filled, 4 * 256);
  EXPECT_DOUBLE_EQ(p.validFraction(), 1.0);
  EXPECT_DOUBLE_EQ(p.measuredFraction(), 12.0 / 16.0);
  EXPECT_FLOAT_EQ(p.raw_intensity.at<float>(6, 40), 60.0f);  // between 50 and 70
  // The filled 3D points lie on the wall, between the beams above and below.
  const cv::Vec3f q = p.points.at<cv::Vec3f>(6, 128);
  EXPECT_NEAR(std::hypot(q[0], q[1]), 10.0f, 1e-3f);
  c.fill_empty_rows = false;
  c.fill_isolated_pixels = false;
  EXPECT_EQ(PanoramaBuilder(c).build(b.view()).pixels_filled, 0);
  // Single empty rows also qualify as isolated pixels (valid above and below, same range).
  c.fill_isolated_pixels = true;
  EXPECT_EQ(PanoramaBuilder(c).build(b.view()).pixels_filled, 4 * 256);
}

TEST(PanoramaBuilder, ReusesTheImagesOfAPreviousPanorama) {
  PointBuffer b;
  b.resize(1, false, false);
  b.x = {10.0f};
  b.y = {0.0f};
  b.z = {0.0f};
  b.intensity = {7.0f};
  const PanoramaBuilder builder{ProjectionConfig{}};
  Panorama p = builder.build(b.view());
  const uchar* data = p.range.data;
  builder.build(b.view(), p);
  EXPECT_EQ(p.range.data, data);
  EXPECT_EQ(p.points_in, 1U);  // counters start again
}

/// Issue 20, item 6: velodyne_pointcloud publishes a scan either as a list of returns or, with
/// organize_cloud:=true, as a grid of one row per firing and one column per beam (NaN where a
/// beam had no return). The Velodyne presets (mode auto) make the same panorama of both.
TEST(PanoramaBuilder, AVelodyneScanMakesOnePanoramaOrganisedOrNot) {
  for (const std::string sensor : {"vlp16", "hdl64e"}) {
    SCOPED_TRACE(sensor);
    const SimScan scan = test::simulatedScan(sensor, 60);
    const LidarConfig lidar = lidarPreset(sensor);
    const PackedCloud list = packVelodyneCloud(scan, lidar, false);
    const PackedCloud grid = packVelodyneCloud(scan, lidar, true);
    ASSERT_EQ(grid.height, static_cast<uint32_t>(scan.cols));
    ASSERT_EQ(grid.width, static_cast<uint32_t>(scan.rows));
    EXPECT_FALSE(grid.is_dense);
    EXPECT_EQ(list.height, 1U);
    EXPECT_EQ(list.width, scan.validCount());

    const SensorPreset preset = loadSensorPreset(sensor);
    ASSERT_EQ(preset.projection.mode, ProjectionMode::kAuto);
    const PointBuffer a = decodeCloud(list.raw(), preset.cloud);
    const PointBuffer b = decodeCloud(grid.raw(), preset.cloud);
    ASSERT_TRUE(b.view().organised());
    EXPECT_FALSE(isFiringMajor(preset.projection, a.view()));
    EXPECT_TRUE(isFiringMajor(preset.projection, b.view()));
    EXPECT_EQ(resolveProjectionMode(preset.projection, a.view()), ProjectionMode::kRing);
    EXPECT_EQ(resolveProjectionMode(preset.projection, b.view()), ProjectionMode::kRing);

    const PanoramaBuilder builder(preset.projection);
    const Panorama pa = builder.build(a.view());
    const Panorama pb = builder.build(b.view());
    ASSERT_EQ(pb.rows(), preset.projection.height);
    ASSERT_EQ(pb.cols(), preset.projection.width);
    // The same returns in the same pixels: the grid's NaN points are rejected as no return.
    EXPECT_EQ(pb.points_in - pb.points_rejected, pa.points_in - pa.points_rejected);
    EXPECT_EQ(pb.points_in,
              static_cast<std::size_t>(scan.rows) * static_cast<std::size_t>(scan.cols));
    EXPECT_EQ(cv::countNonZero(pa.intensity != pb.intensity), 0);
    EXPECT_EQ(cv::countNonZero(pa.range != pb.range), 0);
    EXPECT_EQ(cv::countNonZero(pa.mask != pb.mask), 0);
    EXPECT_GT(pa.measuredFraction(), 0.5) << "a scan of a street, not an empty panorama";
  }
  // An Ouster grid is one row per beam (ring = row): it keeps its layout, also when it is as
  // wide as the preset has beams (a 64-column grid under a 64-beam preset).
  {
    PointBuffer g;
    g.resize(16 * 64, true, false);
    g.height = 16;
    g.width = 64;
    for (std::size_t i = 0; i < g.size(); ++i) {
      g.x[i] = 10.0f;
      g.y[i] = static_cast<float>(i % 64) * 0.1f;
      g.z[i] = 0.0f;
      g.intensity[i] = 1.0f;
      g.ring[i] = static_cast<uint16_t>(i / 64);
    }
    const ProjectionConfig c;  // 64 rows
    ASSERT_EQ(c.height, 64);
    EXPECT_FALSE(isFiringMajor(c, g.view()));
    EXPECT_EQ(resolveProjectionMode(c, g.view()), ProjectionMode::kOrganised);
  }
  const SensorPreset ouster = loadSensorPreset("os1-64");
  const PackedCloud os = packOusterCloud(test::simulatedScan("os1-64", 60), lidarPreset("os1-64"));
  const PointBuffer o = decodeCloud(os.raw(), ouster.cloud);
  EXPECT_FALSE(isFiringMajor(ouster.projection, o.view()));
  EXPECT_EQ(resolveProjectionMode(ouster.projection, o.view()), ProjectionMode::kOrganised);
}

}  // namespace
}  // namespace ilc
