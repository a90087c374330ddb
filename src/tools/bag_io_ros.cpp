// bag_io.h for the catkin build: rosbag through ros/bag_reader.h and ros/bag_writer.h.
#include "bag_io.h"

#include "intensity_loop_closure/ros/bag_poses.h"
#include "intensity_loop_closure/ros/bag_reader.h"
#include "intensity_loop_closure/ros/bag_writer.h"

namespace ilc {
namespace {

BagScan toScan(BagCloud& cloud) {
  BagScan scan;
  scan.points = std::move(cloud.points);
  scan.stamp = cloud.stamp;
  scan.frame_id = std::move(cloud.frame_id);
  scan.topic = std::move(cloud.topic);
  scan.index = cloud.index;
  return scan;
}

class RosBagTf : public BagTf {
 public:
  explicit RosBagTf(const std::string& bag) : transforms_(bag) {}
  std::optional<Eigen::Isometry3d> lookup(const std::string& fixed, const std::string& frame,
                                          double stamp, std::string* why) override {
    return transforms_.lookup(fixed, frame, stamp, why);
  }

 private:
  BagTransforms transforms_;
};

class RosSimulationBag : public SimulationBag {
 public:
  RosSimulationBag(const std::string& path, const BagWriterOptions& options)
      : writer_(path, options) {}
  void writeCloud(const std::string& topic, const PackedCloud& cloud) override {
    writer_.writeCloud(topic, cloud);
  }
  void writeTransform(const std::string& topic, double stamp, const std::string& parent,
                      const std::string& child, const Eigen::Isometry3d& pose) override {
    writer_.writeTransform(topic, stamp, parent, child, pose);
  }
  void writeOdometry(const std::string& topic, double stamp, const std::string& frame,
                     const std::string& child, const Eigen::Isometry3d& pose,
                     const Eigen::Matrix<double, 6, 1>& variances) override {
    writer_.writeOdometry(topic, stamp, frame, child, pose, variances);
  }
  void writeString(const std::string& topic, double stamp, const std::string& text) override {
    writer_.writeString(topic, stamp, text);
  }
  void close() override { writer_.close(); }

 private:
  BagWriter writer_;
};

}  // namespace

void forEachBagScan(const std::string& bag, const std::string& topic, const DecodeOptions& options,
                    std::size_t first, std::size_t max_count,
                    const std::function<void(BagScan&)>& visit) {
  forEachBagCloud(bag, topic, options, first, max_count, [&](BagCloud& cloud) {
    BagScan scan = toScan(cloud);
    visit(scan);
  });
}

BagScan readBagScan(const std::string& bag, std::size_t index, const std::string& topic,
                    const DecodeOptions& options) {
  BagCloud cloud = readBagCloud(bag, index, topic, options);
  return toScan(cloud);
}

std::size_t countBagScans(const std::string& bag, const std::string& topic) {
  return countBagClouds(bag, topic);
}

std::unique_ptr<BagTf> openBagTf(const std::string& bag) { return std::make_unique<RosBagTf>(bag); }

BagOdometryTrack readBagOdometryTopic(const std::string& bag, const std::string& topic) {
  BagOdometryTrack track;
  const std::vector<BagOdometryPose> poses = readBagOdometry(bag, topic, &track.left_out);
  for (const BagOdometryPose& p : poses) {
    if (track.poses.empty()) {
      track.frame_id = p.frame_id;
      track.child_frame_id = p.child_frame_id;
    } else if (p.frame_id != track.frame_id || p.child_frame_id != track.child_frame_id) {
      throw std::runtime_error("odometry topic '" + topic + "' of '" + bag + "' changes frames (" +
                               track.child_frame_id + " in " + track.frame_id + ", then " +
                               p.child_frame_id + " in " + p.frame_id + " at " +
                               std::to_string(p.stamp) + "): one pose track per topic is needed");
    }
    track.poses.push_back(StampedPose{p.stamp, p.pose});
  }
  return track;
}

std::unique_ptr<SimulationBag> openSimulationBag(const std::string& path,
                                                 const std::string& compression) {
  BagWriterOptions options;
  options.compression = compression;
  return std::make_unique<RosSimulationBag>(path, options);
}

}  // namespace ilc
