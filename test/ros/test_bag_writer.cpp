// Simulated clouds as the real drivers publish them: through the package's own PointCloud2 path
// into panoramas of the right size, the same field layout as the real shared bags, a written
// bag read back with rosbag, and the beam tables against the real sensors' data.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>
#include <nlohmann/json.hpp>

#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/ros/bag_reader.h"
#include "intensity_loop_closure/ros/bag_writer.h"
#include "intensity_loop_closure/ros/pointcloud2_conversion.h"
#include "intensity_loop_closure/sim/sim_sequence.h"
#include "sim_scan.h"
#include "test_data.h"

namespace ilc {
namespace {

PackedCloud simulatedCloud(const std::string& sensor, std::size_t index = 60) {
  return packCloud(test::simulatedScan(sensor, index), lidarPreset(sensor));
}

sensor_msgs::PointCloud2 firstCloud(const std::string& bag_path, const std::string& topic) {
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (msg) return *msg;
  }
  throw std::runtime_error("no cloud on " + topic + " in " + bag_path);
}

TEST(SimulatedClouds, ConvertThroughFromPointCloud2IntoPanoramas) {
  const struct {
    const char* sensor;
    const char* preset;
    int rows;
    ProjectionMode mode;
  } cases[] = {{"os1-64", "os1_64", 64, ProjectionMode::kOrganised},
               {"os2-128", "os2_128", 128, ProjectionMode::kOrganised},
               {"os0-128", "os0_128", 128, ProjectionMode::kOrganised},
               {"hdl64e", "hdl64e", 64, ProjectionMode::kRing},
               {"vlp16", "vlp16", 16, ProjectionMode::kRing}};
  for (const auto& c : cases) {
    const sensor_msgs::PointCloud2 msg = toPointCloud2(simulatedCloud(c.sensor));
    DecodeStats stats;
    const PointBuffer b = fromPointCloud2(msg, DecodeOptions{}, &stats);
    EXPECT_EQ(stats.has_ring, true) << c.sensor;
    const Panorama p = PanoramaBuilder(test::sensorPreset(c.preset)).build(b.view());
    EXPECT_EQ(p.mode, c.mode) << c.sensor;
    EXPECT_EQ(p.rows(), c.rows) << c.sensor;
    EXPECT_EQ(p.cols(), 1024) << c.sensor;
    // Measured 0.73..0.95 at this place of the default route.
    EXPECT_GT(p.validFraction(), 0.6) << c.sensor;
  }
}

TEST(SimulatedClouds, HaveTheFieldLayoutOfTheRealBags) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const struct {
    const char* bag;
    const char* topic;
    const char* sensor;
  } cases[] = {{"/ouster/os2_128_street.bag", "/os_cloud_node/points", "os2-128"},
               {"/velodyne/vlp16.bag", "/velodyne_points", "vlp16"}};
  for (const auto& c : cases) {
    const sensor_msgs::PointCloud2 real = firstCloud(data + c.bag, c.topic);
    const sensor_msgs::PointCloud2 sim = toPointCloud2(simulatedCloud(c.sensor));
    ASSERT_EQ(sim.fields.size(), real.fields.size()) << c.sensor;
    for (std::size_t k = 0; k < real.fields.size(); ++k) {
      EXPECT_EQ(sim.fields[k].name, real.fields[k].name);
      EXPECT_EQ(sim.fields[k].offset, real.fields[k].offset);
      EXPECT_EQ(sim.fields[k].datatype, real.fields[k].datatype);
      EXPECT_EQ(sim.fields[k].count, real.fields[k].count);
    }
    EXPECT_EQ(sim.point_step, real.point_step);
    EXPECT_EQ(sim.height, real.height);
    EXPECT_EQ(sim.is_dense, real.is_dense);
    EXPECT_EQ(sim.header.frame_id, real.header.frame_id);
    EXPECT_EQ(sim.is_bigendian, real.is_bigendian);
    if (real.height > 1) {
      EXPECT_EQ(sim.width, real.width);
      EXPECT_EQ(sim.row_step, real.row_step);
    }
  }
}

TEST(SimulatedClouds, Vlp16TableMatchesTheRealSensorsElevations) {
  ILC_SHARED_DATA_OR_SKIP(data);
  const BagCloud real = readBagCloud(data + "/velodyne/vlp16.bag", 0);
  const LidarConfig l = lidarPreset("vlp16");
  ASSERT_FALSE(real.points.ring.empty());
  double worst = 0.0;
  for (std::size_t i = 0; i < real.points.size(); ++i) {
    const double x = real.points.x[i], y = real.points.y[i], z = real.points.z[i];
    const double el = std::asin(z / std::sqrt(x * x + y * y + z * z)) * 180.0 / M_PI;
    const double table = l.elevation_deg[static_cast<std::size_t>(15 - real.points.ring[i])];
    worst = std::max(worst, std::fabs(el - table));
  }
  // The README: every point of the real cloud fits its ring's table entry to < 1e-4 degrees.
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(real.points.size(), 10000U);
}

TEST(SimulatedClouds, Os2TableIsCloseToTheRealUnitsCalibration) {
  ILC_SHARED_DATA_OR_SKIP(data);
  rosbag::Bag bag(data + "/ouster/os2_128_street.bag", rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery("/os_node/metadata"));
  ASSERT_GT(view.size(), 0U);
  const auto text = view.begin()->instantiate<std_msgs::String>();
  const nlohmann::json meta = nlohmann::json::parse(text->data);
  const std::vector<double> real = meta["beam_altitude_angles"].get<std::vector<double>>();
  const LidarConfig l = lidarPreset("os2-128");
  ASSERT_EQ(real.size(), l.elevation_deg.size());
  double worst = 0.0;
  for (std::size_t r = 0; r < real.size(); ++r)
    worst = std::max(worst, std::fabs(real[r] - l.elevation_deg[r]));
  // The nominal uniform table vs this unit's calibration (10.76 .. -11.09 degrees): measured
  // 0.49 degrees at the top row, less elsewhere.
  EXPECT_LT(worst, 0.55);
}

TEST(BagWriter, WritesASequenceThatRosbagReadsBack) {
  const std::string dir = ::testing::TempDir() + "/ilc_bag_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/sim.bag";
  SequenceConfig c;
  c.max_scans = 4;
  SequenceSimulator seq(c);
  {
    BagWriter bag(path);
    bag.writeString("/os_node/metadata", seq.scanStamp(0), ousterMetadataJson(seq.lidar()));
    SimScan s;
    for (std::size_t k = 0; k < seq.scanCount(); ++k) {
      seq.render(k, s);
      const PackedCloud cloud = packCloud(s, seq.lidar());
      bag.writeTransform("/tf", cloud.stamp, "odom", "os_sensor", seq.poseAt(cloud.stamp));
      bag.writeCloud(seq.lidar().topic, cloud);
      Eigen::Matrix<double, 6, 1> var = Eigen::Matrix<double, 6, 1>::Constant(1e-4);
      bag.writeOdometry("/odometry/noisy", cloud.stamp, "odom", "os_sensor",
                        seq.poseAt(cloud.stamp), var);
    }
    EXPECT_EQ(bag.messageCount(), 1U + 3U * 4U);
    bag.close();
  }
  EXPECT_EQ(pointCloudTopics(path), std::vector<std::string>{"/os_cloud_node/points"});
  const std::vector<BagCloud> clouds = readBagClouds(path);
  ASSERT_EQ(clouds.size(), 4U);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(clouds[k].stamp, seq.scanStamp(k), 1e-6);
    EXPECT_EQ(clouds[k].frame_id, "os_sensor");
    EXPECT_EQ(clouds[k].points.height, 64U);
  }
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  int tf = 0, odom = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (const auto t = m.instantiate<tf2_msgs::TFMessage>()) {
      ASSERT_EQ(t->transforms.size(), 1U);
      EXPECT_EQ(t->transforms[0].header.frame_id, "odom");
      EXPECT_EQ(t->transforms[0].child_frame_id, "os_sensor");
      const Eigen::Vector3d p = seq.poseAt(t->transforms[0].header.stamp.toSec()).translation();
      EXPECT_NEAR(t->transforms[0].transform.translation.x, p.x(), 1e-6);
      EXPECT_NEAR(t->transforms[0].transform.translation.z, p.z(), 1e-6);
      ++tf;
    }
    if (const auto o = m.instantiate<nav_msgs::Odometry>()) {
      EXPECT_EQ(o->header.frame_id, "odom");
      EXPECT_EQ(o->child_frame_id, "os_sensor");
      EXPECT_EQ(o->pose.covariance[0], 1e-4);
      ++odom;
    }
  }
  EXPECT_EQ(tf, 4);
  EXPECT_EQ(odom, 4);
  bag.close();
  std::filesystem::remove_all(dir);
  EXPECT_THROW(BagWriter(dir + "/x.bag", BagWriterOptions{"zip", 1U << 20}), std::invalid_argument);
}

}  // namespace
}  // namespace ilc
