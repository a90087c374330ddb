#include "intensity_loop_closure/ros/match_image.h"

#include <algorithm>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace ilc {
namespace {

constexpr int kMinPanelHeight = 128;
constexpr int kCaptionHeight = 20;
constexpr int kGap = 4;

const cv::Scalar kPalette[] = {{0, 255, 0},   {0, 200, 255}, {255, 128, 0}, {255, 0, 255},
                               {0, 255, 255}, {255, 255, 0}, {80, 80, 255}, {180, 255, 120}};

/// Rows repeated to the panel's height, grey to BGR, written into @p target (a view of the
/// image: same size and type, so OpenCV writes in place).
void drawPanel(const cv::Mat& panorama, cv::Mat target) {
  cv::Mat tall;
  cv::resize(panorama, tall, target.size(), 0, 0, cv::INTER_NEAREST);
  cv::cvtColor(tall, target, cv::COLOR_GRAY2BGR);
}

}  // namespace

MatchImageLayout matchImageLayout(int panorama_rows) {
  MatchImageLayout l;
  l.row_scale =
      panorama_rows > 0 ? std::max(1, (kMinPanelHeight + panorama_rows - 1) / panorama_rows) : 1;
  l.caption_height = kCaptionHeight;
  l.gap = kGap;
  l.query_top = l.caption_height;
  l.match_top = l.query_top + panorama_rows * l.row_scale + l.gap;
  return l;
}

cv::Point2f toImagePoint(const cv::Point2f& pixel, const MatchImageLayout& layout, int top) {
  // Row r covers image rows [top + r*s, top + (r+1)*s); its centre is at top + (r+0.5)*s - 0.5.
  const float s = static_cast<float>(layout.row_scale);
  return {pixel.x, static_cast<float>(top) + (pixel.y + 0.5f) * s - 0.5f};
}

cv::Mat drawLoopMatches(const MatchImageInput& in) {
  if (in.query.empty() || in.query.type() != CV_8UC1) {
    throw std::invalid_argument("drawLoopMatches: the query panorama must be a non-empty CV_8UC1");
  }
  if (!in.match.empty() && (in.match.type() != CV_8UC1 || in.match.cols != in.query.cols)) {
    throw std::invalid_argument(
        "drawLoopMatches: the match panorama must be CV_8UC1 of the query's width");
  }
  const int rows = in.query.rows;
  const int match_rows = in.match.empty() ? rows : in.match.rows;
  const MatchImageLayout l = matchImageLayout(std::max(rows, match_rows));
  const int width = in.query.cols;
  const int panel_q = rows * l.row_scale, panel_m = match_rows * l.row_scale;
  cv::Mat image(l.match_top + panel_m, width, CV_8UC3, cv::Scalar(0, 0, 0));
  drawPanel(in.query, image.rowRange(l.query_top, l.query_top + panel_q));
  if (!in.match.empty()) {
    drawPanel(in.match, image.rowRange(l.match_top, l.match_top + panel_m));
  } else {
    image.rowRange(l.match_top, l.match_top + panel_m).setTo(cv::Scalar(40, 40, 40));
    cv::putText(image, "match panorama not cached: keypoints only",
                cv::Point(8, l.match_top + panel_m - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(200, 200, 200), 1, cv::LINE_AA);
  }
  const int nq = static_cast<int>(in.query_pixels.size());
  const int nm = static_cast<int>(in.match_pixels.size());
  std::size_t colour = 0;
  for (const auto& [q, m] : in.pairs) {
    if (q < 0 || q >= nq || m < 0 || m >= nm) continue;
    const cv::Point2f a =
        toImagePoint(in.query_pixels[static_cast<std::size_t>(q)], l, l.query_top);
    const cv::Point2f b =
        toImagePoint(in.match_pixels[static_cast<std::size_t>(m)], l, l.match_top);
    const cv::Scalar& c = kPalette[colour++ % (sizeof(kPalette) / sizeof(kPalette[0]))];
    cv::line(image, a, b, c, 1, cv::LINE_AA);
    cv::circle(image, a, 3, c, 1, cv::LINE_AA);
    cv::circle(image, b, 3, c, 1, cv::LINE_AA);
  }
  cv::putText(image, in.caption, cv::Point(6, l.caption_height - 6), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return image;
}

}  // namespace ilc
