#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/io/kitti_reader.h"
#include "intensity_loop_closure/io/pcd_reader.h"

namespace ilc {
namespace {

std::string tempFile(const std::string& name, const std::string& content) {
  const std::string path =
      ::testing::TempDir() + "/ilc_io_" + std::to_string(::getpid()) + "_" + name;
  std::ofstream(path, std::ios::binary) << content;
  return path;
}

TEST(KittiReader, ReadsRecordsAndRejectsPartialFiles) {
  const float v[8] = {1, 2, 3, 0.5f, -4, 5, -6, 0.25f};
  const std::string path = tempFile("a.bin", std::string(reinterpret_cast<const char*>(v), 32));
  const PointBuffer p = readKittiBin(path);
  ASSERT_EQ(p.size(), 2U);
  EXPECT_FLOAT_EQ(p.z[1], -6.0f);
  EXPECT_FLOAT_EQ(p.intensity[0], 0.5f);
  EXPECT_THROW(readKittiBin(tempFile("b.bin", std::string(reinterpret_cast<const char*>(v), 30))),
               FormatError);
  EXPECT_THROW(readKittiBin(tempFile("c.bin", "")), FormatError);
  EXPECT_THROW(readKittiBin("/nonexistent.bin"), IoError);
}

const char* kPcdHeader =
    "# .PCD v0.7 - Point Cloud Data file format\n"
    "VERSION 0.7\nFIELDS x y z intensity ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\nCOUNT 1 1 1 1 1\n"
    "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";

TEST(PcdReader, ReadsAsciiAndBinary) {
  const std::string ascii =
      tempFile("a.pcd", std::string(kPcdHeader) + "DATA ascii\n1 2 3 40 5\nnan 0 0 1 6\n");
  DecodeStats stats;
  const PointBuffer a = readPcd(ascii, {}, &stats);
  ASSERT_EQ(a.size(), 2U);
  EXPECT_FLOAT_EQ(a.intensity[0], 40.0f);
  EXPECT_EQ(a.ring[1], 6);
  EXPECT_EQ(a.valid[1], 0);
  EXPECT_EQ(stats.invalid_points, 1U);

  std::string bin = std::string(kPcdHeader) + "DATA binary\n";
  for (int i = 0; i < 2; ++i) {
    const float f[4] = {1.0f + static_cast<float>(i), 2, 3, 9};
    const uint16_t ring = static_cast<uint16_t>(i + 3);
    bin.append(reinterpret_cast<const char*>(f), 16);
    bin.append(reinterpret_cast<const char*>(&ring), 2);
  }
  const PointBuffer b = readPcd(tempFile("b.pcd", bin), {});
  EXPECT_FLOAT_EQ(b.x[1], 2.0f);
  EXPECT_EQ(b.ring[1], 4);
  EXPECT_THROW(readPcd(tempFile("c.pcd", bin.substr(0, bin.size() - 3)), {}), FormatError);
}

TEST(PcdReader, RejectsCompressedAndMalformedFiles) {
  try {
    readPcd(tempFile("d.pcd", std::string(kPcdHeader) + "DATA binary_compressed\n"), {});
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("pcl_convert_pcd_ascii_binary"), std::string::npos);
  }
  EXPECT_THROW(readPcd(tempFile("e.pcd",
                                "VERSION 0.7\nFIELDS x y\nSIZE 4\nTYPE F F\n"
                                "WIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n"),
                       {}),
               FormatError);
  EXPECT_THROW(readPcd(tempFile("f.pcd", std::string(kPcdHeader) + "DATA ascii\n1 2 x 4 5\n"), {}),
               FormatError);
  EXPECT_THROW(readPcd(tempFile("g.pcd", "hello\n"), {}), FormatError);
}

TEST(ConfigYaml, EveryPresetLoadsAndIsValid) {
  const auto names = listSensorPresets();
  EXPECT_GE(names.size(), 13U);
  for (const auto& name : names) {
    const SensorPreset preset = loadSensorPreset(name);
    EXPECT_EQ(preset.name, name);
    EXPECT_TRUE(preset.projection.validate().empty()) << name;
  }
  const SensorPreset kitti = loadSensorPreset("hdl64e");
  EXPECT_EQ(kitti.projection.height, 64);
  EXPECT_DOUBLE_EQ(kitti.projection.fov_up_deg + kitti.projection.fov_down_deg, 26.9);
  EXPECT_EQ(loadSensorPreset("os1-128").projection.height, 128);
  EXPECT_EQ(loadSensorPreset("vlp16").projection.ring_order, RingOrder::kBottomToTop);
}

/// Every preset's beam table (config/sensors `beams`, or the uniform one) has a beam per row,
/// decreasing from the top, and spans the projection's field of view: the table the simulator
/// casts and the projection real scans use agree. The HDL-64E's is KITTI's two blocks (+2 to
/// -8.33 by 1/3 degree, -8.83 to -24.9), the VLP-16's 2 degrees apart.
TEST(ConfigYaml, BeamTablesMatchTheProjectionOfEachPreset) {
  for (const auto& name : listSensorPresets()) {
    const SensorPreset preset = loadSensorPreset(name);
    const std::vector<double>& e = preset.beam_elevation_deg;
    ASSERT_EQ(e.size(), static_cast<std::size_t>(preset.projection.height)) << name;
    for (std::size_t r = 1; r < e.size(); ++r) EXPECT_LT(e[r], e[r - 1]) << name << " row " << r;
    EXPECT_NEAR(e.front(), preset.projection.fov_up_deg, 1e-6) << name;
    EXPECT_NEAR(e.back(), -preset.projection.fov_down_deg, 1e-6) << name;
  }
  const std::vector<double> hdl = loadSensorPreset("hdl64e").beam_elevation_deg;
  EXPECT_NEAR(hdl[0] - hdl[1], 1.0 / 3.0, 1e-5);
  EXPECT_NEAR(hdl[31], -8.0 - 1.0 / 3.0, 1e-5);
  EXPECT_NEAR(hdl[31] - hdl[32], 0.5, 1e-5);
  const std::vector<double> vlp = loadSensorPreset("vlp16").beam_elevation_deg;
  for (std::size_t r = 0; r < vlp.size(); ++r) {
    EXPECT_DOUBLE_EQ(vlp[r], 15.0 - 2.0 * static_cast<double>(r));
  }
  // A table that does not fit the projection is an error naming both.
  const std::string path =
      ::testing::TempDir() + "/ilc_beams_" + std::to_string(::getpid()) + ".yaml";
  {
    std::ofstream f(path);
    f << "sensor: bad\nprojection: {height: 3, fov_up_deg: 1, fov_down_deg: 1}\n"
         "beams: {elevation_deg: [1, 0]}\n";
  }
  try {
    loadSensorPreset(path);
    ADD_FAILURE() << "accepted two beams for three rows";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("beams.elevation_deg has 2 beams for projection.height 3"),
              std::string::npos)
        << e.what();
  }
  std::remove(path.c_str());
}

TEST(ConfigYaml, ErrorsNameTheKeyAndTheAllowedValues) {
  try {
    loadSensorPreset("os9-7");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("os1-64"), std::string::npos) << e.what();
  }
  auto error = [](const std::string& yaml) {
    try {
      projectionConfigFromYaml(YAML::Load(yaml));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(error("widht: 10").find("unknown key 'projection.widht'"), std::string::npos);
  EXPECT_NE(error("width: -3").find("width = -3"), std::string::npos);
  EXPECT_NE(error("width: abc").find("projection.width"), std::string::npos);
  EXPECT_NE(error("mode: cylinder").find("auto, organised, ring, spherical"), std::string::npos);
  EXPECT_NE(error("intensity: {mapping: log}").find("fixed, percentile, clahe"), std::string::npos);
  EXPECT_EQ(projectionConfigFromYaml(YAML::Load("{width: 2048, intensity: {gamma: 0.5}}")).width,
            2048);
}

}  // namespace
}  // namespace ilc

namespace ilc {
namespace {

std::string settingsError(const std::string& yaml) {
  try {
    detectorSettingsFromYaml(YAML::Load(yaml), "test");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(DetectorSettings, ThePackageFileGivesTheDocumentedDefaults) {
  const DetectorSettings s = loadDetectorSettings("");
  EXPECT_EQ(s.preset.name, "os1-64");
  EXPECT_EQ(s.detector.projection.height, s.preset.projection.height);
  EXPECT_EQ(s.detector.features.type, ExtractorType::kOrb);
  EXPECT_EQ(s.detector.features.vertical_upsample, 2);
  EXPECT_EQ(s.detector.index, IndexType::kHbst);
  EXPECT_EQ(s.detector.hbst.match_distance, 25U);
  EXPECT_EQ(s.detector.exclusion_window, 120);
  EXPECT_EQ(s.detector.top_k, 5);
  EXPECT_TRUE(s.detector.verification);
  // The file states the code's defaults (a changed default must be changed in both).
  const LoopDetectorConfig defaults;
  EXPECT_EQ(s.detector.matcher.ratio, defaults.matcher.ratio);
  EXPECT_EQ(s.detector.matcher.max_hamming, defaults.matcher.max_hamming);
  EXPECT_EQ(s.detector.matcher.mutual, defaults.matcher.mutual);
  EXPECT_EQ(s.detector.verifier.min_inliers, defaults.verifier.min_inliers);
  EXPECT_EQ(s.detector.verifier.inlier_distance, defaults.verifier.inlier_distance);
  EXPECT_EQ(s.detector.verifier.max_rotation_sd, defaults.verifier.max_rotation_sd);
  EXPECT_EQ(s.detector.snapshot_interval, defaults.snapshot_interval);
  EXPECT_EQ(s.detector.memory_fallback_keyframes, defaults.memory_fallback_keyframes);
  EXPECT_EQ(s.detector.database_retry_max_interval, defaults.database_retry_max_interval);
  EXPECT_EQ(s.detector.max_closures_per_scan, defaults.max_closures_per_scan);
  EXPECT_EQ(s.detector.closure_order, defaults.closure_order);
  EXPECT_EQ(s.detector.nearest_min_inlier_ratio, defaults.nearest_min_inlier_ratio);
  EXPECT_EQ(s.detector.place.radius, defaults.place.radius);
  EXPECT_EQ(s.detector.place.keyframes, defaults.place.keyframes);
  EXPECT_EQ(s.detector.place.min_interval, defaults.place.min_interval);
  EXPECT_EQ(s.detector.retarget_radius, defaults.retarget_radius);
  EXPECT_EQ(s.detector.max_closure_distance, defaults.max_closure_distance);
  EXPECT_EQ(s.detector.odometry_check.max_drift, defaults.odometry_check.max_drift);
  EXPECT_EQ(s.detector.odometry_check.min_error, defaults.odometry_check.min_error);
  const DetectorSettings odometry = detectorSettingsFromYaml(
      YAML::Load("{odometry_check: {max_drift: 0.05, min_error: 1.5}}"), "test");
  EXPECT_EQ(odometry.detector.odometry_check.max_drift, 0.05);
  EXPECT_EQ(odometry.detector.odometry_check.min_error, 1.5);
  EXPECT_NE(settingsError("{odometry_check: {drift: 0.1}}").find("odometry_check.drift"),
            std::string::npos);
  const DetectorSettings flow =
      detectorSettingsFromYaml(YAML::Load("{closure_order: nearest, nearest_min_inlier_ratio: 0.5,"
                                          " place: {radius: 0, keyframes: 4, min_interval: 2}}"),
                               "test");
  EXPECT_EQ(flow.detector.closure_order, ClosureOrder::kNearest);
  EXPECT_EQ(flow.detector.nearest_min_inlier_ratio, 0.5);
  EXPECT_EQ(flow.detector.place.radius, 0.0);
  EXPECT_EQ(flow.detector.place.keyframes, 4);
  EXPECT_EQ(flow.detector.place.min_interval, 2.0);
  EXPECT_NE(settingsError("{closure_order: best}").find("closure_order"), std::string::npos);
  EXPECT_EQ(detectorSettingsFromYaml(YAML::Load("{memory_fallback_keyframes: 7}"), "test")
                .detector.memory_fallback_keyframes,
            7);
  EXPECT_TRUE(s.detector.database_dir.empty());
}

TEST(DetectorSettings, KeysOverrideThePresetAndErrorsNameKeyValueAndAllowedValues) {
  const DetectorSettings s = detectorSettingsFromYaml(
      YAML::Load("{sensor: hdl64e, projection: {width: 2048}, features: {extractor: brisk},"
                 " exclusion_window: 50, verifier: {min_inliers: 20}}"),
      "test");
  EXPECT_EQ(s.preset.name, "hdl64e");
  EXPECT_EQ(s.detector.projection.width, 2048);
  EXPECT_EQ(s.detector.features.type, ExtractorType::kBrisk);
  EXPECT_EQ(s.detector.exclusion_window, 50);
  EXPECT_EQ(s.detector.verifier.min_inliers, 20);
  EXPECT_EQ(s.detector.features.orb.pyramid, OrbPyramid::kCircular);
  const DetectorSettings opencv =
      detectorSettingsFromYaml(YAML::Load("{features: {orb: {pyramid: opencv}}}"), "test");
  EXPECT_EQ(opencv.detector.features.orb.pyramid, OrbPyramid::kOpenCv);
  EXPECT_NE(settingsError("{features: {orb: {pyramid: gauss}}}")
                .find("ORB pyramid 'gauss' is not one of circular, opencv"),
            std::string::npos);
  EXPECT_EQ(s.detector.features.brisk.implementation, BriskImplementation::kIlc);
  EXPECT_EQ(
      detectorSettingsFromYaml(
          YAML::Load("{features: {extractor: brisk, brisk: {implementation: opencv}}}"), "test")
          .detector.features.brisk.implementation,
      BriskImplementation::kOpenCv);
  EXPECT_NE(settingsError("{features: {brisk: {implementation: cuda}}}")
                .find("BRISK implementation 'cuda' is not one of ilc, opencv"),
            std::string::npos);
  EXPECT_TRUE(s.detector.features.learned.sparse_head);
  EXPECT_FALSE(
      detectorSettingsFromYaml(YAML::Load("{features: {learned: {sparse_head: false}}}"), "test")
          .detector.features.learned.sparse_head);

  EXPECT_EQ(settingsError("{top_k: 0}"),
            "test: invalid loop detector configuration:\n  top_k = 0 is not allowed (1 or more)");
  EXPECT_NE(settingsError("{index: tree}").find("index 'tree' is not one of hbst, bow"),
            std::string::npos);
  EXPECT_NE(settingsError("{verifer: {}}").find("unknown key 'verifer'"), std::string::npos);
  EXPECT_NE(settingsError("{matcher: {ratio: 2}}").find("matcher.ratio = 2 is not allowed"),
            std::string::npos);
  EXPECT_NE(settingsError("{features: {extractor: surf}}").find("HBST needs binary"),
            std::string::npos);
  EXPECT_NE(settingsError("{index: bow}").find("vocabulary"), std::string::npos);
  EXPECT_NE(settingsError("{sensor: os9-1}").find("unknown sensor 'os9-1'"), std::string::npos);
  EXPECT_NE(settingsError("{top_k: many}").find("top_k = 'many' has the wrong type"),
            std::string::npos);
}

}  // namespace
}  // namespace ilc
