// The reference pose-graph backend as a ROS node: subscribes to the detector's loop_closures
// (one LoopClosureArray per processed scan), gives every stored keyframe a node at its
// odometry pose (tf: odom_frame <- the scan's frame at the scan's stamp; or, with
// odometry_topic, the nav_msgs/Odometry there interpolated to the scan's stamp, moved from its
// child_frame_id to the scan's frame by tf when the two differ), adds each closure as a
// loop edge, solves after each scan that brought closures, and publishes the corrected
// trajectory (nav_msgs/Path `path`, in map_frame) beside the uncorrected one (`odometry_path`,
// the keyframes' odometry poses in odom_frame) and the map -> odom transform on tf. The
// logic is ilc::ClosureGraph's (library ilc_backend); this file only converts and publishes.
//
// Parameters (private): odom_frame ("odom"), map_frame ("map"), tf_timeout (s, 0.2),
// publish_tf (true), loop_loss ("cauchy" | "huber" | "none"), loss_scale (3.5),
// odometry_noise (m per sqrt(m), 0.02), odometry_rotation_noise (rad per sqrt(m), 0.002),
// odometry_topic ("" = tf), odometry_tolerance (s, 0.1: how far from the scan's stamp an
// odometry message may be). With odometry_topic a scan newer than the newest odometry waits
// for it, at most tf_timeout.
#include <algorithm>
#include <cmath>
#include <deque>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/backend/closure_graph.h"
#include "intensity_loop_closure/ros/loop_closure_messages.h"

namespace {

class PoseGraphNode {
 public:
  PoseGraphNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, ilc::PoseGraphConfig config,
                ilc::OdometryNoise noise)
      : graph_(config, noise), listener_(buffer_) {
    pnh.param<std::string>("odom_frame", odom_frame_, "odom");
    pnh.param<std::string>("map_frame", map_frame_, "map");
    pnh.param("tf_timeout", tf_timeout_, 0.2);
    pnh.param("publish_tf", publish_tf_, true);
    pnh.param<std::string>("odometry_topic", odometry_topic_, "");
    pnh.param("odometry_tolerance", odometry_tolerance_, 0.1);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 1, true);
    odometry_path_pub_ = nh.advertise<nav_msgs::Path>("odometry_path", 1, true);
    if (!odometry_topic_.empty()) {
      odometry_sub_ = nh.subscribe(odometry_topic_, 1000, &PoseGraphNode::onOdometry, this);
      // Scans still waiting for odometry after tf_timeout go on with the nearest within the
      // tolerance (or are left out, counted).
      wait_timer_ = nh.createWallTimer(ros::WallDuration(0.05),
                                       [this](const ros::WallTimerEvent&) { flushWaiting(); });
    }
    sub_ = nh.subscribe("loop_closures", 100, &PoseGraphNode::onClosures, this);
    ROS_INFO("pose_graph: keyframe poses from %s",
             odometry_topic_.empty() ? ("tf (" + odom_frame_ + ")").c_str()
                                     : (odometry_topic_ + " (nav_msgs/Odometry)").c_str());
  }

 private:
  struct OdometrySample {
    double stamp = 0.0;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< child in the odometry frame
    std::string child;
    double travelled = 0.0;  ///< metres along the odometry since the first sample
  };

  /// A keyframe's odometry pose and the metres the odometry travelled up to it (0 from tf).
  struct KeyframePose {
    Eigen::Isometry3d pose;
    double travelled = 0.0;
  };

  void onOdometry(const nav_msgs::Odometry& msg) {
    OdometrySample s;
    s.stamp = msg.header.stamp.toSec();
    const auto& p = msg.pose.pose;
    s.pose.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
    Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
    if (!(q.norm() > 0.5)) {
      ROS_WARN_THROTTLE(5.0, "pose_graph: odometry at %.3f has no valid orientation: left out",
                        s.stamp);
      return;
    }
    s.pose.linear() = q.normalized().toRotationMatrix();
    s.child = msg.child_frame_id;
    // Out of order (a bag played again): start over.
    if (!odometry_.empty() && s.stamp < odometry_.back().stamp) odometry_.clear();
    if (!odometry_.empty()) {
      s.travelled = odometry_.back().travelled +
                    (s.pose.translation() - odometry_.back().pose.translation()).norm();
    }
    odometry_.push_back(std::move(s));
    while (odometry_.size() > kOdometryKept) odometry_.pop_front();
    flushWaiting();
  }

  /// The odometry pose at @p stamp: interpolated between the samples around it when both are
  /// within the tolerance, else the nearer one within it.
  std::optional<OdometrySample> odometryAt(double stamp) const {
    auto after = std::lower_bound(odometry_.begin(), odometry_.end(), stamp,
                                  [](const OdometrySample& s, double t) { return s.stamp < t; });
    const OdometrySample* next = after != odometry_.end() ? &*after : nullptr;
    const OdometrySample* prev = after != odometry_.begin() ? &*std::prev(after) : nullptr;
    const double tol = odometry_tolerance_;
    const bool next_ok = next != nullptr && next->stamp - stamp <= tol;
    const bool prev_ok = prev != nullptr && stamp - prev->stamp <= tol;
    if (next_ok && prev_ok && next->stamp > prev->stamp) {
      const double a = (stamp - prev->stamp) / (next->stamp - prev->stamp);
      OdometrySample s = *next;
      s.stamp = stamp;
      s.pose.translation() = (1.0 - a) * prev->pose.translation() + a * next->pose.translation();
      s.pose.linear() = Eigen::Quaterniond(prev->pose.linear())
                            .slerp(a, Eigen::Quaterniond(next->pose.linear()))
                            .toRotationMatrix();
      s.travelled = (1.0 - a) * prev->travelled + a * next->travelled;
      return s;
    }
    if (next_ok && (!prev_ok || next->stamp - stamp < stamp - prev->stamp)) return *next;
    if (prev_ok) return *prev;
    return std::nullopt;
  }

  /// The pose of the scan's frame in the odometry frame, or nullopt (warned and counted).
  std::optional<KeyframePose> keyframePose(const std_msgs::Header& header) {
    try {
      if (odometry_topic_.empty()) {
        const geometry_msgs::TransformStamped t = buffer_.lookupTransform(
            odom_frame_, header.frame_id, header.stamp, ros::Duration(tf_timeout_));
        return KeyframePose{ilc::fromTransformMsg(t.transform), 0.0};
      }
      const std::optional<OdometrySample> s = odometryAt(header.stamp.toSec());
      if (!s) {
        throw tf2::LookupException("no " + odometry_topic_ + " message within " +
                                   std::to_string(odometry_tolerance_) + " s");
      }
      if (s->child.empty() || s->child == header.frame_id) {
        return KeyframePose{s->pose, s->travelled};
      }
      // The odometry of the robot's base: the sensor's mounting from tf (static).
      const auto key = std::make_pair(s->child, header.frame_id);
      auto it = extrinsics_.find(key);
      if (it == extrinsics_.end()) {
        const geometry_msgs::TransformStamped t = buffer_.lookupTransform(
            s->child, header.frame_id, ros::Time(0), ros::Duration(tf_timeout_));
        it = extrinsics_.emplace(key, ilc::fromTransformMsg(t.transform)).first;
      }
      return KeyframePose{s->pose * it->second, s->travelled};
    } catch (const tf2::TransformException& e) {
      ++no_pose_;
      ROS_WARN_THROTTLE(5.0,
                        "pose_graph: no pose of '%s' at %.3f (%s); keyframe left out (%zu so far)",
                        header.frame_id.c_str(), header.stamp.toSec(), e.what(), no_pose_);
      return std::nullopt;
    }
  }

  void onClosures(const intensity_loop_closure::LoopClosureArray& msg) {
    if (!odometry_topic_.empty()) {
      // The odometry may lag behind the detector: a scan newer than the newest odometry waits
      // (in order) for the message after it, at most tf_timeout.
      waiting_.push_back({msg, ros::WallTime::now()});
      flushWaiting();
      return;
    }
    handleSafely(msg);
  }

  /// Handles the waiting scans, in order, as far as the odometry has caught up with them or
  /// they have waited tf_timeout.
  void flushWaiting() {
    const ros::WallTime now = ros::WallTime::now();
    while (!waiting_.empty()) {
      const auto& [msg, since] = waiting_.front();
      const bool covered = !odometry_.empty() && msg.header.stamp.toSec() <= odometry_.back().stamp;
      if (!covered && (now - since).toSec() < tf_timeout_) return;
      handleSafely(msg);
      waiting_.pop_front();
    }
  }

  void handleSafely(const intensity_loop_closure::LoopClosureArray& msg) {
    // Bad input is counted and reported; the node keeps what it has and goes on.
    try {
      handle(msg);
    } catch (const std::exception& e) {
      ++failed_;
      ROS_ERROR_THROTTLE(5.0, "pose_graph: scan %lu left out: %s (%zu so far)",
                         static_cast<unsigned long>(msg.query_id), e.what(), failed_);
    }
  }

  void handle(const intensity_loop_closure::LoopClosureArray& msg) {
    if (msg.inserted) {
      const std::optional<KeyframePose> k = keyframePose(msg.header);
      if (k) {
        // The odometry edge's covariance grows with the path the odometry integrated since
        // the previous keyframe, not only with the straight line between the two.
        const double travelled =
            last_travelled_ ? std::max(0.0, k->travelled - *last_travelled_) : 0.0;
        if (graph_.addKeyframe(msg.query_id, msg.header.stamp.toSec(), k->pose, travelled)) {
          last_travelled_ = k->travelled;
        }
      }
    }
    bool added = false;
    for (const auto& c : msg.closures) {
      if (!c.verified) continue;  // without verification the transform is unknown
      Eigen::Matrix<double, 6, 6> cov;
      for (int i = 0; i < 36; ++i) cov(i / 6, i % 6) = c.covariance[static_cast<std::size_t>(i)];
      try {
        added |= graph_.addClosure(c.query_id, c.match_id, ilc::fromTransformMsg(c.transform), cov);
      } catch (const std::invalid_argument& e) {
        ROS_WARN_THROTTLE(5.0, "pose_graph: closure %lu -> %lu rejected: %s",
                          static_cast<unsigned long>(c.query_id),
                          static_cast<unsigned long>(c.match_id), e.what());
      }
    }
    if (added) {
      const ilc::PoseGraphSummary s = graph_.optimise();
      ROS_DEBUG("pose_graph: %zu keyframes, %zu loop edges (%zu down-weighted), %.1f ms",
                graph_.counts().keyframes, s.loop_edges, s.loop_edges_downweighted, s.solve_ms);
    }
    publish(msg.header.stamp, added || path_pub_.getNumSubscribers() > 0 ||
                                  odometry_path_pub_.getNumSubscribers() > 0);
  }

  void publish(const ros::Time& stamp, bool path) {
    if (graph_.counts().keyframes == 0) return;
    if (publish_tf_) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = stamp;
      t.header.frame_id = map_frame_;
      t.child_frame_id = odom_frame_;
      t.transform = ilc::toTransformMsg(graph_.mapToOdom());
      broadcaster_.sendTransform(t);
    }
    if (!path) return;
    path_pub_.publish(toPathMsg(graph_.path(), map_frame_, stamp));
    odometry_path_pub_.publish(toPathMsg(graph_.odometryPath(), odom_frame_, stamp));
  }

  static nav_msgs::Path toPathMsg(const std::vector<std::pair<double, Eigen::Isometry3d>>& poses,
                                  const std::string& frame, const ros::Time& stamp) {
    nav_msgs::Path p;
    p.header.stamp = stamp;
    p.header.frame_id = frame;
    for (const auto& [time, pose] : poses) {
      geometry_msgs::PoseStamped ps;
      ps.header.stamp = ros::Time(time);
      ps.header.frame_id = frame;
      const geometry_msgs::Transform t = ilc::toTransformMsg(pose);
      ps.pose.position.x = t.translation.x;
      ps.pose.position.y = t.translation.y;
      ps.pose.position.z = t.translation.z;
      ps.pose.orientation = t.rotation;
      p.poses.push_back(ps);
    }
    return p;
  }

  ilc::ClosureGraph graph_;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  tf2_ros::TransformBroadcaster broadcaster_;
  ros::Publisher path_pub_;
  ros::Publisher odometry_path_pub_;
  ros::Subscriber sub_;
  ros::Subscriber odometry_sub_;
  ros::WallTimer wait_timer_;
  std::deque<std::pair<intensity_loop_closure::LoopClosureArray, ros::WallTime>> waiting_;
  static constexpr std::size_t kOdometryKept = 20000;  ///< samples (over 3 min at 100 Hz)
  std::deque<OdometrySample> odometry_;
  std::map<std::pair<std::string, std::string>, Eigen::Isometry3d> extrinsics_;
  std::string odometry_topic_;
  double odometry_tolerance_ = 0.1;
  std::optional<double> last_travelled_;
  std::string odom_frame_, map_frame_;
  double tf_timeout_ = 0.2;
  bool publish_tf_ = true;
  std::size_t no_pose_ = 0;
  std::size_t failed_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "pose_graph");
  ros::NodeHandle nh, pnh("~");
  ilc::PoseGraphConfig config;
  ilc::OdometryNoise noise;
  std::string loss = ilc::toString(config.loop_loss);
  pnh.param("loop_loss", loss, loss);
  pnh.param("loss_scale", config.loss_scale, config.loss_scale);
  pnh.param("odometry_noise", noise.translation_std, noise.translation_std);
  pnh.param("odometry_rotation_noise", noise.rotation_std, noise.rotation_std);
  try {
    config.loop_loss = ilc::parseRobustLoss(loss);
    PoseGraphNode node(nh, pnh, config, noise);
    ros::spin();
  } catch (const std::invalid_argument& e) {
    ROS_FATAL("pose_graph: %s", e.what());
    return 1;
  }
  return 0;
}
