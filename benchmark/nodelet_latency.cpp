// Latency of the loop-closure nodelet: publishes the PointCloud2 messages of bags on `points` at
// a fixed rate (10 Hz, as a LiDAR driver) and measures, per scan, from its publication to the
// LoopClosureArray with the same stamp on `loop_closures`. Prints the median, p95 and maximum;
// scans without a result (dropped by drop_oldest, or rejected) are counted. A figure, not a test.
//
//   nodelet_latency [--rate HZ] [--repeat N] [--load] BAG...
//
// --load runs the nodelet inside this process (nodelet::Loader, name /loop_closure, parameters
// from the parameter server): clouds then reach it without serialisation, as from a driver in
// the same nodelet manager. Without it, a nodelet or node must already be running.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nodelet/loader.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>

#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ros/timing_window.h"

namespace {

using Clock = std::chrono::steady_clock;

std::mutex g_mutex;
std::map<uint64_t, Clock::time_point> g_published;  // stamp (ns) -> publication time
std::vector<double> g_latencies_ms;
std::size_t g_closures = 0;

void onResult(const intensity_loop_closure::LoopClosureArray::ConstPtr& msg) {
  const Clock::time_point now = Clock::now();
  std::lock_guard<std::mutex> lock(g_mutex);
  const auto it = g_published.find(msg->header.stamp.toNSec());
  if (it == g_published.end()) return;
  g_latencies_ms.push_back(std::chrono::duration<double, std::milli>(now - it->second).count());
  g_closures += msg->closures.size();
  g_published.erase(it);
}

int usage() {
  std::fprintf(stderr, "usage: nodelet_latency [--rate HZ] [--repeat N] [--load] BAG...\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "nodelet_latency");
  double rate = 10.0;
  int repeat = 1;
  bool load = false;
  std::vector<std::string> bags;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--rate" && i + 1 < argc) {
      rate = std::atof(argv[++i]);
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else if (a == "--load") {
      load = true;
    } else if (!a.empty() && a[0] != '-') {
      bags.push_back(a);
    } else {
      return usage();
    }
  }
  if (bags.empty() || rate <= 0.0 || repeat < 1) return usage();

  std::vector<sensor_msgs::PointCloud2::Ptr> clouds;
  for (const auto& path : bags) {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
      if (auto c = m.instantiate<sensor_msgs::PointCloud2>()) clouds.push_back(c);
    }
  }
  if (clouds.empty()) {
    std::fprintf(stderr, "nodelet_latency: no PointCloud2 in the bags\n");
    return 1;
  }

  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  std::unique_ptr<nodelet::Loader> loader;
  if (load) {
    loader = std::make_unique<nodelet::Loader>(false);
    if (!loader->load("/loop_closure", "intensity_loop_closure/LoopClosureNodelet", {}, {})) {
      std::fprintf(stderr, "nodelet_latency: the nodelet failed to load\n");
      return 1;
    }
  }
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("points", 10);
  ros::Subscriber sub = nh.subscribe("loop_closures", 100, onResult);
  const auto wait_start = Clock::now();
  while (ros::ok() && (pub.getNumSubscribers() == 0 || sub.getNumPublishers() == 0)) {
    if (Clock::now() - wait_start > std::chrono::seconds(30)) {
      std::fprintf(stderr, "nodelet_latency: no nodelet subscribed to %s\n",
                   pub.getTopic().c_str());
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double span =
      clouds.back()->header.stamp.toSec() - clouds.front()->header.stamp.toSec() + 1.0;
  const auto period = std::chrono::duration<double>(1.0 / rate);
  auto next = Clock::now();
  std::size_t sent = 0;
  for (int k = 0; k < repeat && ros::ok(); ++k) {
    for (const auto& c : clouds) {
      std::this_thread::sleep_until(next);
      next += std::chrono::duration_cast<Clock::duration>(period);
      auto msg = boost::make_shared<sensor_msgs::PointCloud2>(*c);
      msg->header.stamp = ros::Time(c->header.stamp.toSec() + k * span);
      {
        std::lock_guard<std::mutex> lock(g_mutex);
        g_published[msg->header.stamp.toNSec()] = Clock::now();
      }
      pub.publish(msg);
      ++sent;
    }
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));  // the last results

  ilc::TimingWindow w(sent);
  std::size_t closures = 0;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    for (double v : g_latencies_ms) w.add(v);
    closures = g_closures;
  }
  std::printf("scans published: %zu at %.1f Hz (%s)\n", sent, rate,
              load ? "nodelet in this process" : "nodelet in another process");
  std::printf("results: %zu, without a result (dropped or rejected): %zu, loop closures: %zu\n",
              w.size(), sent - w.size(), closures);
  std::printf("publish -> LoopClosureArray latency: median %.1f ms, p95 %.1f ms, max %.1f ms\n",
              w.median(), w.percentile(0.95), w.max());
  intensity_loop_closure::GetStatus status;
  if (ros::service::call("get_status", status)) {
    for (const auto& t : status.response.timings) {
      std::printf("  nodelet %-12s median %7.2f ms  p95 %7.2f ms\n", t.stage.c_str(), t.median_ms,
                  t.p95_ms);
    }
    std::printf("  nodelet skipped %lu, rejected %lu\n",
                static_cast<unsigned long>(status.response.skipped),
                static_cast<unsigned long>(status.response.rejected));
  }
  pub.shutdown();
  sub.shutdown();
  loader.reset();
  return 0;
}
