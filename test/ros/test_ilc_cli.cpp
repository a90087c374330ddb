// The `ilc` program as a user runs it: arguments in, JSON and files out, clear errors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "command.h"
#include "ilc_program.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "test_data.h"

namespace {

using Result = ilc::test::CommandResult;

Result ilc(const std::string& args) { return ilc::test::runIlc(args); }
using ilc::test::lastJson;

std::string tempPng(const std::string& name) {
  return ::testing::TempDir() + "/ilc_cli_" + std::to_string(::getpid()) + "_" + name + ".png";
}

TEST(IlcCli, PanoramaOfAKittiScan) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string png = tempPng("kitti");
  const Result run = ilc("panorama " + data + "/kitti00/sequences/00/velodyne/000000.bin --out " +
                         png + " --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_EQ(j["rows"], 64);
  EXPECT_EQ(j["cols"], 1024);
  EXPECT_EQ(j["mode"], "spherical");
  EXPECT_EQ(j["sensor"], "hdl64e");
  EXPECT_GT(j["valid_fraction"].get<double>(), 0.8);
  EXPECT_GE(j["empty_rows_filled"].get<int>(), 0);
  EXPECT_GT(j["time_ms"].get<double>(), 0.0);
  const cv::Mat image = cv::imread(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.rows, 64);
  EXPECT_EQ(image.cols, 1024);
  EXPECT_EQ(image.type(), CV_8UC1);
  std::remove(png.c_str());
}

TEST(IlcCli, PanoramaOfABagMessageByIndex) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const Result run = ilc("panorama " + data + "/ouster/os1_128_lb_3frames.bag --index 2 --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_EQ(j["rows"], 128);
  EXPECT_EQ(j["mode"], "organised");
  EXPECT_NE(j["input"].get<std::string>().find("#2"), std::string::npos);
  // A fourth message does not exist.
  const Result missing = ilc("panorama " + data + "/ouster/os1_128_lb_3frames.bag --index 3");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.out.find("no PointCloud2 message number 3"), std::string::npos) << missing.out;
}

TEST(IlcCli, ExplicitSensorAndModeOverrideTheGuess) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const Result run =
      ilc("panorama " + data + "/velodyne/vlp16.bag --sensor vlp16 --mode spherical --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_EQ(j["mode"], "spherical");
  EXPECT_EQ(j["rows"], 16);
}

TEST(IlcCli, FeaturesOfAScanForEveryExtractor) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string models = ilc::test::sharedModelsDir();
  struct Case {
    const char* extractor;
    const char* size_key;
    int size;
  };
  for (const Case& c :
       {Case{"orb", "descriptor_bytes", 32}, Case{"brisk", "descriptor_bytes", 64},
        Case{"surf", "descriptor_floats", 64}, Case{"learned", "descriptor_floats", 64}}) {
    std::string args =
        "features " + data + "/ouster/os2_128_street.bag --sensor os2-128 --json -e " + c.extractor;
    if (std::string(c.extractor) == "learned") {
      if (models.empty()) continue;
      args += " --model " + models + "/alike_t/alike_t.onnx";
    }
    const std::string png = tempPng(std::string("features_") + c.extractor);
    const Result run = ilc(args + " --out " + png);
    ASSERT_EQ(run.status, 0) << run.out;
    const nlohmann::json j = lastJson(run);
    EXPECT_EQ(j["extractor"], c.extractor);
    EXPECT_EQ(j[c.size_key], c.size) << c.extractor;
    // Measured on this scan: ORB 300, BRISK 1080, SURF 1151, learned 300 (paper settings).
    EXPECT_GE(j["keypoints"].get<int>(), 150) << c.extractor;
    EXPECT_EQ(j["keypoints_with_3d_point"], j["keypoints"]);
    EXPECT_GT(j["time_ms"].get<double>(), 0.0);
    // ALIKE-t's head is evaluated by LinearHead (learned.sparse_head, on by default).
    EXPECT_EQ(j.contains("sparse_head"), std::string(c.extractor) == "learned") << c.extractor;
    if (j.contains("sparse_head")) {
      EXPECT_EQ(j["sparse_head"], true) << j.dump();
    }
    const cv::Mat drawn = cv::imread(png, cv::IMREAD_COLOR);
    EXPECT_EQ(drawn.cols, 1024);
    EXPECT_EQ(drawn.rows, 256);  // rows repeated to at least 256 for drawing
    std::remove(png.c_str());
  }
  const Result bad =
      ilc("features " + data + "/velodyne/vlp16.bag -e learned --model /nonexistent.onnx");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("/nonexistent.onnx"), std::string::npos) << bad.out;
}

TEST(IlcCli, TrainVocabularyOnKittiAndABag) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string out =
      ::testing::TempDir() + "/ilc_cli_voc_" + std::to_string(::getpid()) + ".bin";
  const Result run =
      ilc("train-vocabulary " + data + "/kitti00/sequences/00 " + data +
          "/ouster/os1_128_lb_3frames.bag -e orb --k 5 --levels 3 --out " + out + " --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_EQ(j["images"], 10);  // 7 KITTI scans and 3 bag messages
  EXPECT_EQ(j["descriptor"], "binary 32 bytes");
  EXPECT_GT(j["descriptors"].get<int>(), 1000);
  EXPECT_GT(j["words"].get<int>(), 60);  // at most 5^3 = 125
  EXPECT_LE(j["words"].get<int>(), 125);
  EXPECT_GT(j["file_bytes"].get<int>(), 1000);
  EXPECT_NE(run.out.find("training: 100.0 %"), std::string::npos);  // progress on stderr
  // --max-images bounds the scans used.
  const Result few = ilc("train-vocabulary " + data +
                         "/kitti00/sequences/00 -e orb --k 3 --levels 2 "
                         "--max-images 2 -q --json --out " +
                         out);
  ASSERT_EQ(few.status, 0) << few.out;
  EXPECT_EQ(lastJson(few)["images"], 2);
  // --min-split above every node's descriptors: only the root is split, into k words.
  const Result coarse = ilc("train-vocabulary " + data +
                            "/kitti00/sequences/00 -e orb --k 5 --levels 3 --min-split 100000 "
                            "-q --json --out " +
                            out);
  ASSERT_EQ(coarse.status, 0) << coarse.out;
  EXPECT_EQ(lastJson(coarse)["words"], 5);
  EXPECT_EQ(lastJson(coarse)["min_split"], 100000);
  EXPECT_NE(
      ilc("train-vocabulary " + data + "/kitti00/sequences/00 --min-split 1 --out " + out).status,
      0);
  std::remove(out.c_str());
  EXPECT_NE(ilc("train-vocabulary /nonexistent -e orb --out " + out).status, 0);
}

TEST(IlcCli, BadInputIsAClearError) {
  Result run = ilc("panorama /nonexistent/scan.bin");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("error: cannot open '/nonexistent/scan.bin'"), std::string::npos)
      << run.out;
  run = ilc("panorama scan.txt");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("not a .bag, .bin (KITTI) or .pcd"), std::string::npos) << run.out;
  run = ilc("panorama x.bin --sensor os9");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("unknown sensor 'os9'"), std::string::npos) << run.out;
  run = ilc("panorama");  // missing argument: usage error from the parser
  EXPECT_NE(run.status, 0);
  run = ilc("nosuchcommand");
  EXPECT_NE(run.status, 0);
}

TEST(IlcCli, MatchRecoversTheSdkPoseBetweenTwoOusterFrames) {
  ILC_SHARED_DATA_OR_SKIP(data);
  // Frames 0 and 2 of the OS1-128 recording; the Ouster SDK's KITTI poses put frame 2 at
  // (0.4978, 0.0060, -0.0006) m in frame 0. Measured: (0.493, 0.004, 0.006), 170 inliers.
  const std::string bag = data + "/ouster/os1_128_lb_3frames.bag";
  const Result run = ilc("match " + bag + " " + bag + " --index-b 2 --json");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_GE(j["inliers"].get<int>(), 100);
  EXPECT_GE(j["matches"].get<int>(), j["inliers"].get<int>());
  EXPECT_GE(j["score"].get<double>(), 0.0);
  EXPECT_GT(j["time_ms"].get<double>(), 0.0);
  EXPECT_EQ(j["sensor"], "os1-128");
  const auto t = j["transform"].get<std::vector<double>>();
  ASSERT_EQ(t.size(), 16U);
  EXPECT_NEAR(t[3], 0.4978, 0.05);
  EXPECT_NEAR(t[7], 0.0060, 0.05);
  EXPECT_NEAR(t[11], -0.0006, 0.05);
  EXPECT_NEAR(t[0], 1.0, 1e-3);  // hardly any rotation
  EXPECT_EQ(t[12], 0.0);
  EXPECT_EQ(t[15], 1.0);
}

/// The 4x4 row-major transform `ilc match --json` prints.
Eigen::Isometry3d matchTransform(const nlohmann::json& j) {
  const auto t = j["transform"].get<std::vector<double>>();
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = t[static_cast<std::size_t>(4 * r + c)];
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.matrix() = m;
  return out;
}

TEST(IlcCli, MatchOfEveryOrderedPairOfTheOusterFramesAgreesWithTheSdkPosesBothWays) {
  ILC_SHARED_DATA_OR_SKIP(data);
  // The three OS1-128 frames of one street, 0.25 m apart by the Ouster SDK's KITTI poses (each
  // frame's os_sensor in frame 0): every ordered pair is a revisit, accepted within the
  // package's closure tolerance (0.3 m, 2 degrees) of the SDK's relative pose, and (A, B) and
  // (B, A) agree: the same decision, inverse transforms.
  const std::string bag = data + "/ouster/os1_128_lb_3frames.bag";
  std::ifstream f(data + "/ouster/os1_128_lb_3frames_poses_kitti.txt");
  std::vector<Eigen::Isometry3d> sdk;
  for (std::string line; std::getline(f, line);) {
    std::istringstream v(line);
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) v >> p.matrix()(r, c);
    }
    sdk.push_back(p);
  }
  ASSERT_EQ(sdk.size(), 3U);
  Eigen::Isometry3d found[3][3];
  double worst_m = 0.0, worst_deg = 0.0;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      const Result run = ilc("match " + bag + " " + bag + " --index-a " + std::to_string(a) +
                             " --index-b " + std::to_string(b) + " --json");
      ASSERT_EQ(run.status, 0) << run.out;
      const nlohmann::json j = lastJson(run);
      ASSERT_TRUE(j["accepted"].get<bool>()) << a << " -> " << b << ": " << run.out;
      found[a][b] = matchTransform(j);
      const Eigen::Isometry3d truth =
          sdk[static_cast<std::size_t>(a)].inverse() * sdk[static_cast<std::size_t>(b)];
      const ilc::ClosurePoseError e = ilc::closurePoseError(found[a][b], truth);
      worst_m = std::max(worst_m, e.translation_m);
      worst_deg = std::max(worst_deg, e.rotation_deg);
    }
  }
  double asymmetry_m = 0.0, asymmetry_deg = 0.0;
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      const ilc::ClosurePoseError e =
          ilc::closurePoseError(found[a][b] * found[b][a], Eigen::Isometry3d::Identity());
      asymmetry_m = std::max(asymmetry_m, e.translation_m);
      asymmetry_deg = std::max(asymmetry_deg, e.rotation_deg);
    }
  }
  std::printf(
      "[ measured ] 6 of 6 ordered pairs accepted, worst %.3f m / %.2f deg from the SDK "
      "poses; (A, B) against (B, A): %.3f m / %.2f deg\n",
      worst_m, worst_deg, asymmetry_m, asymmetry_deg);
  EXPECT_LT(worst_m, 0.3);
  EXPECT_LT(worst_deg, 2.0);
  EXPECT_LT(asymmetry_m, 0.3);
  EXPECT_LT(asymmetry_deg, 2.0);
}

/// The poses of a TUM file (stamp x y z qx qy qz qw), in order.
std::vector<Eigen::Isometry3d> readTum(const std::string& path) {
  std::ifstream in(path);
  std::vector<Eigen::Isometry3d> poses;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    double t, x, y, z, qx, qy, qz, qw;
    f >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    p.translation() = Eigen::Vector3d(x, y, z);
    poses.push_back(p);
  }
  return poses;
}

TEST(IlcCli, MatchOfVlp16ScansFromTheirLocalMaps) {
  // 40 scans of a simulated VLP-16 drive with its odometry; scans 25 and 29 (4 m apart on one
  // street). The vlp16 preset renders each from the local map of its last 8 scans.
  const std::string sim = ilc::test::freshTempDir("ilc_cli", "vlp16");
  const Result s = ilc("simulate --sensor vlp16 --route short --scans 40 --seed 1 -q --out " + sim);
  ASSERT_EQ(s.status, 0) << s.out;
  const std::string bag = sim + "/sequence.bag";
  const std::string args = "match " + bag + " " + bag + " --index-a 25 --index-b 29 --json";
  const Result run = ilc(args + " --odometry " + sim + "/odometry_tum.txt --stamp-tolerance 0.1");
  ASSERT_EQ(run.status, 0) << run.out;
  const nlohmann::json j = lastJson(run);
  EXPECT_EQ(j["sensor"], "vlp16");
  EXPECT_TRUE(j["local_map_a"]["enabled"].get<bool>());
  EXPECT_EQ(j["local_map_a"]["scans"], 8);
  EXPECT_EQ(j["local_map_b"]["scans"], 8);
  EXPECT_EQ(j["deskew_a"], "applied");
  // The 150 keypoints per keyframe, and the pose of B in A against the ground truth
  // within the revisit tests' 0.3 m and 2 degrees.
  EXPECT_GE(j["keypoints_a"].get<int>(), 150);
  ASSERT_TRUE(j["accepted"].get<bool>()) << j["reason"];
  const std::vector<Eigen::Isometry3d> truth = readTum(sim + "/ground_truth_tum.txt");
  ASSERT_EQ(truth.size(), 40U);
  const Eigen::Isometry3d expected = truth[25].inverse() * truth[29];
  const auto t = j["transform"].get<std::vector<double>>();
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = t[static_cast<std::size_t>(4 * r + c)];
  const Eigen::Isometry3d error = expected.inverse() * Eigen::Isometry3d(m);
  std::printf("vlp16 local maps: %d keypoints, %d inliers, %.3f m and %.3f deg off\n",
              j["keypoints_a"].get<int>(), j["inliers"].get<int>(), error.translation().norm(),
              Eigen::AngleAxisd(error.rotation()).angle() * 180.0 / M_PI);
  EXPECT_LT(error.translation().norm(), 0.3);
  EXPECT_LT(Eigen::AngleAxisd(error.rotation()).angle() * 180.0 / M_PI, 2.0);

  // Without the odometry each map holds its scan alone, and says so; --local-map off gives the
  // 16-row panoramas of the scans themselves, with next to no keypoints.
  const Result alone = ilc(args);
  ASSERT_EQ(alone.status, 0) << alone.out;
  const nlohmann::json a = lastJson(alone);
  EXPECT_EQ(a["local_map_a"]["scans"], 1);
  EXPECT_NE(a["local_map_a"]["note"].get<std::string>().find("no pose"), std::string::npos);
  const Result off = ilc(args + " --local-map off");
  ASSERT_EQ(off.status, 0) << off.out;
  const nlohmann::json o = lastJson(off);
  EXPECT_FALSE(o["local_map_a"]["enabled"].get<bool>());
  EXPECT_LT(o["keypoints_a"].get<int>(), 150);
  std::filesystem::remove_all(sim);
}

TEST(IlcCli, MatchRejectsScansOfDifferentPlaces) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string kitti = data + "/kitti00/sequences/00/velodyne/";
  Result run = ilc("match " + kitti + "000000.bin " + kitti + "000015.bin --json");
  ASSERT_EQ(run.status, 0) << run.out;
  EXPECT_FALSE(lastJson(run)["accepted"].get<bool>());
  EXPECT_FALSE(lastJson(run)["reason"].get<std::string>().empty());
  // Two recordings of different streets with different sensors: one preset is needed.
  run = ilc("match " + data + "/ouster/os2_128_street.bag " + data + "/ouster/os1_32.bag");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("the scans need one sensor preset"), std::string::npos) << run.out;
  run = ilc("match " + kitti + "000000.bin " + kitti + "000001.bin --config /nonexistent.yaml");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("'/nonexistent.yaml' does not exist"), std::string::npos) << run.out;
}

TEST(IlcCli, DbInfoAndVerifyReportADatabaseAndItsDamage) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string dir = ::testing::TempDir() + "/ilc_cli_db_" + std::to_string(::getpid());
  {
    ilc::LoopDetectorConfig config;
    config.projection = ilc::test::sensorPreset("hdl64e");
    config.database_dir = dir;
    config.exclusion_window = 1;
    ilc::LoopDetector detector(config);
    for (const int frame : {0, 1, 2, 3, 4, 5, 15}) {
      detector.process(ilc::test::loadKittiScan(frame).view(), frame);
    }
  }
  Result run = ilc("db info " + dir + " --json");
  ASSERT_EQ(run.status, 0) << run.out;
  nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["keyframes"], 7);
  EXPECT_EQ(j["sessions"].size(), 1U);
  EXPECT_EQ(j["shape"]["extractor"], "orb");
  EXPECT_EQ(j["snapshot_keyframes"], 7);
  run = ilc("db verify " + dir + " --json");
  ASSERT_EQ(run.status, 0) << run.out;
  j = nlohmann::json::parse(run.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_TRUE(j["index_checked"].get<bool>());
  EXPECT_GT(j["descriptors"].get<int>(), 7 * 100);
  // A damaged snapshot is a problem (exit status 2); the text report names it.
  {
    std::FILE* f = std::fopen((dir + "/index.snapshot").c_str(), "r+b");
    ASSERT_NE(f, nullptr);
    std::fseek(f, 40, SEEK_SET);
    std::fputc(0x5A, f);
    std::fclose(f);
  }
  run = ilc("db verify " + dir);
  EXPECT_EQ(run.status, 2) << run.out;
  EXPECT_NE(run.out.find("PROBLEM: index snapshot unreadable"), std::string::npos) << run.out;
  run = ilc("db info /nonexistent/db");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("'/nonexistent/db' does not exist"), std::string::npos) << run.out;
}

/// Issue 20, item 5: a keyframe's pose is retrievable after the run, for a backend or for a
/// read-only session that localises against the saved map.
TEST(IlcCli, DbExportWritesEveryKeyframesStampFrameAndPose) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const std::string dir = ilc::test::makeTempDir("ilc_cli_db_export");
  const auto poseAt = [](int frame) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.rotate(Eigen::AngleAxisd(0.1 * frame, Eigen::Vector3d::UnitZ()));
    p.pretranslate(Eigen::Vector3d(1.5 * frame, -0.25 * frame, 0.1));
    return p;
  };
  ilc::LoopDetectorConfig config;
  config.projection = ilc::test::sensorPreset("hdl64e");
  config.database_dir = dir;
  config.exclusion_window = 1;
  {
    ilc::LoopDetector detector(config);
    detector.setFrameId("velodyne");
    for (const int frame : {0, 1, 2}) {
      const std::optional<Eigen::Isometry3d> pose =
          frame == 1 ? std::nullopt : std::optional(poseAt(frame));  // frame 1: no tf
      detector.process(ilc::test::loadKittiScan(frame).view(), 100.0 + frame, pose);
    }
  }
  {
    ilc::LoopDetector detector(config);  // session 2
    detector.setFrameId("os_sensor");
    detector.process(ilc::test::loadKittiScan(3).view(), 200.0, poseAt(3));
  }
  Result run = ilc("db export " + dir + " --tum " + dir + "/k.tum --csv " + dir + "/k.csv");
  ASSERT_EQ(run.status, 0) << run.out;
  EXPECT_NE(run.out.find("exported 4 keyframes (3 with a pose)"), std::string::npos) << run.out;
  std::vector<std::vector<double>> tum;
  {
    std::ifstream in(dir + "/k.tum");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      std::vector<double> v(8);
      for (double& x : v) fields >> x;
      ASSERT_FALSE(fields.fail()) << line;
      tum.push_back(v);
    }
  }
  ASSERT_EQ(tum.size(), 3U);
  const int frames[] = {0, 2, 3};
  const double stamps[] = {100.0, 102.0, 200.0};
  for (std::size_t i = 0; i < 3; ++i) {
    const Eigen::Isometry3d truth = poseAt(frames[i]);
    EXPECT_NEAR(tum[i][0], stamps[i], 1e-6);
    EXPECT_NEAR(tum[i][1], truth.translation().x(), 1e-6);
    EXPECT_NEAR(tum[i][2], truth.translation().y(), 1e-6);
    EXPECT_NEAR(tum[i][3], truth.translation().z(), 1e-6);
    const Eigen::Quaterniond q(tum[i][7], tum[i][4], tum[i][5], tum[i][6]);
    EXPECT_NEAR(q.angularDistance(Eigen::Quaterniond(truth.linear())), 0.0, 1e-6);
  }
  std::ifstream csv(dir + "/k.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(csv, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 5U);
  EXPECT_EQ(lines[0], "id,session,stamp,frame_id,pose_valid,x,y,z,qx,qy,qz,qw");
  EXPECT_EQ(lines[2], "1,1,101.000000,velodyne,0,,,,,,,");
  EXPECT_EQ(lines[4].rfind("3,2,200.000000,os_sensor,1,4.5,-0.75,0.1,", 0), 0U) << lines[4];

  run = ilc("db export " + dir + " --session 2 --tum " + dir + "/s2.tum");
  ASSERT_EQ(run.status, 0) << run.out;
  EXPECT_NE(run.out.find("exported 1 keyframes (1 with a pose, 3 of other sessions left out)"),
            std::string::npos)
      << run.out;
  run = ilc("db export " + dir + " --session 5 --tum " + dir + "/s5.tum");
  EXPECT_EQ(run.status, 1);
  EXPECT_NE(run.out.find("has no session 5"), std::string::npos) << run.out;
  run = ilc("db export " + dir);
  EXPECT_NE(run.status, 0);
  EXPECT_NE(run.out.find("give at least one output file"), std::string::npos) << run.out;
  std::filesystem::remove_all(dir);
}

}  // namespace
