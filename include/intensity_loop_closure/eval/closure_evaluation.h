#pragma once
/// @file closure_evaluation.h
/// @brief Judging loop closures beyond the paper's "right place or not": how each revisit
/// happens (same or other lane, same or opposite direction), and how far an accepted closure's
/// transform is from the ground-truth relative pose, with the consistency of its covariance
/// (NEES). A closure 7 m away with the right transform helps a pose graph; one 2 m away with a
/// wrong transform folds it.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "intensity_loop_closure/eval/evaluation.h"

namespace ilc {

/// @brief How a query revisits its nearest earlier scan.
enum class RevisitCategory {
  kNone,                       ///< no true loop (no earlier scan within the distance)
  kSameLaneSameDirection,      ///< lateral offset <= threshold, heading change <= threshold
  kOtherLaneSameDirection,     ///< lateral offset > threshold, heading change <= threshold
  kSameLaneOppositeDirection,  ///< lateral offset <= threshold, heading change > threshold
  kOtherLaneOppositeDirection  ///< lateral offset > threshold, heading change > threshold
};
/// @brief The four categories of a revisit, in the order above (without kNone).
constexpr std::array<RevisitCategory, 4> kRevisitCategories = {
    RevisitCategory::kSameLaneSameDirection, RevisitCategory::kOtherLaneSameDirection,
    RevisitCategory::kSameLaneOppositeDirection, RevisitCategory::kOtherLaneOppositeDirection};
/// @brief "none", "same_lane_same_direction", "other_lane_same_direction",
/// "same_lane_opposite_direction", "other_lane_opposite_direction".
std::string toString(RevisitCategory category);

/// @brief Thresholds of the categories.
struct RevisitCategoryConfig {
  /// Metres: "other lane" when the query lies further than this to the side of the nearest
  /// earlier scan's heading (its sensor x axis).
  double lateral_offset = 2.0;
  /// Degrees: "opposite direction" when the headings (sensor x axes projected on the ground
  /// plane, world z up) differ by more than this.
  double heading_deg = 90.0;

  /// @brief Every problem, naming the parameter, its value and the allowed range.
  std::vector<std::string> validate() const;
};

/// @brief How one scan revisits an earlier place.
struct RevisitInfo {
  RevisitCategory category = RevisitCategory::kNone;
  std::optional<std::size_t> nearest;  ///< the nearest earlier scan outside the window
  double distance = 0.0;               ///< metres to it (when nearest)
  double lateral_offset = 0.0;         ///< metres, |y| of the query in its frame
  double heading_change_deg = 0.0;     ///< 0..180
};

/// @brief The category of every scan: its nearest earlier scan outside the exclusion window
/// (isTrueLoop()'s rule: j + window < i, within @p truth's distance) decides. Scans without a
/// pose, or without such a scan, are kNone. Throws std::invalid_argument for an invalid config.
std::vector<RevisitInfo> classifyRevisits(
    const std::vector<std::optional<Eigen::Isometry3d>>& poses, const LoopTruthConfig& truth,
    const RevisitCategoryConfig& config = {});

/// @brief The error of one closure's transform against the ground truth.
struct ClosurePoseError {
  double translation_m = 0.0;  ///< |t_estimate - t_truth|, metres
  double rotation_deg = 0.0;   ///< angle of R_estimate R_truth^T, degrees
  /// e^T Sigma^-1 e with e = (t_est - t_true, Log(R_est R_true^T)), the left perturbation in
  /// the match frame of LoopClosure::covariance; NaN when the covariance is not invertible.
  double nees = 0.0;
};

/// @brief Error of @p estimate (the closure's T_match_query) against @p truth (the ground truth
/// P_match^-1 P_query), with the closure's @p covariance over (x, y, z, roll, pitch, yaw).
ClosurePoseError closurePoseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                                  const Eigen::Matrix<double, 6, 6>& covariance);
/// @brief The same without a covariance: translation and rotation only (nees is NaN).
ClosurePoseError closurePoseError(const Eigen::Isometry3d& estimate,
                                  const Eigen::Isometry3d& truth);

/// @brief Closures wrong by more than this are "wrong closures" (either bound exceeded).
constexpr double kWrongTranslationM = 2.0;
constexpr double kWrongRotationDeg = 10.0;
/// @brief Whether @p e exceeds either bound of a wrong closure.
inline bool isWrongClosure(const ClosurePoseError& e) {
  return e.translation_m > kWrongTranslationM || e.rotation_deg > kWrongRotationDeg;
}
/// @brief Closures wrong by more than this are "imprecise" (either bound exceeded).
constexpr double kImpreciseTranslationM = 0.5;
constexpr double kImpreciseRotationDeg = 2.0;

/// @brief p50 / p95 / max of a set of errors (quantile()'s interpolation).
struct ErrorQuantiles {
  double p50 = 0.0;
  double p95 = 0.0;
  double max = 0.0;
};

/// @brief What a set of closure errors amounts to.
struct ClosurePoseSummary {
  std::size_t accepted = 0;        ///< closures judged
  std::size_t wrong_2m_10deg = 0;  ///< wrong by more than 2 m or 10 degrees
  std::size_t wrong_05m_2deg = 0;  ///< wrong by more than 0.5 m or 2 degrees
  ErrorQuantiles translation_m;
  ErrorQuantiles rotation_deg;
  /// Mean NEES over the closures that are not wrong (<= 2 m and 10 degrees) with an invertible
  /// covariance; a consistent 6-DoF covariance gives 6. NaN when there is none.
  double nees_mean = 0.0;
  std::size_t nees_count = 0;
};

/// @brief Counts, quantiles and the mean NEES of @p errors.
ClosurePoseSummary summariseClosurePoses(const std::vector<ClosurePoseError>& errors);

}  // namespace ilc
