#include "intensity_loop_closure/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "intensity_loop_closure/common/config_problems.h"

namespace ilc {

std::vector<std::string> LoopTruthConfig::validate() const {
  std::vector<std::string> problems;
  if (!(distance > 0.0) || !std::isfinite(distance))
    problems.push_back(describeProblem("gt_distance", distance, "metres, finite and > 0"));
  if (exclusion_window < 0)
    problems.push_back(describeProblem("exclusion_window", exclusion_window, "scans, >= 0"));
  return problems;
}

bool isTrueLoop(const ScanPositions& positions, std::size_t query, std::size_t match,
                const LoopTruthConfig& config) {
  if (query >= positions.size() || match >= positions.size()) return false;
  if (match + static_cast<std::size_t>(config.exclusion_window) >= query) return false;
  const auto& a = positions[query];
  const auto& b = positions[match];
  return a && b && (*a - *b).norm() <= config.distance;
}

LoopTruth computeLoopTruth(const ScanPositions& positions, const LoopTruthConfig& config) {
  throwIfProblems(config.validate(), "ground-truth loop");
  const std::size_t n = positions.size();
  const auto window = static_cast<std::size_t>(config.exclusion_window);
  LoopTruth truth;
  truth.has_loop.assign(n, false);
  truth.nearest_distance.assign(n, std::numeric_limits<double>::infinity());
  truth.nearest.assign(n, std::nullopt);
  for (std::size_t i = 0; i < n; ++i) {
    if (!positions[i]) continue;
    ++truth.scans_with_position;
    double nearest = std::numeric_limits<double>::infinity();
    // Exhaustive: a few thousand scans take milliseconds, and no spatial index can be wrong.
    for (std::size_t j = 0; j + window < i; ++j) {
      if (!positions[j]) continue;
      const double d = (*positions[i] - *positions[j]).norm();
      if (d < nearest) {
        nearest = d;
        truth.nearest[i] = j;
      }
    }
    truth.nearest_distance[i] = nearest;
    if (nearest <= config.distance) {
      truth.has_loop[i] = true;
      ++truth.queries_with_loop;
    }
  }
  return truth;
}

PrCurve computePrCurve(const std::vector<QueryRecord>& records, const ScanPositions& positions,
                       const LoopTruthConfig& config) {
  const LoopTruth truth = computeLoopTruth(positions, config);
  PrCurve curve;
  struct Judged {
    double score;
    bool correct;
    bool wrong_pose;
  };
  std::vector<Judged> accepted;
  std::vector<bool> seen(positions.size(), false);
  for (const QueryRecord& r : records) {
    if (r.query >= positions.size())
      throw std::invalid_argument("query record for scan " + std::to_string(r.query) + " of " +
                                  std::to_string(positions.size()));
    if (r.has_candidate && r.match >= positions.size())
      throw std::invalid_argument("query " + std::to_string(r.query) + " has candidate scan " +
                                  std::to_string(r.match) + " of " +
                                  std::to_string(positions.size()));
    if (seen[r.query])
      throw std::invalid_argument("two query records for scan " + std::to_string(r.query));
    seen[r.query] = true;
    if (!positions[r.query]) {
      ++curve.skipped_without_position;
      continue;
    }
    ++curve.queries;
    if (truth.has_loop[r.query]) ++curve.queries_with_loop;
    if (r.has_candidate) {
      accepted.push_back({r.score, isTrueLoop(positions, r.query, r.match, config), r.wrong_pose});
    }
  }
  std::stable_sort(accepted.begin(), accepted.end(),
                   [](const Judged& a, const Judged& b) { return a.score > b.score; });
  std::size_t tp = 0, fp = 0, wrong = 0;
  for (std::size_t k = 0; k < accepted.size();) {
    // Every candidate with this score is accepted together: one point per distinct score.
    const double threshold = accepted[k].score;
    for (; k < accepted.size() && accepted[k].score == threshold; ++k) {
      if (accepted[k].correct) {
        ++tp;
      } else {
        ++fp;
      }
      if (accepted[k].wrong_pose) ++wrong;
    }
    PrPoint p;
    p.threshold = threshold;
    p.tp = tp;
    p.fp = fp;
    p.wrong = wrong;
    // A correct candidate implies a true loop of its query, so tp <= queries_with_loop.
    p.fn = curve.queries_with_loop - tp;
    p.precision = static_cast<double>(tp) / static_cast<double>(tp + fp);
    p.recall = curve.queries_with_loop == 0
                   ? 0.0
                   : static_cast<double>(tp) / static_cast<double>(curve.queries_with_loop);
    p.f1 = p.precision + p.recall > 0.0 ? 2.0 * p.precision * p.recall / (p.precision + p.recall)
                                        : 0.0;
    curve.points.push_back(p);
  }
  return curve;
}

PrSummary summarisePrCurve(const PrCurve& curve) {
  PrSummary s;
  s.queries = curve.queries;
  s.queries_with_loop = curve.queries_with_loop;
  double previous_recall = 0.0;
  for (const PrPoint& p : curve.points) {
    if (p.f1 > s.max_f1) {
      s.max_f1 = p.f1;
      s.precision_at_max_f1 = p.precision;
      s.recall_at_max_f1 = p.recall;
      s.threshold_at_max_f1 = p.threshold;
    }
    if (p.fp == 0) s.recall_at_100_precision = std::max(s.recall_at_100_precision, p.recall);
    if (p.wrong == 0) s.recall_at_zero_wrong = std::max(s.recall_at_zero_wrong, p.recall);
    s.auc += (p.recall - previous_recall) * p.precision;
    previous_recall = p.recall;
  }
  return s;
}

TimingSummary summariseTimings(const std::vector<double>& milliseconds) {
  TimingSummary s;
  s.count = milliseconds.size();
  if (milliseconds.empty()) return s;
  s.median = quantile(milliseconds, 0.5);
  s.p95 = quantile(milliseconds, 0.95);
  s.mean = std::accumulate(milliseconds.begin(), milliseconds.end(), 0.0) /
           static_cast<double>(milliseconds.size());
  s.max = *std::max_element(milliseconds.begin(), milliseconds.end());
  return s;
}

}  // namespace ilc
