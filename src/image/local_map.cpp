#include "intensity_loop_closure/image/local_map.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/image/row_filling.h"
#include "intensity_loop_closure/image/spherical_projection.h"

namespace ilc {
namespace {

/// The spherical grid of a rendered panorama (the projection's Eq. 2 path; pixelsOf() places
/// points).
struct Grid {
  int rows, cols;
  float fov_up, rows_per_radian, offset, z0, min_range, max_range;
  explicit Grid(const ProjectionConfig& p)
      : rows(p.height),
        cols(p.width),
        fov_up(static_cast<float>(p.fov_up_deg) * kPi / 180.0f),
        rows_per_radian(static_cast<float>(p.height - 1) /
                        (static_cast<float>(p.fov_up_deg + p.fov_down_deg) * kPi / 180.0f)),
        offset(static_cast<float>(p.azimuth_offset_deg) * kPi / 180.0f),
        z0(static_cast<float>(p.beam_origin_z)),
        min_range(static_cast<float>(p.min_range)),
        max_range(p.max_range > 0.0 ? static_cast<float>(p.max_range)
                                    : std::numeric_limits<float>::infinity()) {}
  std::size_t pixels() const {
    return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  }
};

/// fastAtan2() without branches (selects instead), so that the loop below vectorises; the same
/// polynomial, and 0 for (0, 0).
inline float atan2Selects(float y, float x) {
  const float ax = std::fabs(x);
  const float ay = std::fabs(y);
  const float mx = ax > ay ? ax : ay;
  const float mn = ax > ay ? ay : ax;
  const float a = mn / (mx > 0.0f ? mx : 1.0f);  // a division on every path: no branch
  const float s = a * a;
  float r =
      ((((-0.0117212f * s + 0.05265332f) * s - 0.11643287f) * s + 0.19354346f) * s - 0.33262347f) *
          s * a +
      0.99997726f * a;
  r = ay > ax ? 0.5f * kPi - r : r;
  r = x < 0.0f ? kPi - r : r;
  return y < 0.0f ? -r : r;
}

/// The pixel (or -1) and range of each of @p n points (x, y, z, intensity interleaved) moved by
/// @p t, and the moved coordinates; Grid::pixel()'s rule, in a loop the compiler vectorises
/// (this file is compiled with -fno-math-errno -fno-trapping-math for that: sqrt's arguments are
/// never negative, and nothing here reads floating-point exceptions).
void pixelsOf(const float* __restrict xyzi, std::size_t n, const Eigen::Matrix4f& t, const Grid& g,
              float* __restrict out_xyz, float* __restrict out_range, int* __restrict out_pixel) {
  const float t00 = t(0, 0), t01 = t(0, 1), t02 = t(0, 2), t03 = t(0, 3);
  const float t10 = t(1, 0), t11 = t(1, 1), t12 = t(1, 2), t13 = t(1, 3);
  const float t20 = t(2, 0), t21 = t(2, 1), t22 = t(2, 2), t23 = t(2, 3);
  const float half_width = 0.5f * static_cast<float>(g.cols);
  const float width = static_cast<float>(g.cols);
  const float last_row = static_cast<float>(g.rows) - 0.5f;
  for (std::size_t i = 0; i < n; ++i) {
    const float px = xyzi[4 * i], py = xyzi[4 * i + 1], pz = xyzi[4 * i + 2];
    const float x = t00 * px + t01 * py + t02 * pz + t03;
    const float y = t10 * px + t11 * py + t12 * pz + t13;
    const float z = t20 * px + t21 * py + t22 * pz + t23;
    out_xyz[3 * i] = x;
    out_xyz[3 * i + 1] = y;
    out_xyz[3 * i + 2] = z;
    const float horizontal_sq = x * x + y * y;
    const float range = std::sqrt(horizontal_sq + z * z);
    out_range[i] = range;
    const float v =
        (g.fov_up - atan2Selects(z - g.z0, std::sqrt(horizontal_sq))) * g.rows_per_radian;
    const float u = half_width * (1.0f - (atan2Selects(y, x) + g.offset) / kPi);
    // Bitwise &: no branches. NaN fails every comparison, so a non-finite point has no pixel
    // (and only finite values in range are converted to int). u is within [0, width] but for
    // the azimuth offset; within half a turn of that, one wrap below brings it into the image.
    const bool inside = (range >= g.min_range) & (range <= g.max_range) & (v >= -0.5f) &
                        (v < last_row) & (u > -half_width) & (u < width + half_width);
    // azimuthToColumn(): round half up, modulo the width.
    int col = static_cast<int>((inside ? u : 0.0f) + 0.5f + width) - g.cols;
    col = col >= g.cols ? col - g.cols : col;
    col = col < 0 ? col + g.cols : col;
    const int row = static_cast<int>((inside ? v : 0.0f) + 0.5f);
    out_pixel[i] = inside ? row * g.cols + col : -1;
  }
}

}  // namespace

std::vector<std::string> LocalMapConfig::validate() const {
  std::vector<std::string> p;
  if (scans < 1 || scans > 1000)
    p.push_back(describeProblem("local_map.scans", scans, "1 to 1000"));
  if (!(distance >= 0.0 && distance <= 1000.0))
    p.push_back(describeProblem("local_map.distance", distance, "0 (no limit) to 1000 m"));
  if (!(min_spacing >= 0.0 && min_spacing <= 100.0))
    p.push_back(describeProblem("local_map.min_spacing", min_spacing, "0 to 100 m"));
  if (!(min_rotation_deg >= 0.0 && min_rotation_deg <= 180.0))
    p.push_back(describeProblem("local_map.min_rotation_deg", min_rotation_deg, "0 to 180 deg"));
  if (rows < 2 || rows > 1024) p.push_back(describeProblem("local_map.rows", rows, "2 to 1024"));
  if (!(range_ratio >= 0.0 && range_ratio <= 1.0))
    p.push_back(describeProblem("local_map.range_ratio", range_ratio, "0 to 1"));
  if (fill_gap_rows < 0 || fill_gap_rows > 64)
    p.push_back(describeProblem("local_map.fill_gap_rows", fill_gap_rows, "0 (off) to 64"));
  if (!(max_gap > 0.0 && max_gap <= 3600.0))
    p.push_back(describeProblem("local_map.max_gap", max_gap, "more than 0, at most 3600 s"));
  if (!(max_jump > 0.0 && max_jump <= 1000.0))
    p.push_back(describeProblem("local_map.max_jump", max_jump, "more than 0, at most 1000 m"));
  if (max_points < 1 || max_points > 100000000)
    p.push_back(describeProblem("local_map.max_points", max_points, "1 to 100000000"));
  return p;
}

std::string toString(LocalMapOutcome outcome) {
  switch (outcome) {
    case LocalMapOutcome::kAccumulated:
      return "accumulated";
    case LocalMapOutcome::kRestarted:
      return "restarted";
    case LocalMapOutcome::kNoPose:
      return "no_pose";
  }
  return "unknown";
}

LocalMap::LocalMap(const LocalMapConfig& config, const ProjectionConfig& projection)
    : config_(config), projection_(projection) {
  projection_.mode = ProjectionMode::kSpherical;
  projection_.height = config_.rows;
  std::vector<std::string> problems = config_.validate();
  for (const std::string& p : projection_.validate()) problems.push_back("projection." + p);
  throwIfProblems(problems, "local map");
}

void LocalMap::clear() {
  scans_.clear();
  points_ = 0;
  posed_ = false;
}

LocalMapOutcome LocalMap::add(const PointView& scan, double stamp,
                              const std::optional<Eigen::Isometry3d>& world_T_sensor) {
  Scan s;
  s.stamp = stamp;
  s.pose = world_T_sensor.value_or(Eigen::Isometry3d::Identity());
  // One point per pixel of the rendered grid, as the scan sees it: the nearest, with the mean
  // intensity of its surface (render() applies the same rule across scans). Points outside
  // the grid from here are kept as they are: another pose may see them inside it.
  // The scan's returns (valid, finite intensity), then their pixels in its own frame.
  std::vector<float>& raw = raw_;  // x, y, z, intensity
  raw.clear();
  raw.reserve(4 * scan.size);
  for (std::size_t i = 0; i < scan.size; ++i) {
    if (!scan.isValid(i) || !std::isfinite(scan.intensity[i])) continue;
    raw.insert(raw.end(), {scan.x[i], scan.y[i], scan.z[i], scan.intensity[i]});
  }
  const std::size_t n = raw.size() / 4;
  const Grid grid(projection_);
  const std::size_t pixels = grid.pixels();
  transformed_.resize(3 * n);
  pixel_.resize(n);
  range_.resize(n);
  pixelsOf(raw.data(), n, Eigen::Matrix4f::Identity(), grid, transformed_.data(), range_.data(),
           pixel_.data());
  nearest_.assign(pixels, std::numeric_limits<float>::infinity());
  nearest_point_.assign(pixels, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (pixel_[i] < 0) {
      if (range_[i] >= grid.min_range && range_[i] <= grid.max_range) {
        s.xyzi.insert(s.xyzi.end(), raw.begin() + static_cast<std::ptrdiff_t>(4 * i),
                      raw.begin() + static_cast<std::ptrdiff_t>(4 * i + 4));
      }
      continue;
    }
    const auto p = static_cast<std::size_t>(pixel_[i]);
    if (range_[i] < nearest_[p]) {
      nearest_[p] = range_[i];
      nearest_point_[p] = static_cast<int>(i);
    }
  }
  sum_.assign(pixels, 0.0f);
  count_.assign(pixels, 0);
  const float ratio = 1.0f + static_cast<float>(config_.range_ratio);
  for (std::size_t i = 0; i < n; ++i) {
    if (pixel_[i] < 0) continue;
    const auto p = static_cast<std::size_t>(pixel_[i]);
    if (range_[i] <= nearest_[p] * ratio) {
      sum_[p] += raw[4 * i + 3];
      ++count_[p];
    }
  }
  for (std::size_t p = 0; p < pixels; ++p) {
    const int m = nearest_point_[p];
    if (m < 0) continue;
    const float* q = raw.data() + 4 * static_cast<std::size_t>(m);
    s.xyzi.insert(s.xyzi.end(), {q[0], q[1], q[2], sum_[p] / static_cast<float>(count_[p])});
  }

  LocalMapOutcome outcome = LocalMapOutcome::kAccumulated;
  if (!world_T_sensor) {
    clear();
    outcome = LocalMapOutcome::kNoPose;
  } else if (!scans_.empty()) {
    const Scan& last = scans_.back();
    const double gap = stamp - last.stamp;
    const double jump = (s.pose.translation() - last.pose.translation()).norm();
    if (!posed_ || !(gap >= 0.0 && gap <= config_.max_gap) || !(jump <= config_.max_jump)) {
      clear();
      outcome = LocalMapOutcome::kRestarted;
    } else if (scans_.size() > 1 && jump < config_.min_spacing &&
               Eigen::AngleAxisd(last.pose.linear().transpose() * s.pose.linear()).angle() <
                   config_.min_rotation_deg * M_PI / 180.0) {
      // Standing still: the newest view replaces the previous one, which adds nothing new. The
      // map's first scan stays, so that a sensor that has not moved yet still keeps two.
      points_ -= last.xyzi.size() / 4;
      scans_.pop_back();
    }
  }
  posed_ = world_T_sensor.has_value();
  points_ += s.xyzi.size() / 4;
  scans_.push_back(std::move(s));
  trim();
  return outcome;
}

void LocalMap::trim() {
  const Eigen::Vector3d newest = scans_.back().pose.translation();
  while (scans_.size() > 1 &&
         (scans_.size() > static_cast<std::size_t>(config_.scans) || points_ > config_.max_points ||
          (config_.distance > 0.0 &&
           (scans_.front().pose.translation() - newest).norm() > config_.distance))) {
    points_ -= scans_.front().xyzi.size() / 4;
    scans_.pop_front();
  }
}

double LocalMap::extent() const {
  if (scans_.empty()) return 0.0;
  return (scans_.back().pose.translation() - scans_.front().pose.translation()).norm();
}

PointBuffer LocalMap::cloud() const {
  PointBuffer out;
  out.resize(points_, false, false);
  if (scans_.empty()) return out;
  const Eigen::Isometry3d newest_inv = scans_.back().pose.inverse();
  std::size_t k = 0;
  for (const Scan& s : scans_) {
    const Eigen::Affine3f t((newest_inv * s.pose).matrix().cast<float>());
    for (std::size_t i = 0; i < s.xyzi.size(); i += 4, ++k) {
      const Eigen::Vector3f p = t * Eigen::Vector3f(s.xyzi[i], s.xyzi[i + 1], s.xyzi[i + 2]);
      out.x[k] = p.x();
      out.y[k] = p.y();
      out.z[k] = p.z();
      out.intensity[k] = s.xyzi[i + 3];
      out.valid[k] = 1;
    }
  }
  return out;
}

Panorama LocalMap::render() const {
  Panorama pano;
  render(pano);
  return pano;
}

void LocalMap::render(Panorama& pano) const {
  const int rows = projection_.height;
  const int cols = projection_.width;
  const std::size_t pixels = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  resetPanorama(pano, rows, cols);
  pano.mode = ProjectionMode::kSpherical;
  pano.points_in = points_;
  pixel_.assign(points_, -1);
  range_.resize(points_);
  transformed_.resize(3 * points_);
  nearest_.assign(pixels, std::numeric_limits<float>::infinity());
  nearest_point_.assign(pixels, -1);
  sum_.assign(pixels, 0.0f);
  count_.assign(pixels, 0);

  const Grid grid(projection_);
  // Every point's pixel in the newest scan's frame, and the nearest range of each pixel.
  std::size_t k = 0;
  if (!scans_.empty()) {
    const Eigen::Isometry3d newest_inv = scans_.back().pose.inverse();
    for (const Scan& s : scans_) {
      const std::size_t n = s.xyzi.size() / 4;
      pixelsOf(s.xyzi.data(), n, (newest_inv * s.pose).matrix().cast<float>(), grid,
               transformed_.data() + 3 * k, range_.data() + k, pixel_.data() + k);
      for (const std::size_t end = k + n; k < end; ++k) {
        const int pixel = pixel_[k];
        if (pixel < 0) continue;
        const auto p = static_cast<std::size_t>(pixel);
        if (range_[k] < nearest_[p]) {
          nearest_[p] = range_[k];
          nearest_point_[p] = static_cast<int>(k);
        }
      }
    }
  }
  // The intensity of a pixel: the mean over the points of the nearest surface.
  const float ratio = 1.0f + static_cast<float>(config_.range_ratio);
  k = 0;
  for (const Scan& s : scans_) {
    for (std::size_t i = 0; i < s.xyzi.size(); i += 4, ++k) {
      const int pixel = pixel_[k];
      if (pixel < 0) {
        ++pano.points_rejected;
        continue;
      }
      if (range_[k] <= nearest_[static_cast<std::size_t>(pixel)] * ratio) {
        sum_[static_cast<std::size_t>(pixel)] += s.xyzi[i + 3];
        ++count_[static_cast<std::size_t>(pixel)];
      }
    }
  }
  uint8_t* mask = pano.mask.ptr<uint8_t>();
  float* ranges = pano.range.ptr<float>();
  float* raw = pano.raw_intensity.ptr<float>();
  float* xyz = pano.points.ptr<float>();
  std::size_t measured = 0;
  for (std::size_t p = 0; p < pixels; ++p) {
    const int n = nearest_point_[p];
    if (n < 0) continue;
    ++measured;
    mask[p] = kPixelMeasured;
    ranges[p] = nearest_[p];
    raw[p] = sum_[p] / static_cast<float>(count_[p]);
    for (std::size_t c = 0; c < 3; ++c) {
      xyz[3 * p + c] = transformed_[3 * static_cast<std::size_t>(n) + c];
    }
  }
  pano.points_occluded = points_ - pano.points_rejected - measured;
  pano.pixels_filled +=
      fillColumnGaps(pano, config_.fill_gap_rows, projection_.fill_max_range_ratio);
  finishPanorama(pano, projection_);
}

}  // namespace ilc
