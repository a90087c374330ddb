// `ilc detect` gives the closures of the nodelet (issue 20): one simulated drive that revisits a
// street (the revisit bags in one bag, poses on /tf) played through `rosbag play` into the
// nodelet with the package's configuration, and read by `ilc detect --tf-frame odom` with the
// same configuration. The same scans become keyframes, and the same closures come out in the
// same order: the same keyframes, inliers and transforms. (The bags' clouds have no motion
// distortion, so whether tf already has the end of a sweep when the nodelet processes it, which
// depends on timing, does not change a point.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "closures_csv.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/ros/loop_closure_messages.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

/// The two bags as one, in the order they are played.
void mergeBags(const std::vector<std::string>& inputs, const std::string& output) {
  rosbag::Bag out(output, rosbag::bagmode::Write);
  for (const std::string& path : inputs) {
    rosbag::Bag in(path, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(in)) {
      out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
    }
  }
  out.close();
}

TEST(DetectMatchesNodelet, TheSameKeyframesAndClosuresOnOneDrive) {
  const ScopedTempDir tmp("detect_nodelet");
  const RevisitBags bags = writeRevisitBags(tmp.path());
  const std::string drive = tmp.path() + "/drive.bag";
  mergeBags({bags.first.path, bags.second.path}, drive);
  const std::size_t n = bags.first.stamps.size() + bags.second.stamps.size();

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> nodelet(nh, "/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil([&] { return nodelet.subscriber().getNumPublishers() > 0; }, 30.0));
  ASSERT_TRUE(playBag(drive, {bags.topic + ":=/points"}));
  ASSERT_TRUE(spinUntil([&] { return nodelet.size() >= n; }, 120.0)) << nodelet.size();
  const auto r = nodelet.messages();
  ASSERT_EQ(r.size(), n);

  // The same drive offline, with the configuration and exclusion window of the launch file.
  const std::string out = tmp.path() + "/detect";
  std::string log;
  const int status = runCommand(std::string(ILC_BINARY) + " detect " + drive +
                                    " --tf-frame odom --exclusion-window 20 -q --out " + out,
                                &log);
  ASSERT_EQ(status, 0) << log;
  const std::vector<CsvClosure> offline = readClosuresCsv(out + "/closures.csv");

  std::vector<double> nodelet_keyframes;
  std::vector<CsvClosure> online;
  for (const auto& m : r) {
    if (m->inserted) nodelet_keyframes.push_back(m->header.stamp.toSec());
    for (const auto& c : m->closures) {
      CsvClosure x;
      x.query_id = c.query_id;
      x.match_id = c.match_id;
      x.inliers = static_cast<int>(c.inliers);
      x.transform = fromTransformMsg(c.transform);
      online.push_back(x);
    }
  }
  // Keyframes: the same scans (the nodelet's stamps are the clouds', the offline keyframes' the
  // start of their sweep, which is the cloud's stamp for these clouds).
  const std::vector<StampedPose> offline_keyframes =
      readGroundTruth(out + "/keyframes_tum.txt", PoseFormat::kTum);
  ASSERT_EQ(offline_keyframes.size(), nodelet_keyframes.size());
  for (std::size_t i = 0; i < offline_keyframes.size(); ++i) {
    EXPECT_NEAR(offline_keyframes[i].stamp, nodelet_keyframes[i], 1e-6) << "keyframe " << i;
  }
  // Closures: a test of equality needs some.
  ASSERT_GE(online.size(), 3U);
  ASSERT_EQ(offline.size(), online.size());
  double worst_m = 0.0, worst_deg = 0.0;
  for (std::size_t i = 0; i < online.size(); ++i) {
    EXPECT_EQ(offline[i].query_id, online[i].query_id) << "closure " << i;
    EXPECT_EQ(offline[i].match_id, online[i].match_id) << "closure " << i;
    EXPECT_EQ(offline[i].inliers, online[i].inliers) << "closure " << i;
    const ClosurePoseError e = closurePoseError(offline[i].transform, online[i].transform);
    worst_m = std::max(worst_m, e.translation_m);
    worst_deg = std::max(worst_deg, e.rotation_deg);
  }
  std::printf(
      "ilc detect and the nodelet: %zu keyframes of %zu scans, %zu closures, transforms apart "
      "by at most %.2g m and %.2g deg\n",
      nodelet_keyframes.size(), n, online.size(), worst_m, worst_deg);
  // closures.csv holds 9 significant digits.
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_LT(worst_deg, 1e-5);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_detect_matches_nodelet");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
