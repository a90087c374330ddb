#pragma once
/// @file panorama_cache.h
/// @brief Keyframe panoramas kept for drawing loop closures (the detector stores keypoints, not
/// images): PNG-compressed in memory within a byte budget, the oldest dropped first.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

namespace ilc {

/// @brief Keyframe id -> 8-bit panorama, PNG-compressed (lossless; about a third of the raw
/// size on intensity panoramas), within @p budget_bytes.
class PanoramaCache {
 public:
  explicit PanoramaCache(std::size_t budget_bytes);

  /// @brief Stores @p image (CV_8UC1) under @p id (replacing an entry with that id), then drops
  /// the oldest entries until the budget holds. An image larger than the budget is not kept.
  /// Throws std::invalid_argument for another image type.
  void put(uint64_t id, const cv::Mat& image);
  /// @brief The image of @p id, or an empty Mat when it was never stored or has been dropped.
  cv::Mat get(uint64_t id) const;
  bool contains(uint64_t id) const { return entries_.count(id) != 0; }

  std::size_t size() const { return entries_.size(); }
  /// @brief Compressed bytes held.
  std::size_t bytes() const { return bytes_; }
  std::size_t budget() const { return budget_; }

 private:
  std::size_t budget_;
  std::size_t bytes_ = 0;
  std::unordered_map<uint64_t, std::vector<uint8_t>> entries_;
  std::deque<uint64_t> order_;  ///< ids in insertion order, oldest first
};

}  // namespace ilc
