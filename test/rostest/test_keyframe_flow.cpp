// The keyframe policy in the nodelet (issue 20): a simulated revisit through `rosbag play`,
// poses from tf. At most a third of the scans become keyframes (3 m at 1 m per scan), every
// scan is queried and published, no scan publishes more than one closure, every closure joins
// two keyframes (a closure of a scan that is not one is handed on to the last keyframe, with
// that keyframe's id, stamp and transform), the transforms are right against the ground truth,
// and get_status counts what was handed on and left out. Each closure carries the match's
// frame and both keyframes' poses in odom (tf), and get_keyframe returns every keyframe's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <ros/ros.h>

#include "intensity_loop_closure/GetKeyframe.h"
#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

constexpr std::size_t kExclusionWindow = 20;  // as in keyframe_flow.test

/// Metres and degrees between a pose in a message and the truth: tf carries the truth at the
/// scans' stamps, so only rounding separates them.
constexpr double kPoseTolerance = 1e-3;

void expectPose(const geometry_msgs::Pose& m, const Eigen::Isometry3d& truth,
                const std::string& what) {
  const Eigen::Vector3d t(m.position.x, m.position.y, m.position.z);
  const Eigen::Quaterniond q(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z);
  EXPECT_LT((t - truth.translation()).norm(), kPoseTolerance) << what;
  EXPECT_LT(q.angularDistance(Eigen::Quaterniond(truth.linear())) * 180.0 / M_PI, kPoseTolerance)
      << what;
}

/// What one nodelet published for the played scans, checked as the test's header says.
struct FlowCounts {
  std::size_t keyframes = 0;
  std::size_t closures = 0;
  std::size_t handed_on = 0;
  std::size_t second_pass_keyframes = 0;
  std::size_t second_pass_keyframes_closed = 0;
};

FlowCounts checkFlow(const std::vector<intensity_loop_closure::LoopClosureArray::ConstPtr>& r,
                     const KeyframeTruth& scans, std::size_t n1, bool one_per_keyframe) {
  // The keyframes (inserted) numbered in order, each the scan that moved 3 m from the last one,
  // by tf.
  FlowCounts n;
  KeyframeTruth keyframes;                 // by keyframe id
  std::vector<std::size_t> scan_of;        // keyframe id -> scan
  std::vector<std::size_t> last_keyframe;  // scan -> the last keyframe id at or before it
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (r[i]->inserted) {
      EXPECT_EQ(r[i]->query_id, keyframes.poses.size()) << "scan " << i;
      if (!scan_of.empty()) {
        const double moved =
            (scans.poses[i].translation() - scans.poses[scan_of.back()].translation()).norm();
        EXPECT_GE(moved, 3.0 - 0.05) << "scan " << i;
      }
      keyframes.stamps.push_back(scans.stamps[i]);
      keyframes.poses.push_back(scans.poses[i]);
      scan_of.push_back(i);
    }
    if (scan_of.empty()) {
      ADD_FAILURE() << "the first scan is no keyframe";
      return n;
    }
    last_keyframe.push_back(scan_of.size() - 1);
  }
  n.keyframes = scan_of.size();
  // At most one closure per scan (and per keyframe, with the limit); each between two
  // keyframes, with the transform between their true poses.
  std::map<uint64_t, int> per_keyframe;
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_LE(r[i]->closures.size(), 1U) << "scan " << i;
    if (r[i]->closures.empty()) continue;
    const intensity_loop_closure::LoopClosure& c = r[i]->closures[0];
    ++n.closures;
    EXPECT_EQ(c.query_id, last_keyframe[i]) << "scan " << i;
    if (!r[i]->inserted) ++n.handed_on;
    if (++per_keyframe[c.query_id] == 1 && i >= n1) ++n.second_pass_keyframes_closed;
    if (one_per_keyframe) {
      EXPECT_LE(per_keyframe[c.query_id], 1) << "keyframe " << c.query_id;
    }
    // The candidates: keyframes of scans outside the exclusion window of this scan.
    if (i < kExclusionWindow) {
      ADD_FAILURE() << "scan " << i << " closed a loop inside the exclusion window";
      continue;
    }
    checkClosure(c, keyframes, last_keyframe[i - kExclusionWindow], bestClosureTolerance());
    // What a backend needs to place the edge: both keyframes' poses in odom (the query's is the
    // keyframe's it was handed to) and the match's sensor frame.
    EXPECT_EQ(c.pose_frame_id, "odom");
    EXPECT_EQ(c.match_frame_id, r[i]->header.frame_id);
    EXPECT_FALSE(c.match_frame_id.empty());
    EXPECT_TRUE(c.query_pose_valid && c.match_pose_valid) << "scan " << i;
    if (c.query_id < keyframes.poses.size() && c.match_id < keyframes.poses.size()) {
      expectPose(c.query_pose, keyframes.poses[c.query_id],
                 "query pose, scan " + std::to_string(i));
      expectPose(c.match_pose, keyframes.poses[c.match_id],
                 "match pose, scan " + std::to_string(i));
    }
  }
  for (const std::size_t s : scan_of) n.second_pass_keyframes += s >= n1 ? 1 : 0;
  return n;
}

/// get_keyframe returns each keyframe's stamp, frame and pose, and says when an id is unknown.
void expectKeyframes(const std::string& service,
                     const std::vector<intensity_loop_closure::LoopClosureArray::ConstPtr>& r,
                     const KeyframeTruth& scans) {
  uint64_t id = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!r[i]->inserted) continue;
    intensity_loop_closure::GetKeyframe k;
    k.request.id = id;
    ASSERT_TRUE(callService(service, k));
    ASSERT_TRUE(k.response.found) << k.response.message;
    EXPECT_EQ(k.response.keyframes, r.back()->query_id + (r.back()->inserted ? 1 : 0));
    EXPECT_EQ(k.response.session, 1U);
    EXPECT_NEAR(k.response.stamp.toSec(), scans.stamps[i], 1e-6) << "keyframe " << id;
    EXPECT_EQ(k.response.frame_id, r[i]->header.frame_id);
    EXPECT_EQ(k.response.pose_frame_id, "odom");
    ASSERT_TRUE(k.response.pose_valid);
    expectPose(k.response.pose, scans.poses[i], "keyframe " + std::to_string(id));
    ++id;
  }
  intensity_loop_closure::GetKeyframe unknown;
  unknown.request.id = id + 5;
  ASSERT_TRUE(callService(service, unknown));
  EXPECT_FALSE(unknown.response.found);
  EXPECT_NE(unknown.response.message.find("no keyframe"), std::string::npos);
}

void expectStatus(const std::string& service, std::size_t scans, const FlowCounts& n) {
  intensity_loop_closure::GetStatus status;
  ASSERT_TRUE(callService(service, status));
  EXPECT_EQ(status.response.processed, scans);
  EXPECT_EQ(status.response.keyframes, n.keyframes);
  EXPECT_EQ(status.response.non_keyframes, scans - n.keyframes);
  EXPECT_EQ(status.response.keyframes_promoted, 0U);
  EXPECT_EQ(status.response.closures_handed_on, n.handed_on);
}

TEST(KeyframeFlowNodelet, KeyframesEveryThreeMetresAndOneClosurePerScanBetweenKeyframes) {
  const ScopedTempDir tmp("keyframe_flow");
  const RevisitBags bags = writeRevisitBags(tmp.path());
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  const KeyframeTruth scans = truthOf(bags);  // by scan, in the order played

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> limited(nh, "/loop_closures");
  Collector<intensity_loop_closure::LoopClosureArray> unlimited(nh, "/unlimited/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return limited.subscriber().getNumPublishers() > 0 &&
               unlimited.subscriber().getNumPublishers() > 0;
      },
      30.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(
      spinUntil([&] { return limited.size() >= n1 + n2 && unlimited.size() >= n1 + n2; }, 120.0))
      << limited.size() << " " << unlimited.size();
  const auto r = limited.messages();
  const auto u = unlimited.messages();
  ASSERT_EQ(r.size(), n1 + n2);
  ASSERT_EQ(u.size(), n1 + n2);

  // The policy: at most a third of the scans kept (and the first), every second-pass keyframe
  // but one closing a loop, once.
  const FlowCounts one = checkFlow(r, scans, n1, true);
  std::printf(
      "keyframe policy in the nodelet: %zu keyframes of %zu scans; %zu of the second pass's %zu "
      "keyframes closed a loop; %zu closures, %zu handed on\n",
      one.keyframes, r.size(), one.second_pass_keyframes_closed, one.second_pass_keyframes,
      one.closures, one.handed_on);
  EXPECT_LE(3 * one.keyframes, r.size() + 3);
  ASSERT_GE(one.second_pass_keyframes, 3U);
  EXPECT_GE(one.second_pass_keyframes_closed + 1, one.second_pass_keyframes);
  expectStatus("/get_status", n1 + n2, one);
  expectKeyframes("/get_keyframe", r, scans);

  // Without the limit per keyframe: the same keyframes, and the scans between them hand their
  // closures on, at the right transforms (checked in checkFlow).
  const FlowCounts all = checkFlow(u, scans, n1, false);
  std::printf("without the limit per keyframe: %zu closures, %zu handed on\n", all.closures,
              all.handed_on);
  EXPECT_EQ(all.keyframes, one.keyframes);
  EXPECT_GT(all.handed_on, 0U);
  EXPECT_GT(all.closures, one.closures);
  expectStatus("/unlimited/get_status", n1 + n2, all);
  // Both verify the same scans against the same keyframes: what the limit left out is counted.
  intensity_loop_closure::GetStatus status;
  ASSERT_TRUE(callService("/get_status", status));
  EXPECT_GE(status.response.closures_suppressed, all.closures - one.closures);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_keyframe_flow");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
