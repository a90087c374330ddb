// Detector results as messages: ids, stamps, transform (same convention), covariance layout.
#include <gtest/gtest.h>

#include <cmath>

#include "intensity_loop_closure/ros/loop_closure_messages.h"

namespace ilc {
namespace {

TEST(LoopClosureMessages, TransformRoundTrip) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  p.pretranslate(Eigen::Vector3d(1.5, -2.0, 0.25));
  const geometry_msgs::Transform t = toTransformMsg(p);
  EXPECT_DOUBLE_EQ(t.translation.x, 1.5);
  EXPECT_DOUBLE_EQ(t.translation.z, 0.25);
  const Eigen::Isometry3d back = fromTransformMsg(t);
  EXPECT_LT((back.matrix() - p.matrix()).norm(), 1e-12);
  // The message maps a query point to the match frame as the core's transform does.
  const Eigen::Vector3d q(3.0, 1.0, -1.0);
  EXPECT_LT((back * q - p * q).norm(), 1e-12);
}

TEST(LoopClosureMessages, ArrayCarriesEveryField) {
  DetectionResult r;
  r.keyframe_id = 42;
  r.session = 2;
  r.inserted = true;
  r.persisted = false;  // held in memory: the database did not take it
  r.unpersisted_keyframes = 3;
  r.keypoints = 280;
  r.candidates.resize(5);
  LoopClosure c;
  c.query_id = 42;
  c.match_id = 7;
  c.query_session = 2;
  c.match_session = 1;
  c.query_stamp = 1600000004.2;
  c.match_stamp = 1600000000.7;
  c.score = 0.31;
  c.matches = 120;
  c.inliers = 85;
  c.verified = true;
  c.rmse = 0.08;
  c.icp_refined = true;
  c.icp_fitness = 0.012;
  c.transform.translation() = Eigen::Vector3d(0.5, 0.1, 0.0);
  c.match_frame_id = "velodyne";
  Eigen::Isometry3d match_pose = Eigen::Isometry3d::Identity();
  match_pose.rotate(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  match_pose.pretranslate(Eigen::Vector3d(10.0, -3.0, 0.5));
  c.match_pose = match_pose;  // the query's pose unknown (no tf at its stamp)
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) c.covariance(i, j) = 10 * i + j;
  }
  r.loop_closures.push_back(c);
  std_msgs::Header h;
  h.frame_id = "os_sensor";
  h.stamp = ros::Time(1600000004.2);
  const auto a = toLoopClosureArrayMsg(r, h, "orb", "hbst", 12.5, "odom");
  EXPECT_EQ(a.header.frame_id, "os_sensor");
  EXPECT_EQ(a.query_id, 42U);
  EXPECT_EQ(a.query_session, 2U);
  EXPECT_TRUE(a.inserted);
  EXPECT_FALSE(a.persisted);
  EXPECT_EQ(a.unpersisted_keyframes, 3U);
  EXPECT_EQ(a.keypoints, 280U);
  EXPECT_EQ(a.candidates, 5U);
  EXPECT_DOUBLE_EQ(a.latency_ms, 12.5);
  ASSERT_EQ(a.closures.size(), 1U);
  const auto& m = a.closures[0];
  EXPECT_EQ(m.header.stamp, h.stamp);
  EXPECT_EQ(m.query_id, 42U);
  EXPECT_EQ(m.match_id, 7U);
  EXPECT_EQ(m.match_session, 1U);
  EXPECT_NEAR(m.match_stamp.toSec(), 1600000000.7, 1e-6);
  EXPECT_DOUBLE_EQ(m.score, 0.31);
  EXPECT_EQ(m.matches, 120U);
  EXPECT_EQ(m.inliers, 85U);
  EXPECT_TRUE(m.verified);
  EXPECT_DOUBLE_EQ(m.rmse, 0.08);
  EXPECT_TRUE(m.icp_refined);
  EXPECT_DOUBLE_EQ(m.icp_fitness, 0.012);
  EXPECT_DOUBLE_EQ(m.transform.translation.x, 0.5);
  EXPECT_DOUBLE_EQ(m.covariance[6 * 2 + 3], 23.0);  // row-major
  EXPECT_EQ(m.extractor, "orb");
  EXPECT_EQ(m.index, "hbst");
  EXPECT_EQ(m.match_frame_id, "velodyne");
  EXPECT_EQ(m.pose_frame_id, "odom");
  EXPECT_FALSE(m.query_pose_valid);
  ASSERT_TRUE(m.match_pose_valid);
  EXPECT_DOUBLE_EQ(m.match_pose.position.x, 10.0);
  EXPECT_DOUBLE_EQ(m.match_pose.position.z, 0.5);
  EXPECT_NEAR(m.match_pose.orientation.z, std::sin(0.2), 1e-12);
  EXPECT_NEAR(m.match_pose.orientation.w, std::cos(0.2), 1e-12);
}

}  // namespace
}  // namespace ilc
