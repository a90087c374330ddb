// The poses a bag carries (ros/bag_poses.h) and `ilc detect`'s use of them: tf looked up through
// a static mounting and a moving base as tf2 interpolates it, nothing outside the transforms'
// span, odometry messages with a bad pose left out and counted, and the scans of a bag whose
// odometry is of base_link (not the sensor) given the sensor's pose through the bag's tf.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ilc_program.h"
#include "intensity_loop_closure/eval/closure_evaluation.h"
#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/ros/bag_poses.h"
#include "intensity_loop_closure/ros/bag_writer.h"
#include "intensity_loop_closure/sim/lidar_model.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "sim_scan.h"

namespace ilc {
namespace {

constexpr double kT0 = 100.0;  // first stamp of the bags, seconds

/// base_link in odom at @p t: 1 m/s along x, turning at 0.2 rad/s, 0.5 m up.
Eigen::Isometry3d basePose(double t) {
  const double s = t - kT0;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(s, 0.1 * s * s, 0.5);
  p.linear() = Eigen::AngleAxisd(0.2 * s, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return p;
}

/// The sensor's mounting: os_sensor in base_link.
Eigen::Isometry3d mounting() {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.translation() = Eigen::Vector3d(0.3, -0.1, 1.2);
  m.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return m;
}

/// tf2's interpolation of one link between its transforms at 10 Hz from kT0.
Eigen::Isometry3d interpolatedBase(double t) {
  const double k = std::floor((t - kT0) * 10.0 + 1e-9);
  const double ta = kT0 + 0.1 * k, tb = ta + 0.1, s = (t - ta) / 0.1;
  const Eigen::Isometry3d a = basePose(ta), b = basePose(tb);
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = (1.0 - s) * a.translation() + s * b.translation();
  p.linear() =
      Eigen::Quaterniond(a.linear()).slerp(s, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return p;
}

double metresApart(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return closurePoseError(a, b).translation_m;
}

double degreesApart(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return closurePoseError(a, b).rotation_deg;
}

class BagPoses : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::freshTempDir("ilc_bag_poses", "bags");
    std::filesystem::create_directories(dir_);
    bag_ = dir_ + "/robot.bag";
    BagWriter w(bag_);
    // The clouds, with /tf of the base at 10 Hz over 3 s, and the mounting on /tf_static written
    // late, as a recorder that subscribed after the start writes a latched message.
    const LidarConfig lidar = lidarPreset("os1-64");
    for (int k = 0; k <= 30; ++k) {
      const double t = kT0 + 0.1 * k;
      w.writeTransform("/tf", t, "odom", "base_link", basePose(t));
      Eigen::Matrix<double, 6, 1> variances = Eigen::Matrix<double, 6, 1>::Constant(1e-4);
      Eigen::Isometry3d odom = basePose(t);
      if (k == 7) odom.translation().x() = std::numeric_limits<double>::quiet_NaN();
      w.writeOdometry("/odom", t, "odom", "base_link", odom, variances);
      if (k == 2) w.writeTransform("/tf_static", t, "base_link", lidar.frame_id, mounting());
      if (k % 5 == 0 && k < 30) {
        PackedCloud cloud =
            packCloud(test::simulatedScan("os1-64", static_cast<std::size_t>(60 + 5 * k)), lidar);
        cloud.stamp = t;
        w.writeCloud("/points", cloud);
        scan_stamps_.push_back(t);
      }
    }
    w.close();
    frame_ = lidar.frame_id;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static inline std::string dir_, bag_, frame_;
  static inline std::vector<double> scan_stamps_;
};

TEST_F(BagPoses, TfChainsTheStaticMountingAndInterpolatesTheBase) {
  BagTransforms tf(bag_);
  // At a transform's stamp, between two, and through the static mounting.
  for (const double t : {kT0 + 0.5, kT0 + 0.55, kT0 + 1.234, kT0 + 2.9}) {
    std::string why;
    const auto base = tf.lookup("odom", "base_link", t, &why);
    ASSERT_TRUE(base) << t << ": " << why;
    EXPECT_LT(metresApart(*base, interpolatedBase(t)), 1e-9) << t;
    EXPECT_LT(degreesApart(*base, interpolatedBase(t)), 1e-7) << t;
    const auto sensor = tf.lookup("odom", frame_, t, &why);
    ASSERT_TRUE(sensor) << t << ": " << why;
    EXPECT_LT(metresApart(*sensor, interpolatedBase(t) * mounting()), 1e-9) << t;
  }
  // Nothing after the last transform (no extrapolation), nor for a frame tf has not seen.
  std::string why;
  EXPECT_FALSE(tf.lookup("odom", "base_link", kT0 + 3.5, &why));
  EXPECT_NE(why.find("extrapolation"), std::string::npos) << why;
  EXPECT_FALSE(tf.lookup("map", "base_link", kT0 + 1.0, &why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(tf.lookup("odom", "base_link", 0.0, &why));
  EXPECT_EQ(tf.transformsRead(), 31U + 1U);
}

TEST_F(BagPoses, TfBeforeTheFirstTransformHasNoPose) {
  BagTransforms tf(bag_);
  std::string why;
  EXPECT_FALSE(tf.lookup("odom", "base_link", kT0 - 0.5, &why));
  EXPECT_FALSE(why.empty());
  // Read forward only as far as asked (1 s ahead): the buffer holds what a live one would.
  EXPECT_LT(tf.transformsRead(), 31U);
  EXPECT_TRUE(tf.lookup("odom", "base_link", kT0 + 2.95, &why)) << why;
}

TEST_F(BagPoses, OdometryMessagesWithABadPoseAreLeftOutAndCounted) {
  std::size_t left_out = 0;
  const std::vector<BagOdometryPose> poses = readBagOdometry(bag_, "/odom", &left_out);
  EXPECT_EQ(poses.size(), 30U);
  EXPECT_EQ(left_out, 1U);
  for (const BagOdometryPose& p : poses) {
    EXPECT_EQ(p.frame_id, "odom");
    EXPECT_EQ(p.child_frame_id, "base_link");
    EXPECT_LT(metresApart(p.pose, basePose(p.stamp)), 1e-9) << p.stamp;
  }
  try {
    readBagOdometry(bag_, "/odometry");
    ADD_FAILURE() << "no error for a missing topic";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("it has: /odom"), std::string::npos) << e.what();
  }
}

TEST_F(BagPoses, DetectGivesTheScansTheSensorsPoseFromBaseOdometryOrTf) {
  // Both sources give each scan (stamped at its first column, a keyframe each) the pose of the
  // sensor: the odometry of base_link times the mounting, and tf's chain.
  for (const std::string source : {"--odometry-topic /odom", "--tf-frame odom"}) {
    const std::string out = dir_ + "/detect_" + std::to_string(source.size());
    const test::CommandResult r = test::runIlc(
        "detect " + bag_ + " " + source + " --stamp-tolerance 0.1 --every-scan -q --out " + out);
    ASSERT_EQ(r.status, 0) << r.out;
    const std::vector<StampedPose> keyframes =
        readGroundTruth(out + "/keyframes_tum.txt", PoseFormat::kTum);
    ASSERT_EQ(keyframes.size(), scan_stamps_.size()) << source;
    for (const StampedPose& k : keyframes) {
      const Eigen::Isometry3d truth = interpolatedBase(k.stamp) * mounting();
      EXPECT_LT(metresApart(k.pose, truth), 1e-5) << source << " at " << k.stamp;
      EXPECT_LT(degreesApart(k.pose, truth), 1e-4) << source << " at " << k.stamp;
    }
    std::ifstream f(out + "/summary.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    EXPECT_EQ(j["poses"]["scans_without_pose"], 0) << source;
    if (source.find("odometry") != std::string::npos) {
      EXPECT_EQ(j["poses"]["odometry_messages_left_out"], 1);
      EXPECT_NE(j["poses"]["source"].get<std::string>().find("by the bag's tf"), std::string::npos)
          << j["poses"];
    }
  }
}

TEST_F(BagPoses, BaseOdometryWithoutTheMountingIsAClearError) {
  // A bag with the base's odometry but no tf between base_link and the sensor.
  const std::string bag = dir_ + "/no_mounting.bag";
  {
    BagWriter w(bag);
    const LidarConfig lidar = lidarPreset("os1-64");
    PackedCloud cloud = packCloud(test::simulatedScan("os1-64", 60), lidar);
    cloud.stamp = kT0;
    w.writeOdometry("/odom", kT0, "odom", "base_link", basePose(kT0),
                    Eigen::Matrix<double, 6, 1>::Constant(1e-4));
    w.writeCloud("/points", cloud);
    w.close();
  }
  const test::CommandResult r =
      test::runIlc("detect " + bag + " --odometry-topic /odom -q --out " + dir_ + "/no_mounting");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("does not relate them"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace ilc
