// Local maps in the nodelet: a simulated VLP-16 revisit through `rosbag play`. With tf, every
// keyframe is rendered from the local map of its last scans (counted in get_status, published on
// local_map in the fixed frame) and the second pass closes loops with the first at the right
// transforms; where tf never has the fixed frame, every keyframe falls back to its own scan,
// counted as no_pose, and the nodelet goes on.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

constexpr std::size_t kExclusionWindow = 20;  // as in local_map.test

std::map<std::string, uint64_t> localMapCounts(const intensity_loop_closure::GetStatus& s) {
  std::map<std::string, uint64_t> counts;
  EXPECT_EQ(s.response.local_map_outcomes.size(), s.response.local_map_counts.size());
  for (std::size_t i = 0; i < s.response.local_map_outcomes.size(); ++i) {
    counts[s.response.local_map_outcomes[i]] = s.response.local_map_counts[i];
  }
  return counts;
}

TEST(LocalMapNodelet, KeyframesFromLocalMapsWithTfAndSingleScansWithout) {
  const ScopedTempDir tmp("local_map");
  RevisitSpec spec;
  spec.sensor = "vlp16";
  const RevisitBags bags = writeRevisitBags(tmp.path(), spec);
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  const KeyframeTruth truth = truthOf(bags);

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  Collector<intensity_loop_closure::LoopClosureArray> fallback(nh, "/no_tf/loop_closures");
  Collector<sensor_msgs::PointCloud2> maps(nh, "/local_map");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return results.subscriber().getNumPublishers() > 0 &&
               fallback.subscriber().getNumPublishers() > 0 &&
               maps.subscriber().getNumPublishers() > 0;
      },
      30.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(
      spinUntil([&] { return results.size() >= n1 + n2 && fallback.size() >= n1 + n2; }, 120.0))
      << results.size() << " " << fallback.size();
  spinUntil([] { return false; }, 1.0);  // the last local map

  // With tf: the local map of each scan; the two bags are 45 s apart in the drive, so the
  // second starts a new map (restarted), and a map holds at most the preset's scans.
  const LocalMapConfig preset = loadSensorPreset("vlp16").local_map;
  ASSERT_TRUE(preset.enabled);
  intensity_loop_closure::GetStatus status;
  ASSERT_TRUE(callService("/get_status", status));
  EXPECT_EQ(status.response.processed, n1 + n2);
  EXPECT_EQ(status.response.rejected, 0U);
  std::map<std::string, uint64_t> counts = localMapCounts(status);
  EXPECT_EQ(counts["accumulated"] + counts["restarted"], n1 + n2);
  EXPECT_LE(counts["restarted"], 2U);
  EXPECT_EQ(counts["no_pose"], 0U);
  EXPECT_EQ(status.response.local_map_scans, static_cast<uint32_t>(preset.scans));
  EXPECT_GT(status.response.local_map_points, 0U);
  EXPECT_EQ(status.response.local_map_bytes, 16 * status.response.local_map_points);

  // The second pass closes loops with the first, at the right transforms (the revisit test's
  // tolerances); one VLP-16 scan alone has no keypoints for it (issue 19: 0 on the real one).
  const auto r = results.messages();
  ASSERT_EQ(r.size(), n1 + n2);
  std::size_t second_with_loop = 0;
  double t_err_sum = 0.0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i]->query_id, i);
    EXPECT_NEAR(r[i]->header.stamp.toSec(), truth.stamps[i], 1e-6);
    if (r[i]->closures.empty()) continue;
    ASSERT_GE(i, kExclusionWindow);
    t_err_sum += checkClosures(r[i]->closures, truth, i - kExclusionWindow);
    if (i >= n1) ++second_with_loop;
  }
  std::printf(
      "local map: %zu of %zu scans of the second pass close a loop, best closure %.3f m "
      "from the ground truth on average\n",
      second_with_loop, n2,
      second_with_loop ? t_err_sum / static_cast<double>(second_with_loop) : 0.0);
  EXPECT_GE(second_with_loop, n2 / 2);

  // local_map: the map's points in odom (moved there by pcl_ros with tf), at the keyframe's
  // stamp; every point within the sensor's range of the keyframe's true position.
  const auto clouds = maps.messages();
  ASSERT_FALSE(clouds.empty());
  const sensor_msgs::PointCloud2& last = *clouds.back();
  ASSERT_EQ(last.width, status.response.local_map_points);
  EXPECT_EQ(last.point_step, 16U);
  std::size_t k = 0;
  while (k < truth.stamps.size() && std::abs(truth.stamps[k] - last.header.stamp.toSec()) > 1e-6)
    ++k;
  ASSERT_LT(k, truth.stamps.size());
#ifdef ILC_HAVE_PCL_ROS
  EXPECT_EQ(last.header.frame_id, "odom");
  const Eigen::Vector3d centre = truth.poses[k].translation();
#else
  EXPECT_EQ(last.header.frame_id, bags.frame_id);
  const Eigen::Vector3d centre = Eigen::Vector3d::Zero();
#endif
  std::size_t far = 0;
  for (std::size_t i = 0; i < last.width; ++i) {
    float p[3];
    std::memcpy(p, last.data.data() + 16 * i, sizeof(p));
    if ((Eigen::Vector3d(p[0], p[1], p[2]) - centre).norm() > 100.0 + 12.0) ++far;
  }
  EXPECT_EQ(far, 0U);

  // Without tf: every keyframe from its own scan, counted, and nothing rejected or lost.
  intensity_loop_closure::GetStatus no_tf;
  ASSERT_TRUE(callService("/no_tf/get_status", no_tf));
  EXPECT_EQ(no_tf.response.processed, n1 + n2);
  EXPECT_EQ(no_tf.response.rejected, 0U);
  EXPECT_EQ(no_tf.response.errors, 0U);
  EXPECT_EQ(no_tf.response.keyframes, n1 + n2);
  counts = localMapCounts(no_tf);
  EXPECT_EQ(counts["no_pose"], n1 + n2);
  EXPECT_EQ(no_tf.response.local_map_scans, 1U);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_local_map_nodelet");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
