// velodyne_pointcloud's two layouts in the nodelet (issue 20, item 6): the same simulated VLP-16
// revisit as a list of returns and as an organised cloud (organize_cloud:=true: a row per
// firing, a column per beam, NaN where a beam had no return), each into a nodelet with the
// package's vlp16 preset (every scan a keyframe, so that ids are scans). Neither rejects a scan,
// both close the second pass's loops at the right transforms, and they publish the same closures:
// the organised grid takes the ring path, so its panoramas are those of the list.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <ros/ros.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

constexpr std::size_t kExclusionWindow = 20;  // as in velodyne_layouts.test

TEST(VelodyneLayouts, ListAndOrganisedCloudsGiveTheSameClosures) {
  const ScopedTempDir list_dir("velodyne_list"), grid_dir("velodyne_grid");
  RevisitSpec spec;
  spec.sensor = "vlp16";
  const RevisitBags list = writeRevisitBags(list_dir.path(), spec);
  spec.organise_cloud = true;
  const RevisitBags grid = writeRevisitBags(grid_dir.path(), spec);
  const std::size_t n = list.first.stamps.size() + list.second.stamps.size();
  const KeyframeTruth truth = truthOf(list);

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> from_list(nh, "/loop_closures");
  Collector<intensity_loop_closure::LoopClosureArray> from_grid(nh, "/organised/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(waitForSubscriber("/organised/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return from_list.subscriber().getNumPublishers() > 0 &&
               from_grid.subscriber().getNumPublishers() > 0;
      },
      30.0));
  ASSERT_TRUE(playBag(list.first.path, {list.topic + ":=/points"}));
  ASSERT_TRUE(playBag(list.second.path, {list.topic + ":=/points"}));
  ASSERT_TRUE(spinUntil([&] { return from_list.size() >= n; }, 120.0)) << from_list.size();
  ASSERT_TRUE(playBag(grid.first.path, {grid.topic + ":=/organised/points"}));
  ASSERT_TRUE(playBag(grid.second.path, {grid.topic + ":=/organised/points"}));
  ASSERT_TRUE(spinUntil([&] { return from_grid.size() >= n; }, 120.0)) << from_grid.size();

  for (const std::string ns : {"", "/organised"}) {
    intensity_loop_closure::GetStatus status;
    ASSERT_TRUE(callService(ns + "/get_status", status));
    EXPECT_EQ(status.response.processed, n) << ns;
    EXPECT_EQ(status.response.rejected, 0U) << ns << ": " << status.response.last_rejection;
    EXPECT_EQ(status.response.errors, 0U) << ns;
  }
  const auto a = from_list.messages();
  const auto b = from_grid.messages();
  ASSERT_EQ(a.size(), n);
  ASSERT_EQ(b.size(), n);
  std::size_t closures = 0, same = 0, second_with_loop = 0;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(a[i]->keypoints, b[i]->keypoints) << "scan " << i;
    ASSERT_EQ(a[i]->closures.size(), b[i]->closures.size()) << "scan " << i;
    if (b[i]->closures.empty()) continue;
    ASSERT_GE(i, kExclusionWindow);
    checkClosures(b[i]->closures, truth, i - kExclusionWindow);
    if (i >= list.first.stamps.size()) ++second_with_loop;
    for (std::size_t k = 0; k < b[i]->closures.size(); ++k) {
      const auto& ca = a[i]->closures[k];
      const auto& cb = b[i]->closures[k];
      ++closures;
      const double dt = std::hypot(ca.transform.translation.x - cb.transform.translation.x,
                                   ca.transform.translation.y - cb.transform.translation.y);
      if (ca.match_id == cb.match_id && ca.inliers == cb.inliers && dt < 1e-6) ++same;
    }
  }
  std::printf(
      "velodyne layouts: %zu scans each, %zu closures from the organised clouds (%zu of the "
      "second pass's %zu scans), %zu identical to the list's\n",
      n, closures, second_with_loop, list.second.stamps.size(), same);
  EXPECT_GE(2 * second_with_loop, list.second.stamps.size());
  EXPECT_EQ(same, closures);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_velodyne_layouts");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
