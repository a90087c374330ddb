#include "intensity_loop_closure/ros/loop_closure_messages.h"

#include <cmath>

namespace ilc {

geometry_msgs::Transform toTransformMsg(const Eigen::Isometry3d& pose) {
  geometry_msgs::Transform t;
  t.translation.x = pose.translation().x();
  t.translation.y = pose.translation().y();
  t.translation.z = pose.translation().z();
  Eigen::Quaterniond q(pose.rotation());
  q.normalize();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  t.rotation.w = q.w();
  return t;
}

Eigen::Isometry3d fromTransformMsg(const geometry_msgs::Transform& t) {
  Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  if (q.norm() < 1e-12) q = Eigen::Quaterniond::Identity();
  q.normalize();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return pose;
}

geometry_msgs::Pose toPoseMsg(const Eigen::Isometry3d& pose) {
  const geometry_msgs::Transform t = toTransformMsg(pose);
  geometry_msgs::Pose p;
  p.position.x = t.translation.x;
  p.position.y = t.translation.y;
  p.position.z = t.translation.z;
  p.orientation = t.rotation;
  return p;
}

intensity_loop_closure::LoopClosure toLoopClosureMsg(const LoopClosure& c,
                                                     const std_msgs::Header& header,
                                                     const std::string& extractor,
                                                     const std::string& index,
                                                     const std::string& pose_frame) {
  intensity_loop_closure::LoopClosure m;
  m.header = header;
  // The start of the query's sweep (the keyframe's stamp), which the points were deskewed to;
  // the cloud's own stamp for sensors stamped there (ouster_ros, ilc simulate).
  if (c.query_stamp > 0.0) m.header.stamp = ros::Time(c.query_stamp);
  m.query_id = c.query_id;
  m.match_id = c.match_id;
  m.verified_match_id = c.verified_match_id;
  m.retargeted = c.retargeted;
  m.query_session = c.query_session;
  m.match_session = c.match_session;
  m.match_stamp = ros::Time(std::max(0.0, c.match_stamp));
  m.match_frame_id = c.match_frame_id;
  m.pose_frame_id = pose_frame;
  m.query_pose_valid = c.query_pose.has_value();
  if (c.query_pose) m.query_pose = toPoseMsg(*c.query_pose);
  m.match_pose_valid = c.match_pose.has_value();
  if (c.match_pose) m.match_pose = toPoseMsg(*c.match_pose);
  m.score = c.score;
  m.matches = static_cast<uint32_t>(std::max(0, c.matches));
  m.inliers = static_cast<uint32_t>(std::max(0, c.inliers));
  m.verified = c.verified;
  m.rmse = c.rmse;
  m.icp_refined = c.icp_refined;
  m.icp_fitness = c.icp_fitness;
  m.source = c.bev_planar   ? intensity_loop_closure::LoopClosure::SOURCE_BEV_PLANAR
             : c.bev_guided ? intensity_loop_closure::LoopClosure::SOURCE_BEV_GUIDED
                            : intensity_loop_closure::LoopClosure::SOURCE_PANORAMA;
  m.transform = toTransformMsg(c.transform);
  for (int r = 0; r < 6; ++r) {
    for (int k = 0; k < 6; ++k)
      m.covariance[static_cast<std::size_t>(6 * r + k)] = c.covariance(r, k);
  }
  m.extractor = extractor;
  m.index = index;
  return m;
}

intensity_loop_closure::LoopClosureArray toLoopClosureArrayMsg(
    const DetectionResult& r, const std_msgs::Header& header, const std::string& extractor,
    const std::string& index, double latency_ms, const std::string& pose_frame) {
  intensity_loop_closure::LoopClosureArray a;
  a.header = header;
  a.query_id = r.keyframe_id;
  a.query_session = r.session;
  a.inserted = r.inserted;
  a.persisted = r.persisted;
  a.unpersisted_keyframes = static_cast<uint32_t>(r.unpersisted_keyframes);
  a.keypoints = static_cast<uint32_t>(r.keypoints);
  a.candidates = static_cast<uint32_t>(r.candidates.size());
  a.latency_ms = latency_ms;
  a.closures.reserve(r.loop_closures.size());
  for (const LoopClosure& c : r.loop_closures) {
    a.closures.push_back(toLoopClosureMsg(c, header, extractor, index, pose_frame));
  }
  return a;
}

}  // namespace ilc
