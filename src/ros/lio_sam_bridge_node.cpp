/// `lio_sam_bridge`: the detector's loop closures for LIO-SAM, LVI-SAM and liorf, which read
/// external loop closures as std_msgs/Float64MultiArray [query_stamp, match_stamp] on
/// `lio_loop/loop_closure_detection` (lio_sam_bridge.h says which closures are sent).
///   in:  loop_closures (intensity_loop_closure/LoopClosureArray)
///   out: lio_loop/loop_closure_detection (std_msgs/Float64MultiArray)
///   params: ~min_time_difference (30 s), ~min_interval (1 s), ~verified_only (true)
#include <cstdio>
#include <stdexcept>

#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ros/lio_sam_bridge.h"

namespace {

class BridgeNode {
 public:
  BridgeNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : bridge_(readConfig(pnh)) {
    pub_ = nh.advertise<std_msgs::Float64MultiArray>("lio_loop/loop_closure_detection", 10);
    sub_ = nh.subscribe("loop_closures", 100, &BridgeNode::onClosures, this);
    const ilc::LioSamBridgeConfig& c = bridge_.config();
    ROS_INFO("lio_sam_bridge: %s -> %s (pairs at least %.1f s apart, at most one per %.1f s%s)",
             sub_.getTopic().c_str(), pub_.getTopic().c_str(), c.min_time_difference,
             c.min_interval, c.verified_only ? ", verified closures only" : "");
  }
  ~BridgeNode() {
    const ilc::LioSamBridgeCounts& n = bridge_.counts();
    std::fprintf(
        stderr,
        "lio_sam_bridge: %lu pairs sent; not sent: %lu too close in time, %lu within "
        "min_interval, %lu unverified, %lu out of order\n",
        static_cast<unsigned long>(n.sent), static_cast<unsigned long>(n.too_close_in_time),
        static_cast<unsigned long>(n.rate_limited), static_cast<unsigned long>(n.unverified),
        static_cast<unsigned long>(n.out_of_order));
  }

 private:
  static ilc::LioSamBridgeConfig readConfig(ros::NodeHandle& pnh) {
    ilc::LioSamBridgeConfig c;
    pnh.param("min_time_difference", c.min_time_difference, c.min_time_difference);
    pnh.param("min_interval", c.min_interval, c.min_interval);
    pnh.param("verified_only", c.verified_only, c.verified_only);
    return c;
  }

  void onClosures(const intensity_loop_closure::LoopClosureArray::ConstPtr& msg) {
    // The best closure of a scan first; at most one pair per scan.
    for (const auto& c : msg->closures) {
      const auto pair = bridge_.offer(c.header.stamp.toSec(), c.match_stamp.toSec(), c.verified);
      if (!pair) continue;
      std_msgs::Float64MultiArray out;
      out.data = {(*pair)[0], (*pair)[1]};
      pub_.publish(out);
      break;
    }
  }

  ilc::LioSamBridge bridge_;
  ros::Publisher pub_;
  ros::Subscriber sub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "lio_sam_bridge");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  try {
    BridgeNode node(nh, pnh);
    ros::spin();
  } catch (const std::invalid_argument& e) {
    ROS_FATAL("lio_sam_bridge: %s", e.what());
    return 1;
  }
  return 0;
}
