#include "intensity_loop_closure/ros/bag_writer.h"

#include <stdexcept>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

namespace ilc {
namespace {

ros::Time rosTime(double stamp) {
  if (!(stamp > 0.0))
    throw std::invalid_argument("bag messages need a positive stamp, not " + std::to_string(stamp));
  ros::Time t;
  t.fromSec(stamp);
  return t;
}

geometry_msgs::Pose poseMsg(const Eigen::Isometry3d& pose) {
  geometry_msgs::Pose p;
  const Eigen::Quaterniond q(pose.linear());
  p.position.x = pose.translation().x();
  p.position.y = pose.translation().y();
  p.position.z = pose.translation().z();
  p.orientation.x = q.x();
  p.orientation.y = q.y();
  p.orientation.z = q.z();
  p.orientation.w = q.w();
  return p;
}

}  // namespace

sensor_msgs::PointCloud2 toPointCloud2(const PackedCloud& cloud) {
  sensor_msgs::PointCloud2 msg;
  msg.header.stamp = rosTime(cloud.stamp);
  msg.header.frame_id = cloud.frame_id;
  msg.height = cloud.height;
  msg.width = cloud.width;
  for (const CloudField& f : cloud.fields) {
    sensor_msgs::PointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = f.datatype;
    pf.count = f.count;
    msg.fields.push_back(pf);
  }
  msg.is_bigendian = false;
  msg.point_step = cloud.point_step;
  msg.row_step = cloud.row_step;
  msg.data = cloud.data;
  msg.is_dense = cloud.is_dense;
  return msg;
}

BagWriter::BagWriter(const std::string& path, const BagWriterOptions& options)
    : bag_(std::make_unique<rosbag::Bag>()) {
  rosbag::compression::CompressionType type = rosbag::compression::Uncompressed;
  if (options.compression == "lz4") {
    type = rosbag::compression::LZ4;
  } else if (options.compression == "bz2") {
    type = rosbag::compression::BZ2;
  } else if (options.compression != "none") {
    throw std::invalid_argument("bag compression '" + options.compression +
                                "' is not one of none, lz4, bz2");
  }
  try {
    bag_->open(path, rosbag::bagmode::Write);
    bag_->setCompression(type);
    bag_->setChunkThreshold(options.chunk_size);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot open bag '" + path + "' for writing: " + e.what());
  }
}

BagWriter::~BagWriter() {
  try {
    close();
  } catch (...) {  // a destructor must not throw; close() explicitly to see errors
  }
}

void BagWriter::close() {
  if (bag_ && bag_->isOpen()) bag_->close();
}

void BagWriter::writeCloud(const std::string& topic, const PackedCloud& cloud) {
  const sensor_msgs::PointCloud2 msg = toPointCloud2(cloud);
  bag_->write(topic, msg.header.stamp, msg);
  ++messages_;
}

void BagWriter::writeTransform(const std::string& topic, double stamp, const std::string& parent,
                               const std::string& child, const Eigen::Isometry3d& pose) {
  tf2_msgs::TFMessage msg;
  geometry_msgs::TransformStamped t;
  t.header.stamp = rosTime(stamp);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  const geometry_msgs::Pose p = poseMsg(pose);
  t.transform.translation.x = p.position.x;
  t.transform.translation.y = p.position.y;
  t.transform.translation.z = p.position.z;
  t.transform.rotation = p.orientation;
  msg.transforms.push_back(t);
  bag_->write(topic, t.header.stamp, msg);
  ++messages_;
}

void BagWriter::writeOdometry(const std::string& topic, double stamp, const std::string& frame,
                              const std::string& child, const Eigen::Isometry3d& pose,
                              const Eigen::Matrix<double, 6, 1>& variances) {
  nav_msgs::Odometry msg;
  msg.header.stamp = rosTime(stamp);
  msg.header.frame_id = frame;
  msg.child_frame_id = child;
  msg.pose.pose = poseMsg(pose);
  for (int k = 0; k < 6; ++k) msg.pose.covariance[static_cast<std::size_t>(k * 7)] = variances[k];
  bag_->write(topic, msg.header.stamp, msg);
  ++messages_;
}

void BagWriter::writeString(const std::string& topic, double stamp, const std::string& text) {
  std_msgs::String msg;
  msg.data = text;
  bag_->write(topic, rosTime(stamp), msg);
  ++messages_;
}

}  // namespace ilc
