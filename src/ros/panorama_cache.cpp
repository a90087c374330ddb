#include "intensity_loop_closure/ros/panorama_cache.h"

#include <algorithm>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

namespace ilc {

PanoramaCache::PanoramaCache(std::size_t budget_bytes) : budget_(budget_bytes) {}

void PanoramaCache::put(uint64_t id, const cv::Mat& image) {
  if (image.type() != CV_8UC1) {
    throw std::invalid_argument("PanoramaCache: the image must be CV_8UC1");
  }
  if (budget_ == 0 || image.empty()) return;
  std::vector<uint8_t> png;
  // Level 1: about 1 ms for a 64 x 1024 panorama; higher levels save little on these images.
  cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 1});
  if (png.size() > budget_) return;
  auto it = entries_.find(id);
  if (it != entries_.end()) {  // replacing: rare (keyframe ids are unique), so linear is fine
    bytes_ -= it->second.size();
    entries_.erase(it);
    order_.erase(std::find(order_.begin(), order_.end(), id));
  }
  bytes_ += png.size();
  entries_.emplace(id, std::move(png));
  order_.push_back(id);
  while (bytes_ > budget_ && !order_.empty()) {
    const auto e = entries_.find(order_.front());
    order_.pop_front();
    bytes_ -= e->second.size();
    entries_.erase(e);
  }
}

cv::Mat PanoramaCache::get(uint64_t id) const {
  const auto it = entries_.find(id);
  if (it == entries_.end()) return cv::Mat();
  return cv::imdecode(it->second, cv::IMREAD_GRAYSCALE);
}

}  // namespace ilc
