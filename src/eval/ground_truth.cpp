#include "intensity_loop_closure/eval/ground_truth.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/SVD>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/common/enum_names.h"
#include "intensity_loop_closure/sim/sim_output.h"

namespace ilc {
namespace {

constexpr EnumName<PoseFormat> kPoseFormatNames[] = {
    {"tum", PoseFormat::kTum},
    {"kitti", PoseFormat::kKitti},
    {"newer-college", PoseFormat::kNewerCollege},
};

/// A pose within this of a stamp is the stamp's own pose (TUM files print microseconds).
constexpr double kExactSeconds = 1e-6;

struct Line {
  int number = 0;  ///< in the file, from 1
  std::string text;
};

/// Every line with its number; a trailing '\r' (CRLF files) is dropped.
std::vector<Line> readLines(const std::string& path) {
  const std::vector<uint8_t> bytes = readFile(path);
  std::vector<Line> out;
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  std::string text;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    out.push_back({number, text});
  }
  return out;
}

bool blank(const std::string& text) { return text.find_first_not_of(" \t") == std::string::npos; }

std::string where(const std::string& path, int line) {
  return "'" + path + "' line " + std::to_string(line);
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

/// A whole field as a finite number, or nullopt.
std::optional<double> toNumber(const std::string& field) {
  const std::string t = trim(field);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<long long> toInteger(const std::string& field) {
  const std::string t = trim(field);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(t.c_str(), &end, 10);
  if (end != t.c_str() + t.size() || errno == ERANGE) return std::nullopt;
  return v;
}

std::vector<std::string> splitCommas(const std::string& text) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(text);
  while (std::getline(in, field, ',')) out.push_back(field);
  if (!text.empty() && text.back() == ',') out.emplace_back();
  return out;
}

Eigen::Isometry3d makePose(const std::string& where_text, double x, double y, double z, double qx,
                           double qy, double qz, double qw) {
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  // Files print quaternions to a few digits; anything far from unit length is not a rotation.
  if (!(std::abs(q.norm() - 1.0) < 1e-2))
    throw FormatError(where_text + ": the quaternion (" + std::to_string(qx) + ", " +
                      std::to_string(qy) + ", " + std::to_string(qz) + ", " + std::to_string(qw) +
                      ") is not of unit length");
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = q.normalized().toRotationMatrix();
  p.translation() = Eigen::Vector3d(x, y, z);
  return p;
}

}  // namespace

PoseFormat parsePoseFormat(const std::string& text) {
  return parseEnum(text, "ground-truth format", kPoseFormatNames);
}

std::string toString(PoseFormat format) { return enumName(format, kPoseFormatNames); }

std::vector<StampedPose> readNewerCollegePoses(const std::string& path) {
  std::vector<StampedPose> out;
  bool first = true;
  for (const Line& line : readLines(path)) {
    if (blank(line.text)) continue;
    const std::vector<std::string> fields = splitCommas(line.text);
    const std::string head = trim(fields.front());
    if (!head.empty() && head[0] == '#') continue;  // a comment, or the header "#sec,nsec,..."
    // The header without '#': a first line whose first field is not a number.
    const bool header = first && !toNumber(head);
    first = false;
    if (header) continue;
    const std::string at = where(path, line.number);
    if (fields.size() != 9)
      throw FormatError(at + ": " + std::to_string(fields.size()) +
                        " fields, expected 9 (sec,nsec,x,y,z,qx,qy,qz,qw)");
    const std::optional<long long> sec = toInteger(fields[0]);
    const std::optional<long long> nsec = toInteger(fields[1]);
    if (!sec || *sec < 0)
      throw FormatError(at + ": sec '" + trim(fields[0]) + "' is not an integer >= 0");
    if (!nsec || *nsec < 0 || *nsec > 999999999)
      throw FormatError(at + ": nsec '" + trim(fields[1]) + "' is not an integer in 0..999999999");
    double v[7];
    static const char* const kNames[] = {"x", "y", "z", "qx", "qy", "qz", "qw"};
    for (std::size_t k = 0; k < 7; ++k) {
      const std::optional<double> n = toNumber(fields[k + 2]);
      if (!n)
        throw FormatError(at + ": " + kNames[k] + " '" + trim(fields[k + 2]) + "' is not a number");
      v[k] = *n;
    }
    StampedPose p;
    p.stamp = static_cast<double>(*sec) + static_cast<double>(*nsec) * 1e-9;
    p.pose = makePose(at, v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
    out.push_back(p);
  }
  return out;
}

std::vector<double> readKittiTimes(const std::string& path) {
  std::vector<double> out;
  for (const Line& line : readLines(path)) {
    if (blank(line.text)) continue;
    const std::optional<double> t = toNumber(line.text);
    if (!t)
      throw FormatError(where(path, line.number) + ": '" + trim(line.text) +
                        "' is not a time in seconds");
    out.push_back(*t);
  }
  return out;
}

Eigen::Isometry3d readKittiCalibTr(const std::string& path) {
  for (const Line& line : readLines(path)) {
    const std::string text = trim(line.text);
    if (text.rfind("Tr:", 0) != 0) continue;
    std::istringstream in(text.substr(3));
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (!(in >> m(r, c)))
          throw FormatError(where(path, line.number) + ": Tr is not 12 numbers");
      }
    }
    std::string extra;
    if (in >> extra) throw FormatError(where(path, line.number) + ": Tr has more than 12 numbers");
    const Eigen::Matrix3d rotation = m.topLeftCorner<3, 3>();
    if (!((rotation * rotation.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-3))
      throw FormatError(where(path, line.number) + ": Tr's rotation is not orthonormal");
    // KITTI prints Tr to 13 digits but its rotation is orthonormal only to about 1e-7; the
    // nearest rotation (SVD) keeps the inverse exact, which Isometry3d::inverse() assumes.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Isometry3d tr = Eigen::Isometry3d::Identity();
    tr.linear() = svd.matrixU() * svd.matrixV().transpose();
    tr.translation() = m.block<3, 1>(0, 3);
    return tr;
  }
  throw FormatError("'" + path + "': no 'Tr:' line (the Velodyne-to-camera calibration)");
}

std::vector<Eigen::Isometry3d> kittiCameraToLidarPoses(const std::vector<Eigen::Isometry3d>& poses,
                                                       const Eigen::Isometry3d& tr) {
  std::vector<Eigen::Isometry3d> out;
  out.reserve(poses.size());
  const Eigen::Isometry3d tr_inv = tr.inverse();
  for (const auto& p : poses) out.push_back(tr_inv * p * tr);
  return out;
}

std::vector<StampedPose> readGroundTruth(const std::string& path, PoseFormat format,
                                         const std::string& times_path) {
  std::vector<StampedPose> out;
  switch (format) {
    case PoseFormat::kTum:
      for (const auto& [stamp, pose] : readTumPoses(path)) out.push_back({stamp, pose});
      break;
    case PoseFormat::kKitti: {
      if (times_path.empty())
        throw std::invalid_argument("KITTI ground truth '" + path +
                                    "' needs a times file (one stamp per pose)");
      const std::vector<Eigen::Isometry3d> poses = readKittiPoses(path);
      const std::vector<double> times = readKittiTimes(times_path);
      if (poses.size() != times.size())
        throw FormatError("'" + path + "' has " + std::to_string(poses.size()) + " poses but '" +
                          times_path + "' has " + std::to_string(times.size()) + " times");
      for (std::size_t k = 0; k < poses.size(); ++k) out.push_back({times[k], poses[k]});
      break;
    }
    case PoseFormat::kNewerCollege:
      out = readNewerCollegePoses(path);
      break;
  }
  return out;
}

namespace {

void checkTolerance(double tolerance) {
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance))
    throw std::invalid_argument("stamp tolerance = " + std::to_string(tolerance) +
                                " is not allowed (seconds, finite and >= 0)");
}

}  // namespace

std::optional<Eigen::Isometry3d> associatePose(const std::vector<StampedPose>& sorted, double t,
                                               double tolerance, PoseAssociation& counts) {
  checkTolerance(tolerance);
  // First pose at or after t, and the one before it.
  const auto after =
      std::lower_bound(sorted.begin(), sorted.end(), t,
                       [](const StampedPose& p, double stamp) { return p.stamp < stamp; });
  const StampedPose* b = after != sorted.end() ? &*after : nullptr;
  const StampedPose* a = after != sorted.begin() ? &*(after - 1) : nullptr;
  const double da = a ? t - a->stamp : std::numeric_limits<double>::infinity();
  const double db = b ? b->stamp - t : std::numeric_limits<double>::infinity();
  std::optional<Eigen::Isometry3d> pose;
  double offset = 0.0;
  if (std::min(da, db) <= kExactSeconds) {
    pose = da <= db ? a->pose : b->pose;
    offset = std::min(da, db);
    ++counts.exact;
  } else if (da <= tolerance && db <= tolerance) {
    const double s = da / (da + db);
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = (1.0 - s) * a->pose.translation() + s * b->pose.translation();
    const Eigen::Quaterniond qa(a->pose.linear()), qb(b->pose.linear());
    p.linear() = qa.slerp(s, qb).toRotationMatrix();
    pose = p;
    offset = std::max(da, db);
    ++counts.interpolated;
  } else if (std::min(da, db) <= tolerance) {
    pose = da <= db ? a->pose : b->pose;
    offset = std::min(da, db);
    ++counts.nearest;
  } else {
    ++counts.missing;
  }
  if (pose) counts.max_offset = std::max(counts.max_offset, offset);
  return pose;
}

std::vector<StampedPose> sortedByStamp(std::vector<StampedPose> poses) {
  const auto earlier = [](const StampedPose& a, const StampedPose& b) { return a.stamp < b.stamp; };
  if (!std::is_sorted(poses.begin(), poses.end(), earlier))
    std::stable_sort(poses.begin(), poses.end(), earlier);
  return poses;
}

PoseAssociation associatePoses(const std::vector<double>& stamps,
                               std::vector<StampedPose> trajectory, double tolerance) {
  checkTolerance(tolerance);
  trajectory = sortedByStamp(std::move(trajectory));
  PoseAssociation out;
  out.poses.reserve(stamps.size());
  for (const double t : stamps) out.poses.push_back(associatePose(trajectory, t, tolerance, out));
  return out;
}

namespace {

/// The pose at @p t: at a stamp of the track, or interpolated between two that bracket it within
/// @p tolerance (associatePose's rule without its "nearest" case).
std::optional<Eigen::Isometry3d> bracketedPose(const std::vector<StampedPose>& sorted, double t,
                                               double tolerance) {
  PoseAssociation counts;
  const std::optional<Eigen::Isometry3d> pose = associatePose(sorted, t, tolerance, counts);
  return counts.nearest > 0 ? std::nullopt : pose;
}

}  // namespace

std::optional<SweepMotion> sweepMotion(const std::vector<StampedPose>& sorted, double t,
                                       double period, double tolerance) {
  checkTolerance(tolerance);
  if (!(period > 0.0)) throw std::invalid_argument("sweepMotion needs a period > 0");
  for (const double a : {t, t - period}) {
    const auto pa = bracketedPose(sorted, a, tolerance);
    if (!pa) continue;
    if (const auto pb = bracketedPose(sorted, a + period, tolerance)) {
      return SweepMotion::between(*pa, a, *pb, a + period);
    }
  }
  return std::nullopt;
}

}  // namespace ilc
