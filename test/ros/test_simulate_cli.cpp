// `ilc simulate` as a user runs it: a short drive, its bag, ground truth, KITTI folder, summary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "ilc_program.h"
#include "intensity_loop_closure/io/kitti_reader.h"
#include "intensity_loop_closure/ros/bag_reader.h"
#include "intensity_loop_closure/sim/sim_output.h"

namespace {

using Result = ilc::test::CommandResult;

Result run(const std::string& args) { return ilc::test::runIlc(args); }

std::string tempDir(const std::string& name) { return ilc::test::freshTempDir("ilc_simcli", name); }

TEST(SimulateCli, WritesABagGroundTruthAndAKittiFolder) {
  const std::string out = tempDir("vlp16");
  const Result r =
      run("simulate --sensor vlp16 --route short --scans 25 --seed 3 --kitti --json --out " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = ilc::test::lastJson(r);
  EXPECT_EQ(j["scans"], 25);
  EXPECT_EQ(j["sensor"], "vlp16");
  EXPECT_EQ(j["topic"], "/velodyne_points");
  EXPECT_GT(j["valid_fraction_mean"].get<double>(), 0.5);
  const std::vector<ilc::BagCloud> clouds = ilc::readBagClouds(out + "/sequence.bag");
  ASSERT_EQ(clouds.size(), 25U);
  EXPECT_EQ(clouds[0].frame_id, "velodyne");
  EXPECT_FALSE(clouds[0].points.ring.empty());
  const auto gt = ilc::readTumPoses(out + "/ground_truth_tum.txt");
  ASSERT_EQ(gt.size(), 25U);
  for (std::size_t k = 0; k < 25; ++k) EXPECT_NEAR(gt[k].first, clouds[k].stamp, 1e-5);
  // ~10 m/s: about 1 m between scans.
  EXPECT_NEAR((gt[10].second.translation() - gt[0].second.translation()).norm(), 10.0, 1.5);
  EXPECT_EQ(ilc::readKittiPoses(out + "/ground_truth_kitti.txt").size(), 25U);
  EXPECT_EQ(ilc::readTumPoses(out + "/odometry_tum.txt").size(), 25U);
  const ilc::PointBuffer bin = ilc::readKittiBin(out + "/kitti/sequences/00/velodyne/000024.bin");
  EXPECT_EQ(bin.size(), clouds[24].points.size());
  EXPECT_TRUE(std::filesystem::exists(out + "/summary.json"));
  std::filesystem::remove_all(out);
}

/// Issue 20, item 6: a bag of velodyne_pointcloud's organised clouds (organize_cloud:=true) is
/// recognised as the Velodyne it is and gives the panorama of the unorganised bag of the same
/// drive, pixel for pixel.
TEST(SimulateCli, VelodyneOrganisedCloudsGiveTheSamePanoramas) {
  const std::string flat = tempDir("vlp16_flat"), grid = tempDir("vlp16_grid");
  ASSERT_EQ(run("simulate --sensor vlp16 --route short --scans 3 --seed 3 -q --out " + flat).status,
            0);
  const Result r = run(
      "simulate --sensor vlp16 --route short --scans 3 --seed 3 -q --organize-cloud --out " + grid);
  ASSERT_EQ(r.status, 0) << r.out;
  const std::vector<ilc::BagCloud> clouds = ilc::readBagClouds(grid + "/sequence.bag");
  ASSERT_EQ(clouds.size(), 3U);
  EXPECT_EQ(clouds[0].points.width, 16U);  // a column per beam, a row per firing
  EXPECT_GT(clouds[0].points.height, 1000U);
  for (const std::string& dir : {flat, grid}) {
    // No --sensor: guessed from the cloud.
    const Result p = run("panorama " + dir + "/sequence.bag --index 2 --json -o " + dir + "/p.png");
    ASSERT_EQ(p.status, 0) << p.out;
    const nlohmann::json j = ilc::test::lastJson(p);
    EXPECT_EQ(j["sensor"], "vlp16") << dir;
    EXPECT_EQ(j["mode"], "ring") << dir;
    EXPECT_EQ(j["rows"], 16) << dir;
    EXPECT_EQ(j["cols"], 1024) << dir;
  }
  std::ifstream fa(flat + "/p.png", std::ios::binary), fb(grid + "/p.png", std::ios::binary);
  const std::string a((std::istreambuf_iterator<char>(fa)), {}),
      b((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b) << "the two layouts give different panoramas";
  EXPECT_NE(run("simulate --sensor os1-64 --scans 1 --organize-cloud --no-bag --out " +
                tempDir("os_grid"))
                .out.find("is not a Velodyne"),
            std::string::npos);
  std::filesystem::remove_all(flat);
  std::filesystem::remove_all(grid);
  std::filesystem::remove_all(tempDir("os_grid"));
}

TEST(SimulateCli, SameSeedSameData) {
  const std::string a = tempDir("a"), b = tempDir("b");
  ASSERT_EQ(run("simulate --sensor os1-64 --scans 3 --seed 5 -q --no-bag --out " + a).status, 0);
  ASSERT_EQ(
      run("simulate --sensor os1-64 --scans 3 --seed 5 -q --no-bag --kitti --out " + b).status, 0);
  std::ifstream fa(a + "/ground_truth_tum.txt"), fb(b + "/ground_truth_tum.txt");
  const std::string ta((std::istreambuf_iterator<char>(fa)), {}),
      tb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_EQ(ta, tb);
  EXPECT_FALSE(std::filesystem::exists(a + "/sequence.bag"));
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

TEST(SimulateCli, RejectsBadArguments) {
  EXPECT_NE(run("simulate --sensor hdl32 --out " + tempDir("x")).status, 0);
  const Result r = run("simulate --route nowhere --out " + tempDir("y"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("unknown route 'nowhere'"), std::string::npos) << r.out;
  EXPECT_NE(run("simulate --route short --route-file /etc/hostname --out " + tempDir("z")).status,
            0);
  std::filesystem::remove_all(tempDir("x"));
  std::filesystem::remove_all(tempDir("y"));
}

}  // namespace
