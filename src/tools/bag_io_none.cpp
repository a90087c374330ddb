// bag_io.h for a core-only build (ILC_CORE_ONLY): no rosbag, so every bag function says so.
#include "bag_io.h"

namespace ilc {
namespace {

[[noreturn]] void unavailable(const std::string& what) {
  throw BagUnavailable(what +
                       ": this ilc was built without ROS (ILC_CORE_ONLY), so it reads KITTI "
                       "folders and .bin, .pcd and 'synthetic' scans but no ROS bags; build the "
                       "catkin package (scripts/build.sh) for bags");
}

}  // namespace

void forEachBagScan(const std::string& bag, const std::string&, const DecodeOptions&, std::size_t,
                    std::size_t, const std::function<void(BagScan&)>&) {
  unavailable("cannot read '" + bag + "'");
}

BagScan readBagScan(const std::string& bag, std::size_t, const std::string&, const DecodeOptions&) {
  unavailable("cannot read '" + bag + "'");
}

std::size_t countBagScans(const std::string& bag, const std::string&) {
  unavailable("cannot read '" + bag + "'");
}

std::unique_ptr<BagTf> openBagTf(const std::string& bag) {
  unavailable("cannot read the tf of '" + bag + "'");
}

BagOdometryTrack readBagOdometryTopic(const std::string& bag, const std::string&) {
  unavailable("cannot read the odometry of '" + bag + "'");
}

std::unique_ptr<SimulationBag> openSimulationBag(const std::string& path, const std::string&) {
  unavailable("cannot write '" + path + "' (use --no-bag, with --kitti for scans)");
}

}  // namespace ilc
