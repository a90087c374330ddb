#include "intensity_loop_closure/image/row_filling.h"

#include <algorithm>

namespace ilc {
namespace {

/// Writes into pixel (r, c) the blend (1 - w) * a + w * b of pixels a and b.
void blendPixel(Panorama& pano, int r, int c, int ra, int ca, int rb, int cb, float w) {
  const float wa = 1.0f - w;
  pano.raw_intensity.at<float>(r, c) =
      wa * pano.raw_intensity.at<float>(ra, ca) + w * pano.raw_intensity.at<float>(rb, cb);
  pano.range.at<float>(r, c) = wa * pano.range.at<float>(ra, ca) + w * pano.range.at<float>(rb, cb);
  const cv::Vec3f pa = pano.points.at<cv::Vec3f>(ra, ca);
  const cv::Vec3f pb = pano.points.at<cv::Vec3f>(rb, cb);
  pano.points.at<cv::Vec3f>(r, c) = wa * pa + w * pb;
  pano.mask.at<uint8_t>(r, c) = kPixelFilled;
}

bool rangesAgree(float a, float b, double max_ratio) {
  const float nearer = std::min(a, b);
  return std::abs(a - b) <= static_cast<float>(max_ratio) * nearer;
}

}  // namespace

std::vector<int> findEmptyRows(const cv::Mat& mask, double ratio) {
  std::vector<int> counts(static_cast<std::size_t>(mask.rows));
  for (int r = 0; r < mask.rows; ++r) {
    counts[static_cast<std::size_t>(r)] = cv::countNonZero(mask.row(r));
  }
  std::vector<int> sorted = counts;
  const auto mid = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
  std::nth_element(sorted.begin(), mid, sorted.end());
  const double threshold = ratio * static_cast<double>(*mid);
  std::vector<int> empty;
  for (int r = 0; r < mask.rows; ++r) {
    const int n = counts[static_cast<std::size_t>(r)];
    if (n == 0 || static_cast<double>(n) < threshold) {
      empty.push_back(r);
    }
  }
  return empty;
}

int fillEmptyRows(Panorama& pano, const std::vector<int>& empty_rows) {
  const int rows = pano.mask.rows;
  const int cols = pano.mask.cols;
  std::vector<bool> is_empty(static_cast<std::size_t>(rows), false);
  for (int r : empty_rows) {
    if (r >= 0 && r < rows) is_empty[static_cast<std::size_t>(r)] = true;
  }
  int filled = 0;
  for (int r : empty_rows) {
    if (r < 0 || r >= rows) continue;
    int above = r - 1;
    while (above >= 0 && is_empty[static_cast<std::size_t>(above)]) --above;
    int below = r + 1;
    while (below < rows && is_empty[static_cast<std::size_t>(below)]) ++below;
    if (above < 0 || below >= rows) {
      continue;  // no valid row on one side: nothing to interpolate between
    }
    const float w = static_cast<float>(r - above) / static_cast<float>(below - above);
    const uint8_t* ma = pano.mask.ptr<uint8_t>(above);
    const uint8_t* mb = pano.mask.ptr<uint8_t>(below);
    const uint8_t* m = pano.mask.ptr<uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (m[c] == kPixelMeasured || ma[c] != kPixelMeasured || mb[c] != kPixelMeasured) continue;
      blendPixel(pano, r, c, above, c, below, c, w);
      ++filled;
    }
  }
  return filled;
}

int fillColumnGaps(Panorama& pano, int max_gap, double max_range_ratio) {
  if (max_gap < 1) return 0;
  const int rows = pano.mask.rows;
  const int cols = pano.mask.cols;
  int filled = 0;
  for (int c = 0; c < cols; ++c) {
    int above = -1;  // the last measured row of this column
    for (int r = 0; r < rows; ++r) {
      if (pano.mask.at<uint8_t>(r, c) != kPixelMeasured) continue;
      const int gap = r - above - 1;
      if (above >= 0 && gap > 0 && gap <= max_gap &&
          rangesAgree(pano.range.at<float>(above, c), pano.range.at<float>(r, c),
                      max_range_ratio)) {
        for (int g = above + 1; g < r; ++g) {
          if (pano.mask.at<uint8_t>(g, c) != kPixelEmpty) continue;
          blendPixel(pano, g, c, above, c, r, c,
                     static_cast<float>(g - above) / static_cast<float>(r - above));
          ++filled;
        }
      }
      above = r;
    }
  }
  return filled;
}

int fillIsolatedPixels(Panorama& pano, double max_range_ratio) {
  const int rows = pano.mask.rows;
  const int cols = pano.mask.cols;
  const cv::Mat original = pano.mask.clone();
  int filled = 0;
  for (int r = 0; r < rows; ++r) {
    const uint8_t* m = original.ptr<uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (m[c] != kPixelEmpty) continue;
      const int left = c == 0 ? cols - 1 : c - 1;  // the panorama wraps around
      const int right = c == cols - 1 ? 0 : c + 1;
      if (m[left] == kPixelMeasured && m[right] == kPixelMeasured &&
          rangesAgree(pano.range.at<float>(r, left), pano.range.at<float>(r, right),
                      max_range_ratio)) {
        blendPixel(pano, r, c, r, left, r, right, 0.5f);
        ++filled;
        continue;
      }
      if (r > 0 && r + 1 < rows && original.at<uint8_t>(r - 1, c) == kPixelMeasured &&
          original.at<uint8_t>(r + 1, c) == kPixelMeasured &&
          rangesAgree(pano.range.at<float>(r - 1, c), pano.range.at<float>(r + 1, c),
                      max_range_ratio)) {
        blendPixel(pano, r, c, r - 1, c, r + 1, c, 0.5f);
        ++filled;
      }
    }
  }
  return filled;
}

}  // namespace ilc
