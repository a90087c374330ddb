// Real recordings through `rosbag play` into the nodelet (in a manager) and the standalone node:
// every cloud is processed and gives a mono8 panorama of the sensor's size; nothing is rejected.
#include <gtest/gtest.h>

#include <map>
#include <string>

#include <ros/ros.h>
#include <sensor_msgs/Image.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "rostest_support.h"
#include "test_data.h"

namespace ilc {
namespace test {
namespace {

struct Case {
  std::string ns;         ///< namespace of the nodelet or node
  std::string node;       ///< the node that subscribes (a nodelet's manager, or the node)
  std::string bag;        ///< under the shared data folder
  std::string bag_topic;  ///< the bag's PointCloud2 topic
  std::size_t clouds;     ///< PointCloud2 messages in the bag
  int rows, cols;         ///< panorama size
  /// The preset forms keyframes from local maps, but the launch sets no fixed_frame: every
  /// keyframe from its own scan, counted as no_pose.
  bool local_map_without_poses = false;
};

void playAndCheck(const Case& c) {
  ILC_SHARED_DATA_OR_SKIP(data);
  ros::NodeHandle nh;
  Collector<sensor_msgs::Image> panoramas(nh, "/" + c.ns + "/panorama");
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/" + c.ns + "/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/" + c.ns + "/points", c.node, 60.0))
      << c.node << " never subscribed to /" << c.ns << "/points";
  ASSERT_TRUE(spinUntil(
      [&] {
        return panoramas.subscriber().getNumPublishers() > 0 &&
               results.subscriber().getNumPublishers() > 0;
      },
      30.0));
  ASSERT_TRUE(playBag(data + "/" + c.bag, {c.bag_topic + ":=/" + c.ns + "/points"},
                      "--topics " + c.bag_topic));
  ASSERT_TRUE(
      spinUntil([&] { return results.size() >= c.clouds && panoramas.size() >= c.clouds; }, 60.0))
      << c.ns << ": " << results.size() << " results, " << panoramas.size() << " panoramas of "
      << c.clouds << " clouds";
  for (const auto& p : panoramas.messages()) {
    EXPECT_EQ(p->encoding, "mono8");
    EXPECT_EQ(static_cast<int>(p->height), c.rows) << c.ns;
    EXPECT_EQ(static_cast<int>(p->width), c.cols) << c.ns;
    EXPECT_EQ(p->data.size(), static_cast<std::size_t>(c.rows) * static_cast<std::size_t>(c.cols));
    // A real scan: far from a blank image.
    std::size_t lit = 0;
    for (const uint8_t v : p->data) lit += v > 0 ? 1 : 0;
    EXPECT_GT(lit, p->data.size() / 5) << c.ns;
  }
  const auto r = results.messages();
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i]->query_id, i) << c.ns;
    EXPECT_TRUE(r[i]->inserted);
    EXPECT_GT(r[i]->keypoints, 0U) << c.ns;
    EXPECT_TRUE(r[i]->closures.empty())
        << c.ns << ": consecutive scans are in the exclusion window";
  }
  intensity_loop_closure::GetStatus status;
  ASSERT_TRUE(callService("/" + c.ns + "/get_status", status));
  EXPECT_EQ(status.response.received, c.clouds);
  EXPECT_EQ(status.response.processed, c.clouds);
  EXPECT_EQ(status.response.rejected, 0U) << status.response.last_rejection;
  EXPECT_EQ(status.response.skipped, 0U);
  EXPECT_EQ(status.response.keyframes, c.clouds);
  EXPECT_EQ(status.response.timing_samples, c.clouds);
  ASSERT_EQ(status.response.timings.size(), 8U);
  for (const auto& t : status.response.timings) {
    EXPECT_GE(t.median_ms, 0.0) << t.stage;
    EXPECT_GE(t.p95_ms, t.median_ms) << t.stage;
    EXPECT_GE(t.max_ms, t.p95_ms) << t.stage;
  }
  std::map<std::string, uint64_t> local_map;
  for (std::size_t i = 0; i < status.response.local_map_outcomes.size(); ++i)
    local_map[status.response.local_map_outcomes[i]] = status.response.local_map_counts.at(i);
  if (c.local_map_without_poses) {
    EXPECT_EQ(local_map["no_pose"], c.clouds) << c.ns;
    EXPECT_EQ(status.response.local_map_scans, 1U) << c.ns;
  } else {
    EXPECT_TRUE(local_map.empty()) << c.ns;
  }
  EXPECT_EQ(status.response.timings.back().stage, "latency");
  EXPECT_GT(status.response.timings.back().median_ms, 0.0);
}

TEST(RealBags, NodeletInAManagerOuster) {
  playAndCheck({"ouster", "/lc_manager", "ouster/os2_128_street.bag", "/os_cloud_node/points", 1,
                128, 1024});
}

TEST(RealBags, NodeletInAManagerKitti) {
  playAndCheck({"kitti", "/lc_manager", "kitti00_0-5.bag", "/kitti/velo/pointcloud", 6, 64, 1024});
}

TEST(RealBags, StandaloneNodeVls128) {
  playAndCheck(
      {"vls128", "/vls128/loop_closure", "velodyne/vls128.bag", "/velodyne_points", 1, 128, 1024});
}

TEST(RealBags, StandaloneNodeVlp16) {
  // The vlp16 preset renders keyframes from local maps at 64 rows; the recording holds one scan
  // and no tf, so the keyframe is its scan alone, rendered on those 64 rows.
  playAndCheck({"vlp16", "/vlp16/loop_closure", "velodyne/vlp16.bag", "/velodyne_points", 1, 64,
                1024, true});
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_real_bags");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
