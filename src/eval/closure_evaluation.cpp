#include "intensity_loop_closure/eval/closure_evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/common/enum_names.h"

namespace ilc {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

constexpr EnumName<RevisitCategory> kCategoryNames[] = {
    {"none", RevisitCategory::kNone},
    {"same_lane_same_direction", RevisitCategory::kSameLaneSameDirection},
    {"other_lane_same_direction", RevisitCategory::kOtherLaneSameDirection},
    {"same_lane_opposite_direction", RevisitCategory::kSameLaneOppositeDirection},
    {"other_lane_opposite_direction", RevisitCategory::kOtherLaneOppositeDirection}};

/// Heading of a pose: the angle of its x axis projected on the ground plane (world z up).
double headingOf(const Eigen::Isometry3d& pose) {
  const Eigen::Vector3d x = pose.linear().col(0);
  return std::atan2(x.y(), x.x());
}

}  // namespace

std::string toString(RevisitCategory category) { return enumName(category, kCategoryNames); }

std::vector<std::string> RevisitCategoryConfig::validate() const {
  std::vector<std::string> problems;
  if (!(lateral_offset >= 0.0) || !std::isfinite(lateral_offset))
    problems.push_back(describeProblem("lateral_offset", lateral_offset, "metres, finite, >= 0"));
  if (!(heading_deg >= 0.0 && heading_deg <= 180.0))
    problems.push_back(describeProblem("heading_deg", heading_deg, "0 to 180 degrees"));
  return problems;
}

std::vector<RevisitInfo> classifyRevisits(
    const std::vector<std::optional<Eigen::Isometry3d>>& poses, const LoopTruthConfig& truth,
    const RevisitCategoryConfig& config) {
  throwIfProblems(config.validate(), "revisit category");
  ScanPositions positions;
  for (const auto& p : poses)
    positions.push_back(p ? std::optional<Eigen::Vector3d>(p->translation()) : std::nullopt);
  // The nearest earlier scan of computeLoopTruth(), which also validates @p truth.
  const LoopTruth loops = computeLoopTruth(positions, truth);
  std::vector<RevisitInfo> out(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!loops.has_loop[i]) continue;
    const std::size_t nearest = *loops.nearest[i];
    const Eigen::Vector3d p = poses[i]->translation();
    RevisitInfo& r = out[i];
    r.nearest = nearest;
    r.distance = loops.nearest_distance[i];
    const Eigen::Isometry3d& q = *poses[nearest];
    r.lateral_offset = std::abs((q.linear().transpose() * (p - q.translation())).y());
    double dh = std::abs(headingOf(*poses[i]) - headingOf(q));
    if (dh > M_PI) dh = 2.0 * M_PI - dh;
    r.heading_change_deg = dh * kDegPerRad;
    const bool other_lane = r.lateral_offset > config.lateral_offset;
    const bool opposite = r.heading_change_deg > config.heading_deg;
    r.category = opposite ? (other_lane ? RevisitCategory::kOtherLaneOppositeDirection
                                        : RevisitCategory::kSameLaneOppositeDirection)
                          : (other_lane ? RevisitCategory::kOtherLaneSameDirection
                                        : RevisitCategory::kSameLaneSameDirection);
  }
  return out;
}

namespace {

/// e = (t_est - t_true, Log(R_est R_true^T)), the error closurePoseError() measures.
Eigen::Matrix<double, 6, 1> poseErrorVector(const Eigen::Isometry3d& estimate,
                                            const Eigen::Isometry3d& truth) {
  const Eigen::AngleAxisd dr(estimate.linear() * truth.linear().transpose());
  Eigen::Matrix<double, 6, 1> v;
  v.head<3>() = estimate.translation() - truth.translation();
  v.tail<3>() = dr.axis() * dr.angle();
  return v;
}

ClosurePoseError errorOf(const Eigen::Matrix<double, 6, 1>& v) {
  ClosurePoseError e;
  e.translation_m = v.head<3>().norm();
  e.rotation_deg = v.tail<3>().norm() * kDegPerRad;
  e.nees = std::numeric_limits<double>::quiet_NaN();
  return e;
}

}  // namespace

ClosurePoseError closurePoseError(const Eigen::Isometry3d& estimate,
                                  const Eigen::Isometry3d& truth) {
  return errorOf(poseErrorVector(estimate, truth));
}

ClosurePoseError closurePoseError(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth,
                                  const Eigen::Matrix<double, 6, 6>& covariance) {
  const Eigen::Matrix<double, 6, 1> v = poseErrorVector(estimate, truth);
  ClosurePoseError e = errorOf(v);
  const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(covariance);
  if (lu.isInvertible()) e.nees = v.dot(lu.solve(v));
  return e;
}

ClosurePoseSummary summariseClosurePoses(const std::vector<ClosurePoseError>& errors) {
  ClosurePoseSummary s;
  s.accepted = errors.size();
  std::vector<double> t, r;
  double nees_sum = 0.0;
  for (const ClosurePoseError& e : errors) {
    t.push_back(e.translation_m);
    r.push_back(e.rotation_deg);
    const bool wrong = isWrongClosure(e);
    if (wrong) ++s.wrong_2m_10deg;
    if (e.translation_m > kImpreciseTranslationM || e.rotation_deg > kImpreciseRotationDeg)
      ++s.wrong_05m_2deg;
    if (!wrong && std::isfinite(e.nees)) {
      nees_sum += e.nees;
      ++s.nees_count;
    }
  }
  const auto quantiles = [](const std::vector<double>& v) {
    ErrorQuantiles q;
    q.p50 = quantile(v, 0.5);
    q.p95 = quantile(v, 0.95);
    q.max = v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
    return q;
  };
  s.translation_m = quantiles(t);
  s.rotation_deg = quantiles(r);
  s.nees_mean = s.nees_count > 0 ? nees_sum / static_cast<double>(s.nees_count)
                                 : std::numeric_limits<double>::quiet_NaN();
  return s;
}

}  // namespace ilc
