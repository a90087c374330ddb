#pragma once
/// @file row_filling.h
/// @brief Filling rows left empty by uneven beam spacing, and isolated missing pixels
/// (paper Sec. IV-A: empty rows are detected and filled by interpolating the rows around them).

#include <vector>

#include "intensity_loop_closure/image/panorama.h"

namespace ilc {

/// @brief Rows whose measured pixels are fewer than @p ratio times those of the median row.
/// With @p ratio 0 only rows with no return at all are empty (the paper's full-width kernel).
std::vector<int> findEmptyRows(const cv::Mat& mask, double ratio);

/// @brief Fills each unmeasured pixel of the given rows by linear interpolation (intensity,
/// range and 3D point) between the nearest non-empty rows above and below, in the same column,
/// where both of those pixels are valid. Rows at the top or bottom edge stay as they are.
/// @return the number of pixels filled (marked kPixelFilled).
int fillEmptyRows(Panorama& pano, const std::vector<int>& empty_rows);

/// @brief Fills every run of at most @p max_gap empty pixels in a column whose measured pixels
/// just above and below have ranges within @p max_range_ratio of the nearer one, by linear
/// interpolation between them (the rows between the beams of a sparse sensor, as a local map
/// leaves them where no scan reached). Only measured pixels bound a run.
/// @return the number of pixels filled (marked kPixelFilled).
int fillColumnGaps(Panorama& pano, int max_gap, double max_range_ratio);

/// @brief Fills an empty pixel whose left and right (circularly), or else upper and lower,
/// neighbours are both measured and whose ranges differ by at most @p max_range_ratio of the
/// nearer one (no filling across depth edges). One pass over the original mask.
/// @return the number of pixels filled.
int fillIsolatedPixels(Panorama& pano, double max_range_ratio);

}  // namespace ilc
