#pragma once
/// @file bev_features.h
/// @brief ORB features of a bird's-eye image (bev_image.h), each with its position on the
/// ground in metres: what the detector's second index and its planar fit work on.

#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "intensity_loop_closure/image/bev_image.h"

namespace ilc {

/// @brief The bird's-eye features of one scan.
struct BevFeatures {
  std::vector<cv::Point2f> points;           ///< metres, sensor-frame x, y of each keypoint
  cv::Mat descriptors;                       ///< CV_8UC1, 32 bytes (ORB) per keypoint
  float ground_z = 0.0f;                     ///< metres, sensor frame (BevImage::ground_z)
  cv::Vec3f ground_plane{0.0f, 0.0f, 0.0f};  ///< BevImage::ground_plane
  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

/// @brief A deep copy (descriptors included).
BevFeatures copyOf(const BevFeatures& features);

/// @brief ORB (oriented FAST, rotated BRIEF: a 180-degree turn of the image gives the same
/// descriptors) on bird's-eye images. Not safe to use from several threads at once.
class BevExtractor {
 public:
  /// @brief Throws std::invalid_argument for an invalid @p config.
  explicit BevExtractor(const BevConfig& config);
  /// @brief The image of @p pano and its features.
  BevFeatures extract(const Panorama& pano) const;
  /// @brief The features of an image made by buildBevImage().
  BevFeatures extract(const BevImage& image) const;
  const BevConfig& config() const { return config_; }

 private:
  BevConfig config_;
  cv::Ptr<cv::ORB> orb_;
};

/// @brief Serialisation of bird's-eye features (the keyframe store's column; tests).
std::vector<uint8_t> encodeBevFeatures(const BevFeatures& features);
/// @brief Throws std::runtime_error naming @p what for bytes that do not decode.
BevFeatures decodeBevFeatures(const std::vector<uint8_t>& bytes, const std::string& what);
/// @brief The same from @p size bytes at @p data.
BevFeatures decodeBevFeatures(const uint8_t* data, std::size_t size, const std::string& what);

}  // namespace ilc
