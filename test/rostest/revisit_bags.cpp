#include "revisit_bags.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "intensity_loop_closure/ros/bag_writer.h"
#include "intensity_loop_closure/sim/sim_odometry.h"
#include "intensity_loop_closure/sim/sim_output.h"
#include "intensity_loop_closure/sim/sim_sequence.h"

namespace ilc {
namespace test {
namespace {

/// Odometry-only messages for @p odometry[from .. to), evenly in (@p t_from, @p t_to): the
/// drive between the two bags, so that a backend integrates its length.
void writeGap(BagWriter& bag, const std::vector<Eigen::Isometry3d>& odometry, std::size_t from,
              std::size_t to, double t_from, double t_to, const std::string& odom,
              const std::string& child, const Eigen::Isometry3d& sensor_in_child) {
  const Eigen::Matrix<double, 6, 1> variances = Eigen::Matrix<double, 6, 1>::Constant(1e-4);
  for (std::size_t k = from; k < to; ++k) {
    const double a = static_cast<double>(k - from + 1) / static_cast<double>(to - from + 1);
    bag.writeOdometry("/odometry/noisy", t_from + a * (t_to - t_from), odom, child,
                      odometry[k] * sensor_in_child.inverse(), variances);
  }
}

void writePart(SequenceSimulator& seq, std::size_t begin, std::size_t count, double first_stamp,
               const std::string& odom, const Eigen::Isometry3d& origin,
               const std::vector<Eigen::Isometry3d>* odometry, bool organise_cloud,
               const std::string& base_frame, SimulatedBag& out, std::size_t gap_from = 0,
               double gap_start = 0.0) {
  const LidarConfig& lidar = seq.lidar();
  BagWriter bag(out.path);
  // tf's child (and the odometry's): the sensor, or the base it is mounted on.
  const std::string child = base_frame.empty() ? lidar.frame_id : base_frame;
  const Eigen::Isometry3d sensor_in_child =
      base_frame.empty() ? Eigen::Isometry3d::Identity() : mounting();
  if (!base_frame.empty()) {  // first in the bag (static: its stamp does not matter)
    const bool gap = odometry != nullptr && gap_from < begin;
    bag.writeTransform("/tf_static", gap ? gap_start : first_stamp, base_frame, lidar.frame_id,
                       sensor_in_child);
  }
  if (odometry != nullptr && gap_from < begin) {
    writeGap(bag, *odometry, gap_from, begin, gap_start, first_stamp, odom, child, sensor_in_child);
  }
  SimScan scan;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t k = begin + i;
    if (k >= seq.scanCount()) throw std::runtime_error("the simulated drive is too short");
    seq.render(k, scan);
    PackedCloud cloud =
        organise_cloud ? packVelodyneCloud(scan, lidar, true) : packCloud(scan, lidar);
    const Eigen::Isometry3d pose = origin.inverse() * seq.poseAt(cloud.stamp);
    cloud.stamp = first_stamp + 0.1 * static_cast<double>(i);
    bag.writeTransform("/tf", cloud.stamp, odom, child, pose * sensor_in_child.inverse());
    bag.writeCloud(lidar.topic, cloud);
    if (odometry != nullptr) {
      const double var_t = 1e-4, var_r = 3e-6;
      Eigen::Matrix<double, 6, 1> variances;
      variances << var_t, var_t, var_t, var_r, var_r, var_r;
      const Eigen::Isometry3d& odo = (*odometry)[k];
      bag.writeOdometry("/odometry/noisy", cloud.stamp, odom, child,
                        odo * sensor_in_child.inverse(), variances);
      out.odometry.push_back(odo);
    }
    out.stamps.push_back(cloud.stamp);
    out.poses.push_back(pose);
    out.scan_indices.push_back(k);
  }
  bag.close();
}

}  // namespace

RevisitBags writeRevisitBags(const std::string& dir, const RevisitSpec& spec) {
  SequenceConfig config;
  config.lidar = lidarPreset(spec.sensor);
  config.route = namedRoute("short");
  config.simulator.motion_distortion = spec.motion_distortion;
  config.max_scans = spec.second_begin + spec.second_count;
  SequenceSimulator seq(config);
  if (spec.organise_cloud && seq.lidar().family != LidarFamily::kVelodyne) {
    throw std::invalid_argument("organise_cloud is velodyne_pointcloud's layout, not " +
                                spec.sensor + "'s");
  }
  RevisitBags bags;
  bags.topic = seq.lidar().topic;
  bags.frame_id = seq.lidar().frame_id;
  bags.first.path = dir + "/first.bag";
  bags.second.path = dir + "/second.bag";
  const double t0 = config.start_time;
  // odom starts where the drive starts, as an odometry frame does.
  const Eigen::Isometry3d origin = seq.poseAt(seq.scanStamp(spec.first_begin));
  // The odometry of every scan of the drive, from the first bag's first scan on (odom frame).
  std::vector<Eigen::Isometry3d> odometry;
  if (spec.odometry_noise > 0.0) {
    OdometryNoiseConfig on;
    on.translation = spec.odometry_noise;
    on.rotation_deg = 5.0 * spec.odometry_noise;
    on.tilt_deg = spec.odometry_noise;
    NoisyOdometry noisy(on);
    odometry.resize(seq.scanCount(), Eigen::Isometry3d::Identity());
    for (std::size_t k = spec.first_begin; k < seq.scanCount(); ++k) {
      odometry[k] = noisy.next(origin.inverse() * seq.poseAt(seq.scanStamp(k)));
    }
  }
  const std::vector<Eigen::Isometry3d>* odo = odometry.empty() ? nullptr : &odometry;
  writePart(seq, spec.first_begin, spec.first_count, t0, bags.odom_frame, origin, odo,
            spec.organise_cloud, spec.base_frame, bags.first);
  // The second part follows the first 1 s after its last scan.
  const double t1 = t0 + 0.1 * static_cast<double>(spec.first_count) + 1.0;
  // With odometry, the second bag starts with the odometry of the drive in between (in the
  // second between the bags), as a robot's odometry node would have published it.
  writePart(seq, spec.second_begin, spec.second_count, t1, bags.odom_frame, origin, odo,
            spec.organise_cloud, spec.base_frame, bags.second, spec.first_begin + spec.first_count,
            bags.first.stamps.back());
  return bags;
}

Eigen::Isometry3d mounting() {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.translation() = Eigen::Vector3d(0.4, 0.0, 1.6);
  m.linear() = (Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  return m;
}

std::size_t nearestPose(const std::vector<Eigen::Isometry3d>& poses,
                        const Eigen::Vector3d& position) {
  std::size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const double d = (poses[i].translation() - position).norm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

}  // namespace test
}  // namespace ilc
