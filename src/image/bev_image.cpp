#include "intensity_loop_closure/image/bev_image.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "intensity_loop_closure/common/config_problems.h"

namespace ilc {
namespace {

/// The image side in pixels for a configuration.
int sideOf(const BevConfig& c) {
  return static_cast<int>(std::lround(2.0 * c.range / c.cell_size));
}

}  // namespace

std::vector<std::string> BevConfig::validate() const {
  std::vector<std::string> problems;
  const auto bad = [&](const char* key, double value, const char* allowed) {
    std::ostringstream s;
    s << "bev." << key << " = " << value << " (allowed: " << allowed << ")";
    problems.push_back(s.str());
  };
  if (!(cell_size >= 0.05 && cell_size <= 5.0)) bad("cell_size", cell_size, "0.05 to 5 m");
  if (!(range >= 5.0 && range <= 200.0)) bad("range", range, "5 to 200 m");
  if (problems.empty() && sideOf(*this) > 4000) {
    bad("range", range, "at most 2000 cells of cell_size on each side");
  }
  if (!(min_height >= -5.0 && min_height < max_height)) {
    bad("min_height", min_height, "-5 m up to max_height");
  }
  if (!(max_height <= 50.0)) bad("max_height", max_height, "up to 50 m");
  if (max_features < 10 || max_features > 10000) bad("max_features", max_features, "10 to 10000");
  if (fast_threshold < 1 || fast_threshold > 254) bad("fast_threshold", fast_threshold, "1 to 254");
  if (levels < 1 || levels > 8) bad("levels", levels, "1 to 8");
  if (top_k < 0 || top_k > 100) bad("top_k", top_k, "0 to 100");
  if (!(inlier_distance > 0.0 && inlier_distance <= 10.0)) {
    bad("inlier_distance", inlier_distance, "above 0, up to 10 m");
  }
  if (min_inliers < 3) bad("min_inliers", min_inliers, "3 or more");
  if (!(ground_range > 0.0 && ground_range <= range * std::sqrt(2.0))) {
    bad("ground_range", ground_range, "above 0, up to the image's corner");
  }
  if (min_accept_inliers < 0) bad("min_accept_inliers", min_accept_inliers, "0 (off) or more");
  if (!(min_spread >= 0.0)) bad("min_spread", min_spread, "0 or more metres");
  if (!(guided_radius > 0.0 && guided_radius <= 10.0)) {
    bad("guided_radius", guided_radius, "above 0, up to 10 m");
  }
  const auto floor_ok = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (!floor_ok(planar_translation_sd))
    bad("planar_translation_sd", planar_translation_sd, "0 or more metres");
  if (!floor_ok(planar_rotation_sd))
    bad("planar_rotation_sd", planar_rotation_sd, "0 or more degrees");
  if (!floor_ok(planar_translation_sd_per_m)) {
    bad("planar_translation_sd_per_m", planar_translation_sd_per_m, "0 or more metres per metre");
  }
  if (!floor_ok(planar_rotation_sd_per_m)) {
    bad("planar_rotation_sd_per_m", planar_rotation_sd_per_m, "0 or more degrees per metre");
  }
  return problems;
}

std::string BevConfig::toString() const {
  std::ostringstream s;
  s << "cell_size " << formatDouble(cell_size) << ", range " << formatDouble(range) << ", heights "
    << formatDouble(min_height) << ".." << formatDouble(max_height);
  if (ground_intensity) s << ", ground intensity within " << formatDouble(ground_range);
  s << ", orb " << max_features << " / fast " << fast_threshold << " / levels " << levels;
  return s.str();
}

cv::Point2f BevImage::toMetric(float col, float row) const {
  const auto r = static_cast<float>(range);
  const auto c = static_cast<float>(cell_size);
  return {r - (row + 0.5f) * c, r - (col + 0.5f) * c};
}

cv::Point2f BevImage::toPixel(float x, float y) const {
  const auto r = static_cast<float>(range);
  const auto c = static_cast<float>(cell_size);
  return {(r - y) / c - 0.5f, (r - x) / c - 0.5f};
}

BevImage buildBevImage(const std::vector<cv::Point3f>& points, const BevConfig& config,
                       const std::vector<uint8_t>& intensities) {
  throwIfProblems(config.validate(), "bird's-eye view");
  if (!intensities.empty() && intensities.size() != points.size()) {
    throw std::invalid_argument("bird's-eye view: " + std::to_string(intensities.size()) +
                                " intensities for " + std::to_string(points.size()) + " points");
  }
  BevImage bev;
  bev.cell_size = config.cell_size;
  bev.range = config.range;
  const int n = sideOf(config);
  // The ground: the 10th percentile of z of the points within the image. Half the beams of a
  // car's sensor look down, so the lowest tenth of the returns is the road around it (curbs
  // and road paint lie within min_height of it).
  std::vector<float> z;
  z.reserve(points.size());
  const auto r = static_cast<float>(config.range);
  for (const cv::Point3f& p : points) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::abs(p.x) < r &&
        std::abs(p.y) < r) {
      z.push_back(p.z);
    }
  }
  bev.image = cv::Mat::zeros(n, n, CV_8UC1);
  if (z.empty()) return bev;
  const auto tenth = z.begin() + static_cast<std::ptrdiff_t>(z.size() / 10);
  std::nth_element(z.begin(), tenth, z.end());
  bev.ground_z = *tenth;
  bev.ground_plane = cv::Vec3d(0.0, 0.0, bev.ground_z);
  {
    // Least squares z = a x + b y + c over the points near the ground, twice (the second time
    // within 0.1 m of the first plane).
    cv::Vec3d plane = bev.ground_plane;
    for (int pass = 0; pass < 2; ++pass) {
      cv::Matx33d ata = cv::Matx33d::zeros();
      cv::Vec3d atb(0.0, 0.0, 0.0);
      int used = 0;
      const double band = pass == 0 ? 0.2 : 0.1;
      for (const cv::Point3f& p : points) {
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
        const double r2 = static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y;
        if (r2 < 9.0 || r2 > 625.0) continue;
        if (std::abs(p.z - (plane[0] * p.x + plane[1] * p.y + plane[2])) > band) continue;
        const cv::Vec3d row(p.x, p.y, 1.0);
        ata += row * row.t();
        atb += row * static_cast<double>(p.z);
        ++used;
      }
      if (used < 50) break;
      cv::Vec3d solved;
      if (!cv::solve(ata, atb, solved, cv::DECOMP_CHOLESKY)) break;
      plane = solved;
    }
    // A plausible ground only (tilted by at most 15 degrees).
    if (std::hypot(plane[0], plane[1]) < 0.27) bev.ground_plane = plane;
  }
  const double lo = bev.ground_z + config.min_height;
  const bool with_ground = config.ground_intensity && !intensities.empty();
  const double ground_range_sq = config.ground_range * config.ground_range;
  cv::Mat top(n, n, CV_32FC1, cv::Scalar(-std::numeric_limits<float>::infinity()));
  cv::Mat ground = cv::Mat::zeros(n, n, CV_8UC1);  // 1 + brightest ground intensity / 2
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point3f& p = points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) continue;
    const cv::Point2f px = bev.toPixel(p.x, p.y);
    const int col = static_cast<int>(std::lround(px.x));
    const int row = static_cast<int>(std::lround(px.y));
    if (col < 0 || row < 0 || col >= n || row >= n) continue;
    float& t = top.at<float>(row, col);
    t = std::max(t, p.z);
    if (with_ground && p.z <= lo &&
        static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y <= ground_range_sq) {
      uint8_t& g = ground.at<uint8_t>(row, col);
      g = std::max(g, static_cast<uint8_t>(1 + intensities[i] / 2));
    }
  }
  if (with_ground) {
    // Ground cells between two rings of the sensor take their brightest neighbour, so that the
    // rings' pattern (which moves with the sensor) does not become the image's texture.
    cv::Mat grown;
    cv::dilate(ground, grown, cv::Mat::ones(3, 3, CV_8UC1));
    const double range_px_sq = ground_range_sq / (config.cell_size * config.cell_size);
    for (int row = 0; row < n; ++row) {
      uint8_t* g = ground.ptr<uint8_t>(row);
      const uint8_t* d = grown.ptr<uint8_t>(row);
      for (int col = 0; col < n; ++col) {
        const double dr = row + 0.5 - n / 2.0, dc = col + 0.5 - n / 2.0;
        if (g[col] == 0 && dr * dr + dc * dc <= range_px_sq) g[col] = d[col];
      }
    }
  }
  const double span = config.max_height - config.min_height;
  // With the ground layer, structures take the upper half of the grey levels.
  const double base = with_ground ? 128.0 : 0.0;
  const double scale = with_ground ? 127.0 : 255.0;
  for (int row = 0; row < n; ++row) {
    const float* t = top.ptr<float>(row);
    const uint8_t* g = ground.ptr<uint8_t>(row);
    uint8_t* out = bev.image.ptr<uint8_t>(row);
    for (int col = 0; col < n; ++col) {
      if (!(t[col] > lo)) {
        out[col] = g[col];
        continue;
      }
      const double v = base + scale * std::min(1.0, (static_cast<double>(t[col]) - lo) / span);
      out[col] = static_cast<uint8_t>(std::max(1.0, std::round(v)));
    }
  }
  return bev;
}

BevImage buildBevImage(const Panorama& pano, const BevConfig& config) {
  if (pano.points.empty() || pano.points.type() != CV_32FC3 ||
      pano.mask.size() != pano.points.size()) {
    throw std::invalid_argument("bird's-eye view: the panorama has no 3D points of its size");
  }
  const bool with_intensity = config.ground_intensity &&
                              pano.intensity.size() == pano.points.size() &&
                              pano.intensity.type() == CV_8UC1;
  std::vector<cv::Point3f> points;
  std::vector<uint8_t> intensities;
  points.reserve(static_cast<std::size_t>(pano.points.total()));
  for (int row = 0; row < pano.points.rows; ++row) {
    const auto* p = pano.points.ptr<cv::Vec3f>(row);
    const uint8_t* m = pano.mask.ptr<uint8_t>(row);
    const uint8_t* v = with_intensity ? pano.intensity.ptr<uint8_t>(row) : nullptr;
    for (int col = 0; col < pano.points.cols; ++col) {
      if (m[col] != kPixelMeasured) continue;
      points.emplace_back(p[col][0], p[col][1], p[col][2]);
      if (v != nullptr) intensities.push_back(v[col]);
    }
  }
  return buildBevImage(points, config, intensities);
}

}  // namespace ilc
