#include "intensity_loop_closure/ros/bag_reader.h"

#include <algorithm>
#include <set>
#include <stdexcept>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>

#include "intensity_loop_closure/ros/pointcloud2_conversion.h"
#include "rosbag_util.h"

namespace ilc {
namespace {

using rosbag_util::openBag;

std::vector<std::string> cloudTopics(rosbag::Bag& bag) {
  const std::set<std::string> topics = rosbag_util::topicsOfType(bag, "sensor_msgs/PointCloud2");
  return {topics.begin(), topics.end()};
}

std::string chooseTopic(rosbag::Bag& bag, const std::string& path, const std::string& topic) {
  const std::vector<std::string> topics = cloudTopics(bag);
  if (topics.empty()) throw std::runtime_error("bag '" + path + "' has no sensor_msgs/PointCloud2");
  if (topic.empty()) return topics.front();
  if (std::find(topics.begin(), topics.end(), topic) == topics.end()) {
    std::string known;
    for (const auto& t : topics) known += (known.empty() ? "" : ", ") + t;
    throw std::runtime_error("bag '" + path + "' has no PointCloud2 topic '" + topic +
                             "' (it has: " + known + ")");
  }
  return topic;
}

}  // namespace

std::vector<std::string> pointCloudTopics(const std::string& path) {
  rosbag::Bag bag;
  openBag(bag, path);
  return cloudTopics(bag);
}

std::size_t countBagClouds(const std::string& path, const std::string& topic) {
  rosbag::Bag bag;
  openBag(bag, path);
  const std::string chosen = chooseTopic(bag, path, topic);
  return rosbag::View(bag, rosbag::TopicQuery(chosen)).size();
}

void forEachBagCloud(const std::string& path, const std::string& topic,
                     const DecodeOptions& options, std::size_t first, std::size_t max_count,
                     const std::function<void(BagCloud&)>& visit) {
  rosbag::Bag bag;
  openBag(bag, path);
  const std::string chosen = chooseTopic(bag, path, topic);
  rosbag::View view(bag, rosbag::TopicQuery(chosen));
  std::size_t index = 0;
  std::size_t visited = 0;
  for (const rosbag::MessageInstance& m : view) {
    if (visited >= max_count) break;
    if (index < first) {
      ++index;
      continue;
    }
    const sensor_msgs::PointCloud2::ConstPtr msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) continue;
    BagCloud cloud;
    cloud.points = fromPointCloud2(*msg, options);
    cloud.stamp = msg->header.stamp.toSec();
    cloud.frame_id = msg->header.frame_id;
    cloud.topic = chosen;
    cloud.index = index++;
    ++visited;
    visit(cloud);
  }
}

std::vector<BagCloud> readBagClouds(const std::string& path, const std::string& topic,
                                    std::size_t max_count, const DecodeOptions& options,
                                    std::size_t first) {
  std::vector<BagCloud> clouds;
  forEachBagCloud(path, topic, options, first, max_count,
                  [&](BagCloud& cloud) { clouds.push_back(std::move(cloud)); });
  return clouds;
}

BagCloud readBagCloud(const std::string& path, std::size_t index, const std::string& topic,
                      const DecodeOptions& options) {
  std::vector<BagCloud> clouds = readBagClouds(path, topic, 1, options, index);
  if (clouds.empty()) {
    throw std::out_of_range("bag '" + path + "' has no PointCloud2 message number " +
                            std::to_string(index) + " (counting from 0)");
  }
  return std::move(clouds.front());
}

}  // namespace ilc
