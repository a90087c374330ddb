#include "intensity_loop_closure/features/bev_features.h"

#include <stdexcept>

#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/common/config_problems.h"

namespace ilc {
namespace {

constexpr uint32_t kBevFeaturesVersion = 1;
constexpr int kOrbBytes = 32;
/// ORB's patch (pixels): 31 cells of 0.4 m, 12 m of ground around each keypoint.
constexpr int kPatchSize = 31;

}  // namespace

BevFeatures copyOf(const BevFeatures& features) {
  BevFeatures f = features;
  f.descriptors = features.descriptors.clone();
  return f;
}

BevExtractor::BevExtractor(const BevConfig& config) : config_(config) {
  throwIfProblems(config_.validate(), "bird's-eye view");
  orb_ = cv::ORB::create(config_.max_features, 1.2f, config_.levels, kPatchSize, 0, 2,
                         cv::ORB::HARRIS_SCORE, kPatchSize, config_.fast_threshold);
}

BevFeatures BevExtractor::extract(const Panorama& pano) const {
  return extract(buildBevImage(pano, config_));
}

BevFeatures BevExtractor::extract(const BevImage& image) const {
  BevFeatures f;
  f.ground_z = static_cast<float>(image.ground_z);
  f.ground_plane = cv::Vec3f(static_cast<float>(image.ground_plane[0]),
                             static_cast<float>(image.ground_plane[1]),
                             static_cast<float>(image.ground_plane[2]));
  std::vector<cv::KeyPoint> keypoints;
  orb_->detectAndCompute(image.image, cv::noArray(), keypoints, f.descriptors);
  f.points.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) f.points.push_back(image.toMetric(k.pt.x, k.pt.y));
  if (f.descriptors.empty()) f.descriptors = cv::Mat(0, kOrbBytes, CV_8UC1);
  return f;
}

std::vector<uint8_t> encodeBevFeatures(const BevFeatures& features) {
  const cv::Mat& d = features.descriptors;
  if (static_cast<std::size_t>(d.rows) != features.points.size() ||
      (d.rows > 0 && (d.cols != kOrbBytes || d.type() != CV_8UC1))) {
    throw std::invalid_argument("encodeBevFeatures: " + std::to_string(d.rows) +
                                " descriptors of " + std::to_string(d.cols) + " bytes for " +
                                std::to_string(features.points.size()) + " keypoints");
  }
  BinaryWriter out;
  out.put<uint32_t>(kBevFeaturesVersion);
  out.put<float>(features.ground_z);
  for (int k = 0; k < 3; ++k) out.put<float>(features.ground_plane[k]);
  out.put<uint64_t>(features.points.size());
  for (const cv::Point2f& p : features.points) {
    out.put<float>(p.x);
    out.put<float>(p.y);
  }
  const cv::Mat c = d.isContinuous() ? d : d.clone();
  if (c.rows > 0) out.putBytes(c.data, c.total());
  return out.release();
}

BevFeatures decodeBevFeatures(const std::vector<uint8_t>& bytes, const std::string& what) {
  return decodeBevFeatures(bytes.data(), bytes.size(), what);
}

BevFeatures decodeBevFeatures(const uint8_t* data, std::size_t size, const std::string& what) {
  BinaryReader in(data, size, what);
  if (in.get<uint32_t>() != kBevFeaturesVersion) in.fail("unsupported bird's-eye features version");
  BevFeatures f;
  f.ground_z = in.get<float>();
  for (int k = 0; k < 3; ++k) f.ground_plane[k] = in.get<float>();
  const auto n = in.get<uint64_t>();
  if (n > in.remaining() / (8 + kOrbBytes)) in.fail("bird's-eye keypoint count does not fit");
  f.points.resize(static_cast<std::size_t>(n));
  for (cv::Point2f& p : f.points) {
    p.x = in.get<float>();
    p.y = in.get<float>();
  }
  f.descriptors.create(static_cast<int>(n), kOrbBytes, CV_8UC1);
  if (n > 0) in.getBytes(f.descriptors.data, static_cast<std::size_t>(n) * kOrbBytes);
  if (in.remaining() != 0) in.fail("trailing bytes");
  return f;
}

}  // namespace ilc
