// loop_markers: keyframes per session, trajectory, loop edges between keyframes with poses.
#include <gtest/gtest.h>

#include "intensity_loop_closure/ros/loop_markers.h"

namespace ilc {
namespace {

const visualization_msgs::Marker* find(const visualization_msgs::MarkerArray& a,
                                       const std::string& ns, int id) {
  for (const auto& m : a.markers) {
    if (m.ns == ns && m.id == id) return &m;
  }
  return nullptr;
}

TEST(LoopMarkers, SessionsEdgesAndLatest) {
  std::vector<MarkerKeyframe> k(6);
  for (std::size_t i = 0; i < k.size(); ++i) {
    k[i].session = i < 3 ? 1 : 2;
    k[i].position = Eigen::Vector3d(static_cast<double>(i), 2.0, 0.5);
  }
  k[4].position.reset();  // a keyframe without tf
  const auto a = buildLoopMarkers(k, {{5, 1}, {4, 0}, {9, 0}}, "odom", ros::Time(12.5));
  const auto* s1 = find(a, kKeyframeMarkers, 1);
  const auto* s2 = find(a, kKeyframeMarkers, 2);
  ASSERT_NE(s1, nullptr);
  ASSERT_NE(s2, nullptr);
  EXPECT_EQ(s1->points.size(), 3U);
  EXPECT_EQ(s2->points.size(), 2U);  // keyframe 4 has no position
  EXPECT_EQ(s1->header.frame_id, "odom");
  EXPECT_DOUBLE_EQ(s1->header.stamp.toSec(), 12.5);
  EXPECT_NE(s1->color.r, s2->color.r);
  EXPECT_NE(find(a, kTrajectoryMarkers, 1), nullptr);
  const auto* edges = find(a, kLoopMarkers, 0);
  ASSERT_NE(edges, nullptr);
  // Only (5, 1): 4 has no position and 9 does not exist.
  ASSERT_EQ(edges->points.size(), 2U);
  EXPECT_DOUBLE_EQ(edges->points[0].x, 5.0);
  EXPECT_DOUBLE_EQ(edges->points[1].x, 1.0);
  const auto* latest = find(a, kLatestMarker, 0);
  ASSERT_NE(latest, nullptr);
  EXPECT_DOUBLE_EQ(latest->pose.position.x, 5.0);
}

TEST(LoopMarkers, NothingWithoutPositions) {
  std::vector<MarkerKeyframe> k(3);
  EXPECT_TRUE(buildLoopMarkers(k, {{2, 0}}, "map", ros::Time(1.0)).markers.empty());
}

}  // namespace
}  // namespace ilc
