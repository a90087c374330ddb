// The LIO-SAM bridge on a simulated revisit (the revisit test's bags, through `rosbag play` into
// the nodelet with tf): each pair it publishes is [query stamp, match stamp] of a published,
// verified closure to the right place, chosen by the bridge's rules, and nothing else.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ros/lio_sam_bridge.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

TEST(LioSam, TheBridgeSendsTheExpectedStampPairs) {
  const ScopedTempDir tmp("lio_sam");
  const RevisitBags bags = writeRevisitBags(tmp.path());
  const std::size_t n = bags.first.stamps.size() + bags.second.stamps.size();
  const KeyframeTruth truth = truthOf(bags);

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  Collector<std_msgs::Float64MultiArray> pairs(nh, "/lio_loop/loop_closure_detection");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(waitForSubscriber("/loop_closures", "/lio_sam_bridge", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return results.subscriber().getNumPublishers() > 0 &&
               pairs.subscriber().getNumPublishers() > 0;
      },
      30.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n; }, 120.0)) << results.size();
  spinUntil([] { return false; }, 1.0);  // the last pairs

  // The expected pairs: the bridge's rules (as in lio_sam.test) over the closures the nodelet
  // published, in order, the best closure of a scan first.
  LioSamBridgeConfig config;
  config.min_time_difference = 2.0;
  config.min_interval = 0.5;
  LioSamBridge rules(config);
  std::vector<std::array<double, 2>> expected;
  std::size_t closures = 0;
  for (const auto& r : results.messages()) {
    for (const auto& c : r->closures) {
      ++closures;
      const auto pair = rules.offer(c.header.stamp.toSec(), c.match_stamp.toSec(), c.verified);
      if (pair) {
        expected.push_back(*pair);
        break;
      }
    }
  }
  const auto got = pairs.messages();
  std::printf("lio_sam: %zu closures, %zu pairs sent\n", closures, got.size());
  // The second pass closes loops (the revisit test: most of its 30 scans), so over its 3 s of
  // stamps the bridge sends about one pair per 0.5 s.
  ASSERT_GE(expected.size(), 3U);
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i]->data.size(), 2U);
    EXPECT_DOUBLE_EQ(got[i]->data[0], expected[i][0]) << i;
    EXPECT_DOUBLE_EQ(got[i]->data[1], expected[i][1]) << i;
    // Each pair names two keyframes of the drive within 10 m of each other.
    std::size_t q = truth.stamps.size(), m = truth.stamps.size();
    for (std::size_t k = 0; k < truth.stamps.size(); ++k) {
      if (std::abs(truth.stamps[k] - got[i]->data[0]) < 1e-6) q = k;
      if (std::abs(truth.stamps[k] - got[i]->data[1]) < 1e-6) m = k;
    }
    ASSERT_LT(q, truth.stamps.size()) << i;
    ASSERT_LT(m, truth.stamps.size()) << i;
    EXPECT_LE((truth.poses[q].translation() - truth.poses[m].translation()).norm(), 10.0) << i;
    if (i > 0) {
      EXPECT_GE(got[i]->data[0] - got[i - 1]->data[0], 0.5 - 1e-9) << i;
    }
  }
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_lio_sam");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
