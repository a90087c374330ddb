// The nodelet's thresholds at run time (issue 20, item 6: dynamic_reconfigure). The simulated
// revisit bags through `rosbag play`: the first pass stores the street; the second, with
// min_inliers and bev_min_accept_inliers above any candidate's, retrieves candidates and
// accepts none; the third, with both back at the package's and publish_panorama off, closes loops
// again and draws no panorama.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include <dynamic_reconfigure/Reconfigure.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

constexpr const char* kService = "/loop_closure/reconfigure/set_parameters";

/// Sets integer and boolean parameters; returns the configuration the server answers with.
dynamic_reconfigure::Config reconfigure(const std::vector<std::pair<std::string, int>>& ints,
                                        const std::vector<std::pair<std::string, bool>>& bools) {
  dynamic_reconfigure::Reconfigure srv;
  for (const auto& [name, value] : ints) {
    dynamic_reconfigure::IntParameter p;
    p.name = name;
    p.value = value;
    srv.request.config.ints.push_back(p);
  }
  for (const auto& [name, value] : bools) {
    dynamic_reconfigure::BoolParameter p;
    p.name = name;
    p.value = value;
    srv.request.config.bools.push_back(p);
  }
  EXPECT_TRUE(callService(kService, srv));
  return srv.response.config;
}

int intOf(const dynamic_reconfigure::Config& c, const std::string& name) {
  for (const auto& p : c.ints) {
    if (p.name == name) return p.value;
  }
  ADD_FAILURE() << "no parameter " << name;
  return -1;
}

/// Closures and candidates of the messages from @p first on.
struct PassCounts {
  std::size_t scans = 0, candidates = 0, closures = 0, min_inliers = 1000000;
};

PassCounts countFrom(const std::vector<intensity_loop_closure::LoopClosureArray::ConstPtr>& r,
                     std::size_t first) {
  PassCounts n;
  for (std::size_t i = first; i < r.size(); ++i) {
    ++n.scans;
    n.candidates += r[i]->candidates;
    n.closures += r[i]->closures.size();
    for (const auto& c : r[i]->closures)
      n.min_inliers = std::min<std::size_t>(n.min_inliers, c.inliers);
  }
  return n;
}

TEST(ReconfigureNodelet, ThresholdsAndSwitchesChangeWhileItRuns) {
  const ScopedTempDir tmp("reconfigure");
  const RevisitBags bags = writeRevisitBags(tmp.path());
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  Collector<sensor_msgs::Image> panoramas(nh, "/panorama");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil([&] { return results.subscriber().getNumPublishers() > 0; }, 30.0));
  ASSERT_TRUE(ros::service::waitForService(kService, ros::Duration(30.0)));
  // The server starts from the configuration in use, not from what was left under ~reconfigure.
  const dynamic_reconfigure::Config start = reconfigure({}, {});
  EXPECT_EQ(intOf(start, "min_inliers"), 20);
  EXPECT_EQ(intOf(start, "bev_min_accept_inliers"), 40);
  EXPECT_EQ(intOf(start, "top_k"), 5);
  EXPECT_EQ(intOf(start, "max_closures_per_scan"), 1);
  int left = 0;
  ASSERT_TRUE(ros::param::get("/loop_closure/reconfigure/min_inliers", left));
  EXPECT_EQ(left, 20);

  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n1; }, 120.0)) << results.size();
  ASSERT_TRUE(spinUntil([&] { return panoramas.size() >= n1; }, 10.0)) << panoramas.size();

  // No candidate has that many pairs, nor that many planar inliers in the bird's-eye view: they
  // reach verification and fail it.
  const dynamic_reconfigure::Config strict_config =
      reconfigure({{"min_inliers", 10000}, {"bev_min_accept_inliers", 10000}}, {});
  EXPECT_EQ(intOf(strict_config, "min_inliers"), 10000);
  EXPECT_EQ(intOf(strict_config, "bev_min_accept_inliers"), 10000);
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n1 + n2; }, 120.0)) << results.size();
  const PassCounts strict = countFrom(results.messages(), n1);
  std::printf("min_inliers 10000: %zu scans, %zu candidates, %zu closures\n", strict.scans,
              strict.candidates, strict.closures);
  EXPECT_GT(strict.candidates, n2);  // the stage was reached
  EXPECT_EQ(strict.closures, 0U);

  // Back to the package's 20, and no panorama: the replay closes loops again.
  const dynamic_reconfigure::Config back = reconfigure(
      {{"min_inliers", 20}, {"bev_min_accept_inliers", 40}}, {{"publish_panorama", false}});
  EXPECT_EQ(intOf(back, "min_inliers"), 20);
  ros::Duration(0.5).sleep();
  ros::spinOnce();
  const std::size_t panoramas_before = panoramas.size();
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n1 + 2 * n2; }, 120.0)) << results.size();
  const PassCounts again = countFrom(results.messages(), n1 + n2);
  std::printf(
      "min_inliers 20 again: %zu scans, %zu candidates, %zu closures (fewest inliers %zu)\n",
      again.scans, again.candidates, again.closures, again.min_inliers);
  // The revisit's scans 1 m from the stored street: most close a loop (the keyframe_flow test:
  // every keyframe of that pass), each with at least the 20 inliers now asked for.
  EXPECT_GE(2 * again.closures, n2);
  EXPECT_GE(again.min_inliers, 20U);
  ros::Duration(0.5).sleep();
  ros::spinOnce();
  EXPECT_EQ(panoramas.size(), panoramas_before);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_reconfigure");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
