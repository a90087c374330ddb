#pragma once
/// @file planar_fit.h
/// @brief A rigid motion of the plane (x, y, yaw) between two sets of ground positions: RANSAC
/// on pairs of correspondences and a least-squares refit on the inliers. The bird's-eye path of
/// the detector uses it as the seed of its 3D verification.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace ilc {

/// @brief p_match = R(yaw) p_query + (x, y).
struct PlanarFit {
  double x = 0.0;    ///< metres
  double y = 0.0;    ///< metres
  double yaw = 0.0;  ///< radians
  int inliers = 0;
  std::vector<int> inlier_indices;  ///< into the correspondence arrays, ascending
  cv::Point2d apply(const cv::Point2d& p) const;
};

/// @brief The least-squares planar motion taking @p query[i] onto @p match[i] for i in
/// @p indices (at least 2 distinct points).
PlanarFit fitPlanar(const std::vector<cv::Point2f>& query, const std::vector<cv::Point2f>& match,
                    const std::vector<int>& indices);

/// @brief RANSAC over correspondence pairs (query[i], match[i]): samples of two whose distances
/// agree within @p inlier_distance and are at least 2 inlier_distance apart, inliers within
/// @p inlier_distance metres, then refits on the inliers twice. The samples are drawn in an
/// order that swapping the sides does not change, so (A, B) and (B, A) give inverse motions.
/// inliers = 0 when fewer than 2 correspondences are given.
PlanarFit ransacPlanar(const std::vector<cv::Point2f>& query, const std::vector<cv::Point2f>& match,
                       double inlier_distance, int iterations, uint32_t seed);

}  // namespace ilc
