#pragma once
// Shared by the bag readers (bag_reader.cpp, bag_poses.cpp): opening a bag for reading with a
// clear error, and the topics of one message type.
#include <set>
#include <stdexcept>
#include <string>

#include <rosbag/bag.h>
#include <rosbag/view.h>

namespace ilc {
namespace rosbag_util {

/// Opens @p path for reading; throws std::runtime_error naming it when rosbag cannot.
inline void openBag(rosbag::Bag& bag, const std::string& path) {
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot open bag '" + path + "': " + e.what());
  }
}

/// The topics of @p bag whose messages are of @p datatype (e.g. "sensor_msgs/PointCloud2").
inline std::set<std::string> topicsOfType(rosbag::Bag& bag, const std::string& datatype) {
  rosbag::View all(bag);
  std::set<std::string> topics;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    if (c->datatype == datatype) topics.insert(c->topic);
  }
  return topics;
}

}  // namespace rosbag_util
}  // namespace ilc
