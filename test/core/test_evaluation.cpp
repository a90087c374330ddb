// The evaluation protocol on hand-made cases: ground-truth loops and the exclusion window,
// the precision-recall sweep (Eq. 3) with its false negatives, max F1, recall at 100 %
// precision and at zero wrong transforms, the area under the curve, and the timing
// statistics. Every expected number is worked out by hand in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "intensity_loop_closure/eval/evaluation.h"

namespace ilc {
namespace {

ScanPositions onXAxis(const std::vector<double>& x) {
  ScanPositions p;
  for (const double v : x) p.emplace_back(Eigen::Vector3d(v, 0.0, 0.0));
  return p;
}

QueryRecord candidate(std::size_t query, std::size_t match, double score) {
  QueryRecord r;
  r.query = query;
  r.has_candidate = true;
  r.match = match;
  r.score = score;
  return r;
}

QueryRecord none(std::size_t query) {
  QueryRecord r;
  r.query = query;
  return r;
}

TEST(LoopTruth, ExclusionWindowDisregardsTheRecentScans) {
  // Five scans at one place; window 2: scan i may close a loop with j < i - 2 only.
  const ScanPositions p = onXAxis({0, 0, 0, 0, 0});
  LoopTruthConfig c;
  c.exclusion_window = 2;
  const LoopTruth t = computeLoopTruth(p, c);
  EXPECT_EQ(t.has_loop, (std::vector<bool>{false, false, false, true, true}));
  EXPECT_EQ(t.queries_with_loop, 2U);
  EXPECT_EQ(t.scans_with_position, 5U);
  EXPECT_TRUE(isTrueLoop(p, 3, 0, c));
  EXPECT_FALSE(isTrueLoop(p, 3, 1, c));  // 1 + 2 >= 3: inside the window
  EXPECT_TRUE(isTrueLoop(p, 4, 1, c));
  EXPECT_FALSE(isTrueLoop(p, 4, 2, c));
  EXPECT_FALSE(isTrueLoop(p, 1, 3, c));  // a later scan is never a loop
  EXPECT_EQ(t.nearest_distance[4], 0.0);
  EXPECT_EQ(t.nearest[4], std::optional<std::size_t>(0));  // the first of equals
  EXPECT_EQ(t.nearest_distance[2], std::numeric_limits<double>::infinity());
  EXPECT_FALSE(t.nearest[2].has_value());
  c.exclusion_window = 0;  // j < i: every earlier scan
  EXPECT_EQ(computeLoopTruth(p, c).queries_with_loop, 4U);
  EXPECT_TRUE(isTrueLoop(p, 1, 0, c));
  EXPECT_FALSE(isTrueLoop(p, 1, 1, c));
}

TEST(LoopTruth, DistanceIsInclusiveAndScansWithoutPositionHaveNoLoop) {
  ScanPositions p = onXAxis({0, 100, 5, 105.25, 0});
  p[4].reset();  // no ground truth for the last scan
  LoopTruthConfig c;
  c.exclusion_window = 1;
  c.distance = 5.0;
  const LoopTruth t = computeLoopTruth(p, c);
  // 2 is exactly 5 m from 0 (a loop); 3 is 5.25 m from 1 (not at 5 m).
  EXPECT_EQ(t.has_loop, (std::vector<bool>{false, false, true, false, false}));
  EXPECT_EQ(t.nearest_distance[2], 5.0);
  EXPECT_EQ(t.nearest_distance[3], 5.25);
  EXPECT_EQ(t.scans_with_position, 4U);
  EXPECT_FALSE(isTrueLoop(p, 4, 0, c));  // the query has no position
  c.distance = 10.0;
  EXPECT_EQ(computeLoopTruth(p, c).queries_with_loop, 2U);
  c.distance = 3.0;
  EXPECT_EQ(computeLoopTruth(p, c).queries_with_loop, 0U);
  // A scan without position is never the match either.
  ScanPositions q = onXAxis({0, 50, 0});
  q[0].reset();
  c.distance = 5.0;
  EXPECT_FALSE(computeLoopTruth(q, c).has_loop[2]);
  EXPECT_FALSE(isTrueLoop(q, 2, 0, c));
}

TEST(LoopTruth, RejectsInvalidConfiguration) {
  LoopTruthConfig c;
  c.distance = 0.0;
  EXPECT_THROW(computeLoopTruth(onXAxis({0}), c), std::invalid_argument);
  c.distance = 5.0;
  c.exclusion_window = -1;
  EXPECT_EQ(c.validate().size(), 1U);
  EXPECT_EQ(c.validate()[0], "exclusion_window = -1 is not allowed (scans, >= 0)");
}

// Eight scans, window 1. Places: 0 (x 0), 1 (x 100), 2 (x 200), 3 (x 300), then 4 revisits 0,
// 5 revisits 1, 6 is new (x 500), 7 revisits 2: queries with a loop are 4, 5, 7.
class PrCurveTest : public ::testing::Test {
 protected:
  ScanPositions positions_ = onXAxis({0, 100, 200, 300, 1, 101, 500, 201});
  LoopTruthConfig config_ = [] {
    LoopTruthConfig c;
    c.exclusion_window = 1;
    return c;
  }();
  std::vector<QueryRecord> records_ = {
      none(0),
      none(1),
      none(2),
      none(3),
      candidate(4, 0, 0.9),  // right
      candidate(5, 3, 0.8),  // wrong, and the query had a loop: one FP and one FN
      candidate(6, 1, 0.7),  // wrong, no loop: one FP
      candidate(7, 2, 0.6),  // right
  };
};

TEST_F(PrCurveTest, SweepCountsTruePositivesFalsePositivesAndFalseNegatives) {
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  EXPECT_EQ(curve.queries, 8U);
  EXPECT_EQ(curve.queries_with_loop, 3U);
  EXPECT_EQ(curve.skipped_without_position, 0U);
  ASSERT_EQ(curve.points.size(), 4U);
  const std::vector<double> thresholds = {0.9, 0.8, 0.7, 0.6};
  const std::vector<std::size_t> tp = {1, 1, 1, 2}, fp = {0, 1, 2, 2}, fn = {2, 2, 2, 1};
  const std::vector<double> precision = {1.0, 0.5, 1.0 / 3.0, 0.5};
  const std::vector<double> recall = {1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0};
  // F1 = 2PR/(P+R): 0.5, 0.4, 1/3, 4/7.
  const std::vector<double> f1 = {0.5, 0.4, 1.0 / 3.0, 4.0 / 7.0};
  for (std::size_t k = 0; k < 4; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(curve.points[k].threshold, thresholds[k]);
    EXPECT_EQ(curve.points[k].tp, tp[k]);
    EXPECT_EQ(curve.points[k].fp, fp[k]);
    EXPECT_EQ(curve.points[k].fn, fn[k]);
    EXPECT_DOUBLE_EQ(curve.points[k].precision, precision[k]);
    EXPECT_DOUBLE_EQ(curve.points[k].recall, recall[k]);
    EXPECT_DOUBLE_EQ(curve.points[k].f1, f1[k]);
  }
}

TEST_F(PrCurveTest, SummaryGivesMaxF1RecallAt100PrecisionAndArea) {
  const PrSummary s = summarisePrCurve(computePrCurve(records_, positions_, config_));
  EXPECT_DOUBLE_EQ(s.max_f1, 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(s.precision_at_max_f1, 0.5);
  EXPECT_DOUBLE_EQ(s.recall_at_max_f1, 2.0 / 3.0);
  EXPECT_EQ(s.threshold_at_max_f1, 0.6);
  EXPECT_DOUBLE_EQ(s.recall_at_100_precision, 1.0 / 3.0);
  // (1/3 - 0) * 1 + 0 + 0 + (2/3 - 1/3) * 0.5 = 0.5
  EXPECT_DOUBLE_EQ(s.auc, 0.5);
  EXPECT_EQ(s.queries, 8U);
  EXPECT_EQ(s.queries_with_loop, 3U);
}

TEST_F(PrCurveTest, RecallAtZeroWrongEndsAtTheFirstWrongTransformNotAtTheFirstWrongPlace) {
  // No transform wrong (query 5's and 6's candidates are other places, seen with the right
  // pose): every threshold qualifies, so the recall at zero wrong is the last one, 2/3, while
  // R@100P ends at the first false positive, 1/3.
  PrSummary s = summarisePrCurve(computePrCurve(records_, positions_, config_));
  EXPECT_DOUBLE_EQ(s.recall_at_zero_wrong, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.recall_at_100_precision, 1.0 / 3.0);
  // Query 6's transform (0.7) wrong: the thresholds 0.9 and 0.8 have none (recall 1/3 at
  // both), 0.7 and 0.6 have one.
  records_[6].wrong_pose = true;
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  const std::vector<std::size_t> wrong = {0, 0, 1, 1};
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(curve.points[k].wrong, wrong[k]) << k;
  EXPECT_DOUBLE_EQ(summarisePrCurve(curve).recall_at_zero_wrong, 1.0 / 3.0);
  // Only query 7's (a right place, 0.6) wrong: a right place with a wrong transform is wrong,
  // and zero wrong holds down to 0.7 (recall 1/3).
  records_[6].wrong_pose = false;
  records_[7].wrong_pose = true;
  s = summarisePrCurve(computePrCurve(records_, positions_, config_));
  EXPECT_DOUBLE_EQ(s.recall_at_zero_wrong, 1.0 / 3.0);
}

TEST_F(PrCurveTest, EqualScoresAreAcceptedTogether) {
  records_[5].score = 0.9;  // ties with the right candidate of query 4
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  ASSERT_EQ(curve.points.size(), 3U);
  EXPECT_EQ(curve.points[0].threshold, 0.9);
  EXPECT_EQ(curve.points[0].tp, 1U);
  EXPECT_EQ(curve.points[0].fp, 1U);
  const PrSummary s = summarisePrCurve(curve);
  EXPECT_EQ(s.recall_at_100_precision, 0.0);  // the most confident threshold has an FP
  // Points: (R 1/3, P 1/2), (1/3, 1/3), (2/3, 1/2): area 1/6 + 0 + 1/6.
  EXPECT_DOUBLE_EQ(s.auc, 1.0 / 3.0);
}

TEST_F(PrCurveTest, CandidateInsideTheExclusionWindowIsWrong) {
  // Query 3's neighbour 2 is 100 m away; move it next to 3: still inside the window of 1.
  positions_[2] = Eigen::Vector3d(300.5, 0, 0);
  records_[3] = candidate(3, 2, 0.95);
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  EXPECT_EQ(curve.points[0].threshold, 0.95);
  EXPECT_EQ(curve.points[0].tp, 0U);
  EXPECT_EQ(curve.points[0].fp, 1U);
  // Query 7 revisited scan 2, which has moved away: 7 has no loop now.
  EXPECT_EQ(curve.queries_with_loop, 2U);
}

TEST_F(PrCurveTest, QueriesWithoutPositionAreSkippedAndCandidatesWithoutPositionAreWrong) {
  positions_[7].reset();  // query 7 is not judged
  positions_[0].reset();  // query 4's candidate cannot be confirmed
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  EXPECT_EQ(curve.skipped_without_position, 2U);
  EXPECT_EQ(curve.queries, 6U);
  EXPECT_EQ(curve.queries_with_loop, 1U);  // only 5 (4's place 0 has no position)
  ASSERT_EQ(curve.points.size(), 3U);
  EXPECT_EQ(curve.points.back().tp, 0U);
  EXPECT_EQ(curve.points.back().fp, 3U);
  EXPECT_EQ(curve.points.back().fn, 1U);
  EXPECT_EQ(summarisePrCurve(curve).max_f1, 0.0);
}

TEST_F(PrCurveTest, NoCandidatesOrNoLoopsGiveZeros) {
  std::vector<QueryRecord> empty;
  for (std::size_t i = 0; i < 8; ++i) empty.push_back(none(i));
  const PrCurve curve = computePrCurve(empty, positions_, config_);
  EXPECT_TRUE(curve.points.empty());
  EXPECT_EQ(curve.queries_with_loop, 3U);
  const PrSummary s = summarisePrCurve(curve);
  EXPECT_EQ(s.max_f1, 0.0);
  EXPECT_EQ(s.auc, 0.0);
  EXPECT_EQ(s.recall_at_100_precision, 0.0);
  // All places distinct: no loops, every accepted candidate is an FP, recall is 0.
  const ScanPositions apart = onXAxis({0, 100, 200, 300, 400, 500, 600, 700});
  const PrCurve c2 = computePrCurve(records_, apart, config_);
  EXPECT_EQ(c2.queries_with_loop, 0U);
  EXPECT_EQ(c2.points.back().fp, 4U);
  EXPECT_EQ(c2.points.back().recall, 0.0);
  EXPECT_EQ(summarisePrCurve(c2).max_f1, 0.0);
}

TEST_F(PrCurveTest, GroundTruthDistanceChangesTheAnswer) {
  // Query 6 (x 500) took candidate 1 (x 100): wrong at any distance below 400 m.
  config_.distance = 400.0;
  const PrCurve curve = computePrCurve(records_, positions_, config_);
  // At 400 m: 4 -> 0 right, 5 -> 3 (200 m) right, 6 -> 1 (400 m) right, 7 -> 2 right, and every
  // scan from 2 on has some earlier scan within 400 m outside the window.
  EXPECT_EQ(curve.points.back().tp, 4U);
  EXPECT_EQ(curve.points.back().fp, 0U);
  EXPECT_EQ(curve.queries_with_loop, 6U);
  EXPECT_DOUBLE_EQ(summarisePrCurve(curve).max_f1, 2.0 * (4.0 / 6.0) / (1.0 + 4.0 / 6.0));
}

TEST_F(PrCurveTest, RejectsRecordsOutOfRangeOrTwice) {
  records_.push_back(none(8));
  EXPECT_THROW(computePrCurve(records_, positions_, config_), std::invalid_argument);
  records_.back() = candidate(3, 8, 0.5);
  EXPECT_THROW(computePrCurve(records_, positions_, config_), std::invalid_argument);
  records_.back() = none(2);
  EXPECT_THROW(computePrCurve(records_, positions_, config_), std::invalid_argument);
}

TEST(Timing, QuantilesInterpolateBetweenRanks) {
  EXPECT_EQ(quantile({}, 0.5), 0.0);
  EXPECT_EQ(quantile({5, 1, 3}, 0.5), 3.0);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.95), 3.85);  // position 2.85
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.0), 1.0);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 1.0), 4.0);
  std::vector<double> ms;
  for (int k = 1; k <= 20; ++k) ms.push_back(k);
  const TimingSummary s = summariseTimings(ms);
  EXPECT_EQ(s.count, 20U);
  EXPECT_EQ(s.median, 10.5);
  EXPECT_DOUBLE_EQ(s.p95, 19.05);  // position 18.05
  EXPECT_EQ(s.mean, 10.5);
  EXPECT_EQ(s.max, 20.0);
  EXPECT_EQ(summariseTimings({}).count, 0U);
}

}  // namespace
}  // namespace ilc
