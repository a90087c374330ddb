#include "test_data.h"

#include <sys/stat.h>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "intensity_loop_closure/eval/ground_truth.h"
#include "intensity_loop_closure/io/config_yaml.h"
#include "intensity_loop_closure/io/kitti_reader.h"

namespace ilc {
namespace test {
namespace {

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

std::string locate(const char* env_name, const std::string& fallback, const std::string& probe) {
  if (const char* env = std::getenv(env_name)) {
    const std::string dir = env;
    if (!exists(dir + "/" + probe)) {
      throw std::runtime_error(std::string(env_name) + " is set to '" + dir +
                               "' but it does not hold " + probe +
                               ": the shared test data is missing");
    }
    return dir;
  }
  return exists(fallback + "/" + probe) ? fallback : std::string();
}

}  // namespace

std::string sharedDataDir() { return locate("ILC_DATA_DIR", ILC_SHARED_DATA_DEFAULT, "README.md"); }

std::string sharedModelsDir() {
  return locate("ILC_MODELS_DIR", ILC_SHARED_MODELS_DEFAULT, "README.md");
}

std::string sourceDir() { return ILC_SOURCE_DIR; }

PointBuffer loadKittiScan(int frame) {
  const std::string dir = sharedDataDir();
  if (dir.empty()) throw std::runtime_error("shared data not found");
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.bin", frame);
  return readKittiBin(dir + "/kitti00/sequences/00/velodyne/" + name);
}

PointBuffer loadKittiRevisitScan(int frame) {
  const std::string dir = sharedDataDir();
  if (dir.empty()) throw std::runtime_error("shared data not found");
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.bin", frame);
  return readKittiBin(dir + "/kitti00_revisit/" + name);
}

Eigen::Isometry3d poseXYYaw(double x, double y, double yaw_deg) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(x, y, 0.0));
  t.rotate(Eigen::AngleAxisd(yaw_deg * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitZ()));
  return t;
}

PointBuffer seenFrom(const PointBuffer& scan, const Eigen::Isometry3d& pose) {
  PointBuffer out = scan;
  const Eigen::Isometry3d inv = pose.inverse();
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector3d p = inv * Eigen::Vector3d(scan.x[i], scan.y[i], scan.z[i]);
    out.x[i] = static_cast<float>(p.x());
    out.y[i] = static_cast<float>(p.y());
    out.z[i] = static_cast<float>(p.z());
  }
  return out;
}

Eigen::Isometry3d kittiLidarPose(std::size_t frame) {
  const std::string data = sharedDataDir();
  if (data.empty()) throw std::runtime_error("shared data not found");
  const std::string dir = data + "/kitti00";
  const std::vector<StampedPose> gt =
      readGroundTruth(dir + "/poses/00.txt", PoseFormat::kKitti, dir + "/sequences/00/times.txt");
  const Eigen::Isometry3d tr = readKittiCalibTr(dir + "/sequences/00/calib.txt");
  return kittiCameraToLidarPoses({gt.at(frame).pose}, tr).front();
}

ProjectionConfig sensorPreset(const std::string& name) { return loadSensorPreset(name).projection; }

}  // namespace test
}  // namespace ilc
