#pragma once
/// @file match_image.h
/// @brief The `matches` image: the query panorama over the match panorama with the inlier
/// correspondences of a loop closure drawn between them.

#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace ilc {

/// @brief What to draw.
struct MatchImageInput {
  cv::Mat query;                          ///< CV_8UC1 panorama of the query scan
  std::vector<cv::Point2f> query_pixels;  ///< per query keypoint (x = column, y = row)
  /// CV_8UC1 panorama of the matched keyframe; empty when it is not available (then a dark
  /// panel of the query's size is drawn with the keypoints only).
  cv::Mat match;
  std::vector<cv::Point2f> match_pixels;   ///< per match keypoint
  std::vector<std::pair<int, int>> pairs;  ///< (query keypoint, match keypoint) inliers
  std::string caption;                     ///< one line above the panels
};

/// @brief Layout of the drawing.
struct MatchImageLayout {
  int row_scale = 1;       ///< each panorama row is drawn this many pixels high
  int caption_height = 0;  ///< pixels above the query panel
  int gap = 0;             ///< pixels between the panels
  int query_top = 0;       ///< first image row of the query panel
  int match_top = 0;       ///< first image row of the match panel
};

/// @brief Rows are repeated so that each panel is at least 128 pixels high (16 beams: x8, 32: x4,
/// 64: x2, 128 and more: x1).
MatchImageLayout matchImageLayout(int panorama_rows);

/// @brief Image position of a panorama pixel (keypoint coordinates, pixel centres at integers)
/// in the panel that starts at row @p top.
cv::Point2f toImagePoint(const cv::Point2f& pixel, const MatchImageLayout& layout, int top);

/// @brief Draws the query panel, the match panel under it and one line per inlier pair (colours
/// cycle so that crossing lines can be told apart), keypoint circles at both ends, and the
/// caption. Returns a CV_8UC3 (BGR) image of width = query width. Pairs whose indices are out of
/// range are skipped. Throws std::invalid_argument when the query panorama is empty or not
/// CV_8UC1, or the match panorama is not CV_8UC1 of the query's width.
cv::Mat drawLoopMatches(const MatchImageInput& input);

}  // namespace ilc
