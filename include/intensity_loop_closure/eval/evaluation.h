#pragma once
/// @file evaluation.h
/// @brief The paper's evaluation protocol (Sec. V): ground-truth loops from positions, one
/// record per query (its best candidate and that candidate's score), the precision-recall curve
/// by sweeping the score threshold (Eq. 3), its summary (maximum F1, recall at 100 % precision,
/// area under the curve), and timing statistics.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "intensity_loop_closure/common/statistics.h"

#include <Eigen/Core>

namespace ilc {

/// @brief Positions of the evaluated scans in processing order (metres, any fixed frame);
/// nullopt for a scan without a ground-truth pose.
using ScanPositions = std::vector<std::optional<Eigen::Vector3d>>;

/// @brief When two scans are a true loop.
struct LoopTruthConfig {
  /// Scans i and j are a true loop when their positions are at most this far apart (metres).
  double distance = 5.0;
  /// ...and j < i - exclusion_window (the paper disregards the most recent 120 scans).
  int exclusion_window = 120;

  /// @brief Every problem, naming the parameter, its value and the allowed range.
  std::vector<std::string> validate() const;
};

/// @brief Whether (@p query, @p match) is a true loop: both have positions, @p match is outside
/// the exclusion window of @p query (match + window < query) and they are within the distance.
bool isTrueLoop(const ScanPositions& positions, std::size_t query, std::size_t match,
                const LoopTruthConfig& config);

/// @brief Which scans have a true loop with some earlier scan.
struct LoopTruth {
  std::vector<bool> has_loop;            ///< per scan
  std::vector<double> nearest_distance;  ///< per scan: metres to the nearest scan outside the
                                         ///< window (infinity when there is none or no position)
  std::vector<std::optional<std::size_t>> nearest;  ///< per scan: that scan (the first of equals)
  std::size_t scans_with_position = 0;
  std::size_t queries_with_loop = 0;
};

/// @brief Ground-truth loops of every scan (exhaustive over earlier scans). Throws
/// std::invalid_argument for an invalid @p config.
LoopTruth computeLoopTruth(const ScanPositions& positions, const LoopTruthConfig& config);

/// @brief What one query returned.
struct QueryRecord {
  std::size_t query = 0;       ///< the query scan (index into the positions)
  bool has_candidate = false;  ///< false: nothing retrieved, or nothing accepted by verification
  std::size_t match = 0;       ///< the best candidate's scan (when has_candidate)
  double score = 0.0;          ///< the swept value: higher is more confident
  /// The candidate's transform is wrong by more than 2 m or 10 degrees against the ground
  /// truth (set by the caller where both are known: verification and ground-truth poses).
  bool wrong_pose = false;
};

/// @brief One point of the precision-recall curve: the counts when every candidate with
/// score >= threshold is accepted.
struct PrPoint {
  double threshold = 0.0;
  std::size_t tp = 0;      ///< accepted and a true loop
  std::size_t fp = 0;      ///< accepted and not a true loop
  std::size_t fn = 0;      ///< the query has a true loop but no correct accepted candidate
  std::size_t wrong = 0;   ///< accepted with a wrong transform (QueryRecord::wrong_pose)
  double precision = 0.0;  ///< tp / (tp + fp)
  double recall = 0.0;     ///< tp / (tp + fn); 0 when no query has a loop
  double f1 = 0.0;         ///< 2 P R / (P + R); 0 when P + R = 0
};

/// @brief The curve and what it was computed over.
struct PrCurve {
  std::vector<PrPoint> points;               ///< one per distinct score, threshold descending
  std::size_t queries = 0;                   ///< records judged (queries with a position)
  std::size_t queries_with_loop = 0;         ///< of those, with a true loop
  std::size_t skipped_without_position = 0;  ///< records whose query has no position
};

/// @brief Sweeps the threshold over every distinct score of @p records (Eq. 3). A record is a
/// true positive at a threshold when its candidate is accepted (score >= threshold) and
/// isTrueLoop(); a false positive when accepted and not; a query with a true loop and no
/// accepted true positive is a false negative, so an accepted wrong candidate of a query with a
/// loop counts as one FP and one FN. A candidate without a position is wrong. Records of queries
/// without a position are skipped (counted). Throws std::invalid_argument when a record's query
/// or match is out of range.
PrCurve computePrCurve(const std::vector<QueryRecord>& records, const ScanPositions& positions,
                       const LoopTruthConfig& config);

/// @brief The figures of a curve.
struct PrSummary {
  double max_f1 = 0.0;
  double precision_at_max_f1 = 0.0;
  double recall_at_max_f1 = 0.0;
  double threshold_at_max_f1 = 0.0;  ///< the first (highest) threshold reaching max_f1
  /// Largest recall among the thresholds with no false positive (0 when the most confident
  /// candidate is already wrong).
  double recall_at_100_precision = 0.0;
  /// Largest recall among the thresholds at which no accepted candidate has a wrong transform
  /// (QueryRecord::wrong_pose): a false positive with the right pose, a place just beyond the
  /// loop distance, does not end it. At least recall_at_100_precision.
  double recall_at_zero_wrong = 0.0;
  /// Area under the curve, non-interpolated average precision: sum over the points in threshold
  /// order of (R_k - R_(k-1)) P_k, with R_0 = 0.
  double auc = 0.0;
  std::size_t queries = 0;
  std::size_t queries_with_loop = 0;
};

/// @brief Max F1 and its point, R@100P and the area of @p curve.
PrSummary summarisePrCurve(const PrCurve& curve);

/// @brief Statistics of a set of durations.
struct TimingSummary {
  std::size_t count = 0;
  double median = 0.0;  ///< milliseconds
  double p95 = 0.0;     ///< milliseconds
  double mean = 0.0;    ///< milliseconds
  double max = 0.0;     ///< milliseconds
};

/// @brief Median, 95th percentile (by quantile()), mean and maximum of @p milliseconds.
TimingSummary summariseTimings(const std::vector<double>& milliseconds);

}  // namespace ilc
