// The reference backend (pose_graph_node) on the nodelet's closures with a drifting odometry
// from a nav_msgs/Odometry topic: a simulated street, then the same street again after the rest
// of the block (the odometry accumulated over every scan in between). The uncorrected path must
// be the odometry, and the corrected one closer to the ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include <nav_msgs/Path.h>
#include <ros/ros.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/eval/trajectory_error.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

std::vector<Eigen::Isometry3d> poses(const nav_msgs::Path& path) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& p : path.poses) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(p.pose.position.x, p.pose.position.y, p.pose.position.z);
    t.linear() = Eigen::Quaterniond(p.pose.orientation.w, p.pose.orientation.x,
                                    p.pose.orientation.y, p.pose.orientation.z)
                     .normalized()
                     .toRotationMatrix();
    out.push_back(t);
  }
  return out;
}

TEST(Backend, OdometryFromATopicIsCorrectedByTheClosures) {
  const ScopedTempDir tmp("backend");
  RevisitSpec spec;
  spec.odometry_noise = 0.05;  // 5x the simulator's default: drift the closures must undo
  // backend_base_frame.test: tf and odometry of a robot base, the sensor on it by /tf_static.
  ros::NodeHandle("~").param<std::string>("base_frame", spec.base_frame, "");
  const RevisitBags bags = writeRevisitBags(tmp.path(), spec);
  const std::size_t n1 = bags.first.stamps.size(), n2 = bags.second.stamps.size();
  std::vector<Eigen::Isometry3d> truth = bags.first.poses, odometry = bags.first.odometry;
  truth.insert(truth.end(), bags.second.poses.begin(), bags.second.poses.end());
  odometry.insert(odometry.end(), bags.second.odometry.begin(), bags.second.odometry.end());
  ASSERT_EQ(odometry.size(), n1 + n2);

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> results(nh, "/loop_closures");
  Collector<nav_msgs::Path> paths(nh, "/path");
  Collector<nav_msgs::Path> odometry_paths(nh, "/odometry_path");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(waitForSubscriber("/odometry/noisy", "/pose_graph", 60.0));
  ASSERT_TRUE(spinUntil(
      [&] {
        return results.subscriber().getNumPublishers() > 0 &&
               paths.subscriber().getNumPublishers() > 0 &&
               odometry_paths.subscriber().getNumPublishers() > 0;
      },
      30.0));
  const std::string remap = bags.topic + ":=/points";
  ASSERT_TRUE(playBag(bags.first.path, {remap}));
  ASSERT_TRUE(playBag(bags.second.path, {remap}));
  ASSERT_TRUE(spinUntil([&] { return results.size() >= n1 + n2; }, 120.0)) << results.size();
  spinUntil([] { return false; }, 1.0);  // the last paths

  std::size_t closures = 0;
  for (const auto& r : results.messages()) closures += r->closures.size();
  ASSERT_GT(closures, 0U) << "the revisit closed no loop: nothing for the backend to correct";
  ASSERT_FALSE(paths.messages().empty());
  ASSERT_FALSE(odometry_paths.messages().empty());
  const std::vector<Eigen::Isometry3d> optimised = poses(*paths.messages().back());
  const std::vector<Eigen::Isometry3d> uncorrected = poses(*odometry_paths.messages().back());
  ASSERT_EQ(optimised.size(), n1 + n2);
  ASSERT_EQ(uncorrected.size(), n1 + n2);
  // The backend's nodes sit at the odometry of the topic, not at tf's exact poses (with a base
  // frame: the base's odometry times the mounting, 1.6 m above it).
  double worst = 0.0;
  for (std::size_t i = 0; i < uncorrected.size(); ++i) {
    worst = std::max(worst, (uncorrected[i].translation() - odometry[i].translation()).norm());
  }
  EXPECT_LT(worst, 1e-4);
  const double before = absoluteTrajectoryError(uncorrected, truth).rmse;
  const double after = absoluteTrajectoryError(optimised, truth).rmse;
  std::printf("backend: %zu closures; ATE odometry %.3f m -> optimised %.3f m\n", closures, before,
              after);
  // The odometry must have drifted for the test to mean anything.
  ASSERT_GT(before, 0.2);
  // The goal of the trust issue: at most a fifth of the odometry's error.
  EXPECT_LE(after, before / 5.0);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_backend");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
