#include <gtest/gtest.h>

#include "intensity_loop_closure/image/row_filling.h"
#include "intensity_loop_closure/image/spherical_projection.h"

namespace ilc {
namespace {

/// A fully measured panorama: intensity = 10 * row, range = 10 + row, point = (row, col, 1).
Panorama fullPanorama(int rows, int cols) {
  Panorama p;
  resetPanorama(p, rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      p.mask.at<uint8_t>(r, c) = kPixelMeasured;
      p.raw_intensity.at<float>(r, c) = 10.0f * static_cast<float>(r);
      p.range.at<float>(r, c) = 10.0f + static_cast<float>(r);
      p.points.at<cv::Vec3f>(r, c) = cv::Vec3f(static_cast<float>(r), static_cast<float>(c), 1.0f);
    }
  }
  return p;
}

void clearRow(Panorama& p, int r) {
  p.mask.row(r).setTo(kPixelEmpty);
  p.raw_intensity.row(r).setTo(0);
  p.range.row(r).setTo(0);
}

TEST(RowFilling, FindsEmptyAndSparseRows) {
  Panorama p = fullPanorama(8, 100);
  clearRow(p, 2);
  clearRow(p, 5);
  // Row 6 keeps 10 of 100 pixels: empty at ratio 0.2, not at ratio 0.05.
  p.mask(cv::Rect(10, 6, 90, 1)).setTo(kPixelEmpty);
  EXPECT_EQ(findEmptyRows(p.mask, 0.2), (std::vector<int>{2, 5, 6}));
  EXPECT_EQ(findEmptyRows(p.mask, 0.05), (std::vector<int>{2, 5}));
  EXPECT_EQ(findEmptyRows(p.mask, 0.0), (std::vector<int>{2, 5}));
}

TEST(RowFilling, InterpolatesBetweenTheNearestValidRows) {
  Panorama p = fullPanorama(8, 50);
  clearRow(p, 3);
  clearRow(p, 4);  // two adjacent empty rows: interpolate between rows 2 and 5
  const int filled = fillEmptyRows(p, {3, 4});
  EXPECT_EQ(filled, 100);
  EXPECT_FLOAT_EQ(p.raw_intensity.at<float>(3, 7), 30.0f);
  EXPECT_FLOAT_EQ(p.raw_intensity.at<float>(4, 7), 40.0f);
  EXPECT_FLOAT_EQ(p.range.at<float>(4, 7), 14.0f);
  EXPECT_FLOAT_EQ(p.points.at<cv::Vec3f>(3, 7)[0], 3.0f);
  EXPECT_EQ(p.mask.at<uint8_t>(3, 7), kPixelFilled);
}

TEST(RowFilling, LeavesEdgeRowsAndUnsupportedPixelsEmpty) {
  Panorama p = fullPanorama(6, 20);
  clearRow(p, 0);  // top edge: nothing above
  clearRow(p, 3);
  p.mask.at<uint8_t>(4, 9) = kPixelEmpty;  // the pixel below column 9 is missing
  const int filled = fillEmptyRows(p, {0, 3});
  EXPECT_EQ(filled, 19);
  EXPECT_EQ(cv::countNonZero(p.mask.row(0)), 0);
  EXPECT_EQ(p.mask.at<uint8_t>(3, 9), kPixelEmpty);
}

void clearPixel(Panorama& p, int r, int c) {
  p.mask.at<uint8_t>(r, c) = kPixelEmpty;
  p.raw_intensity.at<float>(r, c) = 0.0f;
  p.range.at<float>(r, c) = 0.0f;
}

TEST(RowFilling, FillsShortGapsInAColumnBetweenSimilarRanges) {
  Panorama p = fullPanorama(12, 4);
  // Column 0: rows 0 and 4 (ranges 10 and 10.4, 4 % apart) bound a gap of 3.
  p.range.at<float>(0, 0) = 10.0f;
  p.range.at<float>(4, 0) = 10.4f;
  for (int r = 1; r <= 3; ++r) clearPixel(p, r, 0);
  // Column 1: rows 4 and 9 (ranges 14 and 14.5) bound a gap of 4, longer than allowed.
  p.range.at<float>(9, 1) = 14.5f;
  for (int r = 5; r <= 8; ++r) clearPixel(p, r, 1);
  // Column 2: rows 0 and 3 (ranges 10 and 13, 30 % apart: a depth edge) bound a gap of 2.
  for (int r = 1; r <= 2; ++r) clearPixel(p, r, 2);
  // Column 3: an empty run at the top edge (nothing above to interpolate from).
  for (int r = 0; r <= 1; ++r) clearPixel(p, r, 3);
  EXPECT_EQ(fillColumnGaps(p, 3, 0.1), 3);
  for (int r = 1; r <= 3; ++r) {
    EXPECT_EQ(p.mask.at<uint8_t>(r, 0), kPixelFilled) << r;
    const float w = static_cast<float>(r) / 4.0f;
    EXPECT_FLOAT_EQ(p.raw_intensity.at<float>(r, 0), 40.0f * w);
    EXPECT_NEAR(p.range.at<float>(r, 0), 10.0f + 0.4f * w, 1e-5f);
    EXPECT_FLOAT_EQ(p.points.at<cv::Vec3f>(r, 0)[0], static_cast<float>(r));
  }
  for (int r = 5; r <= 8; ++r) EXPECT_EQ(p.mask.at<uint8_t>(r, 1), kPixelEmpty) << r;
  for (int r = 1; r <= 2; ++r) EXPECT_EQ(p.mask.at<uint8_t>(r, 2), kPixelEmpty) << r;
  for (int r = 0; r <= 1; ++r) EXPECT_EQ(p.mask.at<uint8_t>(r, 3), kPixelEmpty) << r;
  // With gaps of 4 allowed, column 1 is filled too; 0 turns the filling off.
  EXPECT_EQ(fillColumnGaps(p, 4, 0.1), 4);
  Panorama q = fullPanorama(6, 2);
  clearPixel(q, 2, 0);
  EXPECT_EQ(fillColumnGaps(q, 0, 0.1), 0);
}

TEST(RowFilling, FillsIsolatedPixelsOnlyBetweenSimilarRanges) {
  Panorama p = fullPanorama(5, 10);
  p.mask.at<uint8_t>(2, 4) = kPixelEmpty;  // neighbours left/right at the same range
  p.mask.at<uint8_t>(1, 0) = kPixelEmpty;  // wraps: left neighbour is column 9
  p.mask.at<uint8_t>(3, 6) = kPixelEmpty;
  p.range.at<float>(3, 5) = 100.0f;  // a depth edge on the left...
  p.range.at<float>(2, 6) = 100.0f;  // ...and above
  p.mask.at<uint8_t>(0, 2) = kPixelEmpty;
  p.mask.at<uint8_t>(0, 3) = kPixelEmpty;  // two missing side by side, top row: no support
  const int filled = fillIsolatedPixels(p, 0.1);
  EXPECT_EQ(filled, 2);
  EXPECT_EQ(p.mask.at<uint8_t>(2, 4), kPixelFilled);
  EXPECT_EQ(p.mask.at<uint8_t>(1, 0), kPixelFilled);
  EXPECT_FLOAT_EQ(p.points.at<cv::Vec3f>(1, 0)[1], 5.0f);  // mean of columns 9 and 1
  EXPECT_EQ(p.mask.at<uint8_t>(3, 6), kPixelEmpty);
  EXPECT_EQ(p.mask.at<uint8_t>(0, 2), kPixelEmpty);
}

}  // namespace
}  // namespace ilc
