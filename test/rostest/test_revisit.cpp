// A revisit of a simulated street through `rosbag play` into the nodelet (in a manager, with tf):
// loop closures between the second pass and the first with the expected ids and transforms, the
// matches image, and the loop markers at the poses looked up in tf at each scan's stamp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>

#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <visualization_msgs/MarkerArray.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ros/loop_markers.h"
#include "intensity_loop_closure/ros/match_image.h"
#include "revisit_bags.h"
#include "revisit_checks.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

constexpr std::size_t kExclusionWindow = 20;  // as in revisit.test

TEST(Revisit, LoopClosuresWithTheExpectedIdsAndTransforms) {
  const ScopedTempDir tmp("revisit");
  const std::string& dir = tmp.path();
  const RevisitBags bags = writeRevisitBags(dir);
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  const KeyframeTruth truth = truthOf(bags);

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  Collector<sensor_msgs::Image> matches(nh, "/matches");
  Collector<visualization_msgs::MarkerArray> markers(nh, "/loop_markers");
  Collector<nav_msgs::Path> paths(nh, "/path");  // the reference backend (pose_graph_node)
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return results.subscriber().getNumPublishers() > 0 &&
               matches.subscriber().getNumPublishers() > 0 &&
               markers.subscriber().getNumPublishers() > 0 &&
               paths.subscriber().getNumPublishers() > 0;
      },
      30.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n1 + n2; }, 120.0)) << results.size();
  spinUntil([] { return false; }, 1.0);  // the last images and markers

  const auto r = results.messages();
  ASSERT_EQ(r.size(), n1 + n2);
  std::size_t second_with_loop = 0, scans_with_loop = 0, closures = 0;
  double t_err_sum = 0.0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i]->query_id, i);
    EXPECT_EQ(r[i]->query_session, 1U);
    EXPECT_NEAR(r[i]->header.stamp.toSec(), truth.stamps[i], 1e-6);
    EXPECT_EQ(r[i]->header.frame_id, bags.frame_id);
    for (const auto& c : r[i]->closures) {
      EXPECT_EQ(c.query_id, i);
      EXPECT_EQ(c.extractor, "orb");
      EXPECT_EQ(c.index, "hbst");
      EXPECT_LE(c.match_id + kExclusionWindow, c.query_id) << "a recent scan was matched";
      ++closures;
    }
    if (r[i]->closures.empty()) continue;
    ASSERT_GE(i, kExclusionWindow);
    t_err_sum += checkClosures(r[i]->closures, truth, i - kExclusionWindow);
    ++scans_with_loop;
    if (i >= n1) ++second_with_loop;
  }
  // Most scans of the second pass close a loop with the first (measured: see the log line).
  std::printf(
      "revisit: %zu of %zu scans of the second pass close a loop, %zu closures, best closure of "
      "each scan %.3f m from the ground truth on average\n",
      second_with_loop, n2, closures,
      scans_with_loop ? t_err_sum / static_cast<double>(scans_with_loop) : 0.0);
  EXPECT_GE(second_with_loop, n2 / 2);

  // The matches image: query over match panel, 64-row panoramas drawn at twice their height.
  const auto images = matches.messages();
  ASSERT_FALSE(images.empty());
  const MatchImageLayout layout = matchImageLayout(64);
  for (const auto& img : images) {
    EXPECT_EQ(img->encoding, "bgr8");
    EXPECT_EQ(img->width, 1024U);
    EXPECT_EQ(static_cast<int>(img->height), layout.match_top + 128);
  }

  // Markers in odom at the tf poses: keyframe i at the ground-truth position of scan i.
  const auto all_markers = markers.messages();
  ASSERT_FALSE(all_markers.empty());
  const visualization_msgs::MarkerArray& last = *all_markers.back();
  const visualization_msgs::Marker* dots = nullptr;
  const visualization_msgs::Marker* edges = nullptr;
  for (const auto& m : last.markers) {
    if (m.ns == kKeyframeMarkers && m.id == 1) dots = &m;
    if (m.ns == kLoopMarkers) edges = &m;
  }
  ASSERT_NE(dots, nullptr);
  EXPECT_EQ(dots->header.frame_id, "odom");
  EXPECT_GE(dots->points.size(), n1 + n2 / 2);
  for (std::size_t i = 0; i < dots->points.size(); ++i) {
    const Eigen::Vector3d p = truth.poses[i].translation();
    EXPECT_NEAR(dots->points[i].x, p.x(), 1e-6) << i;
    EXPECT_NEAR(dots->points[i].y, p.y(), 1e-6) << i;
    EXPECT_NEAR(dots->points[i].z, p.z(), 1e-6) << i;
  }
  ASSERT_NE(edges, nullptr);
  EXPECT_GT(edges->points.size(), 0U);
  EXPECT_EQ(edges->points.size() % 2, 0U);

  // The backend's corrected trajectory: a pose per keyframe, in map, at the scans' stamps. The
  // odometry it was given is the ground truth (tf), so the closures may move it only by their
  // own error: the trust issue's bound for a usable closure, 0.3 m.
  const auto all_paths = paths.messages();
  ASSERT_FALSE(all_paths.empty());
  const nav_msgs::Path& path = *all_paths.back();
  EXPECT_EQ(path.header.frame_id, "map");
  ASSERT_EQ(path.poses.size(), n1 + n2);
  double worst = 0.0;
  for (std::size_t i = 0; i < path.poses.size(); ++i) {
    EXPECT_NEAR(path.poses[i].header.stamp.toSec(), truth.stamps[i], 1e-6);
    const Eigen::Vector3d p(path.poses[i].pose.position.x, path.poses[i].pose.position.y,
                            path.poses[i].pose.position.z);
    worst = std::max(worst, (p - truth.poses[i].translation()).norm());
  }
  std::printf("revisit: backend path of %zu poses, at most %.3f m from the ground truth\n",
              path.poses.size(), worst);
  EXPECT_LT(worst, 0.3);

  intensity_loop_closure::GetStatus status;
  ASSERT_TRUE(callService("/get_status", status));
  EXPECT_EQ(status.response.processed, n1 + n2);
  EXPECT_EQ(status.response.rejected, 0U);
  EXPECT_EQ(status.response.skipped, 0U);
  EXPECT_EQ(status.response.loop_closures, closures);
  EXPECT_EQ(status.response.keyframes, n1 + n2);
  // Deskewing: tf gives every scan its pose; the motion over the sweep comes from the previous
  // scan's pose (or tf at the sweep's end), so only a bag's first scan can lack one.
  std::map<std::string, uint64_t> deskew;
  ASSERT_EQ(status.response.deskew_outcomes.size(), status.response.deskew_counts.size());
  for (std::size_t i = 0; i < status.response.deskew_outcomes.size(); ++i) {
    deskew[status.response.deskew_outcomes[i]] = status.response.deskew_counts[i];
  }
  EXPECT_EQ(deskew["applied"] + deskew["no_motion"], n1 + n2);
  EXPECT_LE(deskew["no_motion"], 2U);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_revisit");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
