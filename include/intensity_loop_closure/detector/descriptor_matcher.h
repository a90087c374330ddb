#pragma once
/// @file descriptor_matcher.h
/// @brief Brute-force pairing of a query's descriptors with a candidate's for verification:
/// nearest neighbours under a distance bound, Lowe's ratio test, and the directions of
/// MatcherConfig (query only, either, or both: mutual).

#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "intensity_loop_closure/detector/detector_config.h"

namespace ilc {

/// @brief Pairs @p query and @p candidate descriptors (one row each; CV_8UC1 binary, Hamming
/// distance, or CV_32FC1 float, Euclidean distance): (query row, candidate row) per pair. Throws
/// std::invalid_argument for descriptors of different or unsupported formats.
std::vector<std::pair<int, int>> matchDescriptors(const cv::Mat& query, const cv::Mat& candidate,
                                                  const MatcherConfig& config);

/// @brief Pairs guided by a prior motion (p_candidate = prior * p_query): each query row with a
/// finite point is offered the candidate rows whose points lie within @p radius metres of its
/// moved point, and a pair is kept when the two are each other's nearest descriptor among those
/// offered and within the matcher's distance bound (max_hamming / max_l2; no ratio test: the
/// prior already rules out the look-alikes elsewhere that the ratio test guards against). The
/// same pairs for (A, B, prior) and (B, A, prior^-1) up to points exactly at the radius.
std::vector<std::pair<int, int>> guidedMatches(const cv::Mat& query,
                                               const std::vector<cv::Point3f>& query_points,
                                               const cv::Mat& candidate,
                                               const std::vector<cv::Point3f>& candidate_points,
                                               const Eigen::Isometry3d& prior, double radius,
                                               const MatcherConfig& config);

}  // namespace ilc
