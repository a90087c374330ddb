#include "intensity_loop_closure/sim/sim_output.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

#include "intensity_loop_closure/common/binary_io.h"

namespace ilc {
namespace {

CloudField field(const char* name, uint32_t offset, FieldType type) {
  CloudField f;
  f.name = name;
  f.offset = offset;
  f.datatype = static_cast<uint8_t>(type);
  f.count = 1;
  return f;
}

template <typename T>
void put(uint8_t* p, std::size_t offset, T value) {
  std::memcpy(p + offset, &value, sizeof(T));
}

std::vector<uint8_t> bytesOf(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}

std::string number(double v, int precision = 9) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

void makeDirs(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError("cannot create folder '" + dir + "': " + ec.message());
}

/// The lines of a text file that hold data, with their line numbers in the file (from 1):
/// blank lines and '#' comments are skipped, a trailing '\r' (CRLF files) is dropped.
std::vector<std::pair<int, std::string>> dataLines(const std::string& path) {
  const std::vector<uint8_t> bytes = readFile(path);
  std::vector<std::pair<int, std::string>> out;
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    out.emplace_back(number, line);
  }
  return out;
}

std::string where(const std::string& path, int line) {
  return "'" + path + "' line " + std::to_string(line);
}

}  // namespace

RawCloud PackedCloud::raw() const {
  RawCloud r;
  r.fields = fields;
  r.height = height;
  r.width = width;
  r.point_step = point_step;
  r.row_step = row_step;
  r.is_bigendian = false;
  r.data = data.data();
  r.data_size = data.size();
  return r;
}

PackedCloud packOusterCloud(const SimScan& scan, const LidarConfig& lidar) {
  PackedCloud c;
  c.fields = {field("x", 0, FieldType::kFloat32),    field("y", 4, FieldType::kFloat32),
              field("z", 8, FieldType::kFloat32),    field("intensity", 16, FieldType::kFloat32),
              field("t", 20, FieldType::kUint32),    field("reflectivity", 24, FieldType::kUint16),
              field("ring", 26, FieldType::kUint16), field("ambient", 28, FieldType::kUint16),
              field("range", 32, FieldType::kUint32)};
  c.height = static_cast<uint32_t>(scan.rows);
  c.width = static_cast<uint32_t>(scan.cols);
  c.point_step = 48;
  c.row_step = c.point_step * c.width;
  c.is_dense = false;
  c.frame_id = lidar.frame_id;
  c.stamp = scan.stamp;
  c.data.assign(static_cast<std::size_t>(c.row_step) * c.height, 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int r = 0; r < scan.rows; ++r) {
    for (int col = 0; col < scan.cols; ++col) {
      const std::size_t i = scan.index(r, col);
      uint8_t* p = c.data.data() + i * 48U;
      const bool ok = scan.valid[i] != 0;
      put<float>(p, 0, ok ? scan.x[i] : nan);
      put<float>(p, 4, ok ? scan.y[i] : nan);
      put<float>(p, 8, ok ? scan.z[i] : nan);
      put<float>(p, 12, 1.0f);  // PCL's PointXYZ padding "w", as ouster_ros writes it
      put<float>(p, 16, ok ? scan.intensity[i] : 0.0f);
      put<uint32_t>(p, 20,
                    static_cast<uint32_t>(std::llround(static_cast<double>(scan.time[i]) * 1e9)));
      put<uint16_t>(p, 24, ok ? scan.reflectivity[i] : uint16_t{0});
      put<uint16_t>(p, 26, static_cast<uint16_t>(r));
      put<uint16_t>(p, 28, scan.ambient[i]);
      put<uint32_t>(
          p, 32,
          ok ? static_cast<uint32_t>(std::llround(static_cast<double>(scan.range[i]) * 1000.0))
             : 0U);
    }
  }
  return c;
}

PackedCloud packVelodyneCloud(const SimScan& scan, const LidarConfig& lidar, bool organised) {
  PackedCloud c;
  c.fields = {field("x", 0, FieldType::kFloat32),    field("y", 4, FieldType::kFloat32),
              field("z", 8, FieldType::kFloat32),    field("intensity", 12, FieldType::kFloat32),
              field("ring", 16, FieldType::kUint16), field("time", 18, FieldType::kFloat32)};
  c.point_step = 22;
  c.frame_id = lidar.frame_id;
  std::vector<int> order = lidar.firing_order;
  if (static_cast<int>(order.size()) != scan.rows) {
    order.clear();
    for (int r = scan.rows - 1; r >= 0; --r) order.push_back(r);
  }
  float t_first = std::numeric_limits<float>::max();
  std::size_t n = 0;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (scan.valid[i] == 0) continue;
    t_first = std::min(t_first, scan.time[i]);
    ++n;
  }
  if (n == 0) t_first = 0.0f;
  c.stamp = scan.stamp + static_cast<double>(t_first);
  c.height = organised ? static_cast<uint32_t>(scan.cols) : 1U;
  c.width = organised ? static_cast<uint32_t>(scan.rows) : static_cast<uint32_t>(n);
  c.is_dense = !organised;
  c.row_step = c.point_step * c.width;
  c.data.resize(static_cast<std::size_t>(c.row_step) * c.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  uint8_t* p = c.data.data();
  for (int col = 0; col < scan.cols; ++col) {
    for (const int r : order) {
      const std::size_t i = scan.index(r, col);
      const bool ok = scan.valid[i] != 0;
      if (!ok && !organised) continue;
      const auto ring = static_cast<uint16_t>(scan.rows - 1 - r);
      // Organised: each firing's row holds its beams at their rings.
      uint8_t* q =
          organised ? c.data.data() + (static_cast<std::size_t>(col) * c.width + ring) * 22U : p;
      put<float>(q, 0, ok ? scan.x[i] : nan);
      put<float>(q, 4, ok ? scan.y[i] : nan);
      put<float>(q, 8, ok ? scan.z[i] : nan);
      put<float>(q, 12, ok ? scan.intensity[i] : nan);
      put<uint16_t>(q, 16, ring);
      put<float>(q, 18, scan.time[i] - t_first);
      p += 22;
    }
  }
  return c;
}

PackedCloud packCloud(const SimScan& scan, const LidarConfig& lidar) {
  return lidar.family == LidarFamily::kOuster ? packOusterCloud(scan, lidar)
                                              : packVelodyneCloud(scan, lidar);
}

std::string formatTumPose(double stamp, const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f", stamp, t.x(), t.y(),
                t.z(), q.x(), q.y(), q.z(), q.w());
  return buf;
}

std::string formatKittiPose(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix4d m = pose.matrix();
  std::string out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%.9e", m(r, c));
      if (!out.empty()) out += ' ';
      out += buf;
    }
  }
  return out;
}

void writeTumPoses(const std::string& path, const std::vector<double>& stamps,
                   const std::vector<Eigen::Isometry3d>& poses) {
  if (stamps.size() != poses.size())
    throw std::invalid_argument("writeTumPoses: stamps and poses differ in number");
  std::string text = "# timestamp tx ty tz qx qy qz qw (sensor frame in the world/odom frame)\n";
  for (std::size_t k = 0; k < poses.size(); ++k) text += formatTumPose(stamps[k], poses[k]) + "\n";
  writeFileAtomic(path, bytesOf(text));
}

void writeKittiPoses(const std::string& path, const std::vector<Eigen::Isometry3d>& poses,
                     bool relative_to_first) {
  std::string text;
  const Eigen::Isometry3d inv0 =
      poses.empty() || !relative_to_first ? Eigen::Isometry3d::Identity() : poses.front().inverse();
  for (const auto& p : poses) text += formatKittiPose(inv0 * p) + "\n";
  writeFileAtomic(path, bytesOf(text));
}

std::vector<std::pair<double, Eigen::Isometry3d>> readTumPoses(const std::string& path) {
  std::vector<std::pair<double, Eigen::Isometry3d>> out;
  for (const auto& [number, line] : dataLines(path)) {
    std::istringstream in(line);
    double v[8];
    for (double& x : v) {
      if (!(in >> x))
        throw FormatError(where(path, number) + ": not 8 numbers (TUM: t x y z qx qy qz qw)");
    }
    std::string extra;
    if (in >> extra) throw FormatError(where(path, number) + ": more than 8 numbers (TUM)");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 0.5))
      throw FormatError(where(path, number) + ": the quaternion is not of unit length");
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.linear() = q.normalized().toRotationMatrix();
    p.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.emplace_back(v[0], p);
  }
  return out;
}

std::vector<Eigen::Isometry3d> readKittiPoses(const std::string& path) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& [number, line] : dataLines(path)) {
    std::istringstream in(line);
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (!(in >> m(r, c)))
          throw FormatError(where(path, number) + ": not 12 numbers (KITTI: a 3x4 matrix)");
      }
    }
    std::string extra;
    if (in >> extra) throw FormatError(where(path, number) + ": more than 12 numbers (KITTI)");
    out.emplace_back(m);
  }
  return out;
}

KittiSequenceWriter::KittiSequenceWriter(const std::string& root, int sequence) : root_(root) {
  char name[16];
  std::snprintf(name, sizeof(name), "%02d", sequence);
  name_ = name;
  sequence_dir_ = root + "/sequences/" + name_;
  makeDirs(sequence_dir_ + "/velodyne");
  makeDirs(root + "/poses");
}

void KittiSequenceWriter::add(const SimScan& scan, const LidarConfig& lidar, double stamp,
                              const Eigen::Isometry3d& pose) {
  const float scale = lidar.intensity.bits == 8 ? 1.0f / 255.0f : 1.0f;
  std::vector<uint8_t> bytes;
  bytes.reserve(scan.validCount() * 16U);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (scan.valid[i] == 0) continue;
    const float v[4] = {scan.x[i], scan.y[i], scan.z[i], scan.intensity[i] * scale};
    const auto* b = reinterpret_cast<const uint8_t*>(v);
    bytes.insert(bytes.end(), b, b + 16);
  }
  char file[32];
  std::snprintf(file, sizeof(file), "/velodyne/%06zu.bin", stamps_.size());
  writeFileAtomic(sequence_dir_ + file, bytes);
  stamps_.push_back(stamp);
  poses_.push_back(pose);
}

void KittiSequenceWriter::finish() {
  std::string times;
  for (const double t : stamps_) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.6e\n", stamps_.empty() ? 0.0 : t - stamps_.front());
    times += buf;
  }
  writeFileAtomic(sequence_dir_ + "/times.txt", bytesOf(times));
  // The poses are of the LiDAR itself: the "camera" of the calibration is the LiDAR frame.
  const std::string p = "1 0 0 0 0 1 0 0 0 0 1 0";
  writeFileAtomic(sequence_dir_ + "/calib.txt", bytesOf("P0: " + p + "\nP1: " + p + "\nP2: " + p +
                                                        "\nP3: " + p + "\nTr: " + p + "\n"));
  writeKittiPoses(sequence_dir_ + "/poses.txt", poses_, true);
  writeKittiPoses(root_ + "/poses/" + name_ + ".txt", poses_, true);
}

std::string ousterMetadataJson(const LidarConfig& lidar) {
  if (lidar.family != LidarFamily::kOuster) return "";
  const int rows = lidar.rows();
  std::string alt, az, shift;
  int max_shift = 0;
  for (const int s : lidar.pixel_shift) max_shift = std::max(max_shift, s);
  for (int r = 0; r < rows; ++r) {
    const int s = lidar.pixel_shift.empty() ? 0 : lidar.pixel_shift[static_cast<std::size_t>(r)];
    alt += (r ? ", " : "") + number(lidar.elevation_deg[static_cast<std::size_t>(r)], 6);
    // Azimuth offsets consistent with the shifts (destaggering undoes them exactly).
    az += (r ? ", " : "") +
          number(360.0 * (static_cast<double>(s) - 0.5 * max_shift) / lidar.columns, 6);
    shift += (r ? ", " : "") + std::to_string(s);
  }
  const std::string mode = std::to_string(lidar.columns) + "x" +
                           std::to_string(static_cast<int>(std::lround(lidar.rate_hz)));
  std::string prod = lidar.name;
  std::transform(prod.begin(), prod.end(), prod.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
  const std::string z_mm = number(lidar.lidar_origin_z * 1000.0, 6);
  return "{\"hostname\": \"simulated\", \"prod_line\": \"" + prod +
         "\", \"prod_sn\": \"0\", \"build_rev\": \"ilc-simulator\", \"lidar_mode\": \"" + mode +
         "\", \"beam_altitude_angles\": [" + alt + "], \"beam_azimuth_angles\": [" + az +
         "], \"lidar_origin_to_beam_origin_mm\": 0.0, \"lidar_to_sensor_transform\": [-1, 0, 0, 0, "
         "0, -1, 0, 0, 0, 0, 1, " +
         z_mm + ", 0, 0, 0, 1], \"data_format\": {\"pixels_per_column\": " + std::to_string(rows) +
         ", \"columns_per_packet\": 16, \"columns_per_frame\": " + std::to_string(lidar.columns) +
         ", \"pixel_shift_by_row\": [" + shift + "], \"column_window\": [0, " +
         std::to_string(lidar.columns - 1) +
         "], \"udp_profile_lidar\": \"RNG19_RFL8_SIG16_NIR16\"}}";
}

}  // namespace ilc
