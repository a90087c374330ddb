// `ilc detect` gives the closures of the nodelet (issue 20): one simulated drive that revisits a
// street (the revisit bags in one bag, poses on /tf) played through `rosbag play` into the
// nodelet with the package's configuration, and read by `ilc detect --tf-frame odom` with the
// same configuration. The same scans become keyframes, and the same closures come out in the
// same order: the same keyframes, inliers and transforms. (The bags' clouds have no motion
// distortion, so whether tf already has the end of a sweep when the nodelet processes it, which
// depends on timing, does not change a point.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "intensity_loop_closure/LoopClosureArray.h"
#include "revisit_bags.h"
#include "rostest_support.h"

namespace ilc {
namespace test {
namespace {

/// The two bags as one, in the order they are played.
void mergeBags(const std::vector<std::string>& inputs, const std::string& output) {
  rosbag::Bag out(output, rosbag::bagmode::Write);
  for (const std::string& path : inputs) {
    rosbag::Bag in(path, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(in)) {
      out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
    }
  }
  out.close();
}

/// What both report of one closure.
struct Closure {
  uint64_t query_id = 0, match_id = 0;
  unsigned inliers = 0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

std::vector<Closure> readCsv(const std::string& path) {
  std::ifstream f(path);
  std::vector<Closure> out;
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    std::vector<double> v;
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() < 17) continue;
    Closure c;
    c.query_id = static_cast<uint64_t>(v[0]);
    c.match_id = static_cast<uint64_t>(v[3]);
    c.inliers = static_cast<unsigned>(v[8]);
    c.t = Eigen::Vector3d(v[10], v[11], v[12]);
    c.q = Eigen::Quaterniond(v[16], v[13], v[14], v[15]);
    out.push_back(c);
  }
  return out;
}

std::vector<double> keyframeStamps(const std::string& tum) {
  std::ifstream f(tum);
  std::vector<double> out;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    out.push_back(std::stod(line));
  }
  return out;
}

TEST(DetectMatchesNodelet, TheSameKeyframesAndClosuresOnOneDrive) {
  const ScopedTempDir tmp("detect_nodelet");
  const RevisitBags bags = writeRevisitBags(tmp.path());
  const std::string drive = tmp.path() + "/drive.bag";
  mergeBags({bags.first.path, bags.second.path}, drive);
  const std::size_t n = bags.first.stamps.size() + bags.second.stamps.size();

  ros::NodeHandle nh;
  Collector<intensity_loop_closure::LoopClosureArray> nodelet(nh, "/loop_closures");
  ASSERT_TRUE(waitForSubscriber("/points", "/lc_manager", 60.0));
  ASSERT_TRUE(spinUntil([&] { return nodelet.subscriber().getNumPublishers() > 0; }, 30.0));
  ASSERT_TRUE(playBag(drive, {bags.topic + ":=/points"}));
  ASSERT_TRUE(spinUntil([&] { return nodelet.size() >= n; }, 120.0)) << nodelet.size();
  const auto r = nodelet.messages();
  ASSERT_EQ(r.size(), n);

  // The same drive offline, with the configuration and exclusion window of the launch file.
  const std::string out = tmp.path() + "/detect";
  std::string log;
  const int status = runCommand(std::string(ILC_BINARY) + " detect " + drive +
                                    " --tf-frame odom --exclusion-window 20 -q --out " + out,
                                &log);
  ASSERT_EQ(status, 0) << log;
  const std::vector<Closure> offline = readCsv(out + "/closures.csv");

  std::vector<double> nodelet_keyframes;
  std::vector<Closure> online;
  for (const auto& m : r) {
    if (m->inserted) nodelet_keyframes.push_back(m->header.stamp.toSec());
    for (const auto& c : m->closures) {
      Closure x;
      x.query_id = c.query_id;
      x.match_id = c.match_id;
      x.inliers = c.inliers;
      x.t = Eigen::Vector3d(c.transform.translation.x, c.transform.translation.y,
                            c.transform.translation.z);
      x.q = Eigen::Quaterniond(c.transform.rotation.w, c.transform.rotation.x,
                               c.transform.rotation.y, c.transform.rotation.z);
      online.push_back(x);
    }
  }
  // Keyframes: the same scans (the nodelet's stamps are the clouds', the offline keyframes' the
  // start of their sweep, which is the cloud's stamp for these clouds).
  const std::vector<double> offline_keyframes = keyframeStamps(out + "/keyframes_tum.txt");
  ASSERT_EQ(offline_keyframes.size(), nodelet_keyframes.size());
  for (std::size_t i = 0; i < offline_keyframes.size(); ++i) {
    EXPECT_NEAR(offline_keyframes[i], nodelet_keyframes[i], 1e-6) << "keyframe " << i;
  }
  // Closures: a test of equality needs some.
  ASSERT_GE(online.size(), 3U);
  ASSERT_EQ(offline.size(), online.size());
  double worst_m = 0.0, worst_deg = 0.0;
  for (std::size_t i = 0; i < online.size(); ++i) {
    EXPECT_EQ(offline[i].query_id, online[i].query_id) << "closure " << i;
    EXPECT_EQ(offline[i].match_id, online[i].match_id) << "closure " << i;
    EXPECT_EQ(offline[i].inliers, online[i].inliers) << "closure " << i;
    worst_m = std::max(worst_m, (offline[i].t - online[i].t).norm());
    worst_deg = std::max(worst_deg, offline[i].q.angularDistance(online[i].q) * 180.0 / M_PI);
  }
  std::printf(
      "ilc detect and the nodelet: %zu keyframes of %zu scans, %zu closures, transforms apart "
      "by at most %.2g m and %.2g deg\n",
      nodelet_keyframes.size(), n, online.size(), worst_m, worst_deg);
  // closures.csv holds 9 significant digits.
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_LT(worst_deg, 1e-5);
}

}  // namespace
}  // namespace test
}  // namespace ilc

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_detect_matches_nodelet");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
