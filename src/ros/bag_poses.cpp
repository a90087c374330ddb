#include "intensity_loop_closure/ros/bag_poses.h"

#include <cmath>
#include <set>
#include <stdexcept>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "intensity_loop_closure/ros/loop_closure_messages.h"
#include "rosbag_util.h"

namespace ilc {
namespace {

using rosbag_util::openBag;
using rosbag_util::topicsOfType;

/// Whether @p name carries tf2_msgs/TFMessage (or the older tf/tfMessage of the same
/// definition).
bool isTfTopic(rosbag::Bag& bag, const std::string& name) {
  return topicsOfType(bag, "tf2_msgs/TFMessage").count(name) > 0 ||
         topicsOfType(bag, "tf/tfMessage").count(name) > 0;
}

/// The pose of a message, or nullopt when it is not finite or its quaternion is not one.
std::optional<Eigen::Isometry3d> fromPoseMsg(const geometry_msgs::Pose& p) {
  const Eigen::Vector3d t(p.position.x, p.position.y, p.position.z);
  Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
  if (!t.allFinite() || !q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-2) {
    return std::nullopt;
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = t;
  pose.linear() = q.normalized().toRotationMatrix();
  return pose;
}

}  // namespace

struct BagTransforms::Impl {
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;  // /tf in the bag's order
  rosbag::View::iterator next;
  tf2::BufferCore buffer;
  double lookahead;
  std::size_t read = 0;

  Impl(double lookahead_s, double cache_s)
      : buffer(ros::Duration(cache_s)), lookahead(lookahead_s) {}

  void add(const tf2_msgs::TFMessage& msg, bool is_static) {
    for (const geometry_msgs::TransformStamped& t : msg.transforms) {
      // A malformed transform (empty frame, non-finite values) is left out, as tf2 does.
      if (buffer.setTransform(t, "bag", is_static)) ++read;
    }
  }

  void advanceTo(double stamp) {
    while (next != view->end() && next->getTime().toSec() <= stamp + lookahead) {
      if (const auto msg = next->instantiate<tf2_msgs::TFMessage>()) add(*msg, false);
      ++next;
    }
  }
};

BagTransforms::BagTransforms(const std::string& path, double lookahead, double cache)
    : impl_(std::make_unique<Impl>(lookahead, cache)) {
  openBag(impl_->bag, path);
  if (isTfTopic(impl_->bag, "/tf_static")) {
    rosbag::View view(impl_->bag, rosbag::TopicQuery("/tf_static"));
    for (const rosbag::MessageInstance& m : view) {
      if (const auto msg = m.instantiate<tf2_msgs::TFMessage>()) impl_->add(*msg, true);
    }
  }
  // A View over no topic would read every message: with no /tf, an empty query of /tf.
  impl_->view = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery("/tf"));
  impl_->next = impl_->view->begin();
}

BagTransforms::~BagTransforms() = default;

std::optional<Eigen::Isometry3d> BagTransforms::lookup(const std::string& fixed,
                                                       const std::string& frame, double stamp,
                                                       std::string* why) {
  // Time 0 is tf2's "the latest transform", not a time.
  if (!(stamp > 0.0)) {
    if (why) *why = "no time (stamp 0)";
    return std::nullopt;
  }
  impl_->advanceTo(stamp);
  try {
    const geometry_msgs::TransformStamped t =
        impl_->buffer.lookupTransform(fixed, frame, ros::Time(stamp));
    return fromTransformMsg(t.transform);
  } catch (const tf2::TransformException& e) {
    if (why) *why = e.what();
    return std::nullopt;
  }
}

std::size_t BagTransforms::transformsRead() const { return impl_->read; }

std::vector<BagOdometryPose> readBagOdometry(const std::string& path, const std::string& topic,
                                             std::size_t* left_out) {
  rosbag::Bag bag;
  openBag(bag, path);
  const std::set<std::string> topics = topicsOfType(bag, "nav_msgs/Odometry");
  if (topics.count(topic) == 0) {
    std::string known;
    for (const std::string& t : topics) known += (known.empty() ? "" : ", ") + t;
    throw std::runtime_error("bag '" + path + "' has no nav_msgs/Odometry topic '" + topic +
                             "' (it has: " + (known.empty() ? "none" : known) + ")");
  }
  std::vector<BagOdometryPose> out;
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<nav_msgs::Odometry>();
    if (!msg) continue;
    const std::optional<Eigen::Isometry3d> pose = fromPoseMsg(msg->pose.pose);
    if (!pose) {
      if (left_out) ++*left_out;
      continue;
    }
    BagOdometryPose p;
    p.stamp = msg->header.stamp.toSec();
    p.pose = *pose;
    p.frame_id = msg->header.frame_id;
    p.child_frame_id = msg->child_frame_id;
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace ilc
