/// Tests of the flow of closures a scan gives a backend (issue 20, item 2): closure_order (the
/// nearest match keyframe or the most inliers first), non-maximum suppression over neighbouring
/// keyframes of one place (place.radius by poses, place.keyframes by ids without them), and the
/// minimum time between two closures to one place (place.min_interval), each counted in
/// closures_suppressed; closures retargeted to the match's neighbour nearest the scan
/// (retarget_radius) and the longest closure returned (max_closure_distance). Real KITTI scans
/// (../shared/data).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "command.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/eval/detector_evaluation.h"
#include "test_data.h"

namespace ilc {
namespace {

using test::poseXYYaw;
using test::seenFrom;

LoopDetectorConfig kittiConfig() {
  LoopDetectorConfig c;
  c.projection = test::sensorPreset("hdl64e");
  c.features = FeatureConfig::paperPreset(ExtractorType::kOrb);
  c.features.vertical_upsample = 2;
  c.exclusion_window = 1;
  c.max_closures_per_scan = 0;  // every accepted closure, unless a test says otherwise
  c.place.radius = 0.0;
  c.retarget_radius = 0.0;  // to the keyframe verification matched
  return c;
}

TEST(ClosureFlow, ValidationNamesTheKeys) {
  LoopDetectorConfig config;
  config.place.radius = -1.0;
  config.place.keyframes = -2;
  EXPECT_EQ(config.validate().size(), 2U);
  config.place = PlaceConfig{};
  config.place.radius = 0.0;
  config.place.min_interval = 2.0;  // no rule says which keyframes are one place
  const std::vector<std::string> problems = config.validate();
  ASSERT_EQ(problems.size(), 1U);
  EXPECT_NE(problems[0].find("place.min_interval"), std::string::npos) << problems[0];
  config.place.keyframes = 3;
  EXPECT_TRUE(config.validate().empty());
  EXPECT_EQ(parseClosureOrder("nearest"), ClosureOrder::kNearest);
  EXPECT_EQ(toString(ClosureOrder::kInliers), "inliers");
  EXPECT_THROW(parseClosureOrder("closest"), std::invalid_argument);
}

TEST(ClosureFlow, OnePlaceIsOneSessionsKeyframesWithinTheRadiusOrTheIds) {
  PlaceConfig place;
  place.radius = 5.0;
  place.keyframes = 2;
  const Eigen::Isometry3d a = poseXYYaw(0, 0, 0), near = poseXYYaw(4, 3, 90),
                          far = poseXYYaw(4, 3.1, 0);
  EXPECT_TRUE(place.samePlace(1, 0, &a, 1, 40, &near));  // 5 m: poses decide, not ids
  EXPECT_FALSE(place.samePlace(1, 0, &a, 1, 1, &far));
  EXPECT_FALSE(place.samePlace(1, 0, &a, 2, 1, &near));   // another session's frame
  EXPECT_TRUE(place.samePlace(1, 7, nullptr, 1, 5, &a));  // a pose missing: ids decide
  EXPECT_FALSE(place.samePlace(1, 7, nullptr, 1, 4, nullptr));
  place.keyframes = 0;
  EXPECT_FALSE(place.samePlace(1, 7, nullptr, 1, 7, nullptr));
}

TEST(ClosureFlow, TheNearestAmongThoseWithEnoughInliers) {
  // Closures (inliers, metres): A (80, 6), B (50, 1), C (30, 0.5).
  ClosureRanking by_inliers;
  by_inliers.most_inliers = 80;
  EXPECT_TRUE(by_inliers.before(80, 6.0, 50, 1.0));
  EXPECT_FALSE(by_inliers.before(50, 1.0, 80, 6.0));
  ClosureRanking nearest{ClosureOrder::kNearest, 0.0, 80};
  EXPECT_TRUE(nearest.before(30, 0.5, 50, 1.0));  // C first: the nearest of all
  EXPECT_TRUE(nearest.before(50, 1.0, 80, 6.0));
  // With half the most inliers (40) required: B first, then A; C (30) after both.
  ClosureRanking half{ClosureOrder::kNearest, 0.5, 80};
  EXPECT_TRUE(half.before(50, 1.0, 80, 6.0));
  EXPECT_TRUE(half.before(80, 6.0, 30, 0.5));
  EXPECT_FALSE(half.before(30, 0.5, 50, 1.0));
  EXPECT_FALSE(half.before(50, 1.0, 50, 1.0));  // a tie
  LoopDetectorConfig config;
  config.nearest_min_inlier_ratio = 1.5;
  ASSERT_EQ(config.validate().size(), 1U);
  EXPECT_NE(config.validate()[0].find("nearest_min_inlier_ratio"), std::string::npos);
}

class ClosureFlowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ILC_SHARED_DATA_OR_SKIP(data);
    place_ = test::loadKittiScan(0);
    others_ = {test::loadKittiRevisitScan(850), test::loadKittiRevisitScan(88)};
  }

  /// Keyframes 0-3: the place seen from 0, 1, 2 and 3 m along x, then keyframes 4 and 5 of two
  /// unrelated places (with or without their poses).
  void build(LoopDetector& detector, bool poses) const {
    for (int i = 0; i < 4; ++i) {
      const Eigen::Isometry3d pose = poseXYYaw(i, 0, 0);
      const DetectionResult r = detector.process(seenFrom(place_, pose).view(), 0.1 * i,
                                                 poses ? std::optional(pose) : std::nullopt);
      ASSERT_TRUE(r.inserted);
    }
    for (std::size_t i = 0; i < others_.size(); ++i) {
      const Eigen::Isometry3d pose = poseXYYaw(100.0 * static_cast<double>(i + 1), 50, 0);
      detector.process(others_[i].view(), 1.0 + static_cast<double>(i),
                       poses ? std::optional(pose) : std::nullopt);
    }
    ASSERT_EQ(detector.size(), 6U);
  }

  /// The place again, from 1.3 m along x, 0.4 m to the side and turned by 20 degrees.
  DetectionResult revisit(LoopDetector& detector, double stamp, bool poses = true,
                          double along = 1.3) const {
    const Eigen::Isometry3d pose = poseXYYaw(along, 0.4, 20.0);
    return detector.process(seenFrom(place_, pose).view(), stamp,
                            poses ? std::optional(pose) : std::nullopt);
  }

  static std::size_t accepted(const DetectionResult& r) {
    std::size_t n = 0;
    for (const LoopCandidate& c : r.candidates) n += c.accepted ? 1 : 0;
    return n;
  }

  PointBuffer place_;
  std::vector<PointBuffer> others_;
};

TEST_F(ClosureFlowTest, TheNearestKeyframeComesFirstWithClosureOrderNearest) {
  LoopDetectorConfig config = kittiConfig();
  LoopDetector by_inliers(config);
  build(by_inliers, true);
  const DetectionResult a = revisit(by_inliers, 10.0);
  // The case this test is about: more than one keyframe of the place accepted.
  ASSERT_GE(a.loop_closures.size(), 2U)
      << "accepted " << accepted(a) << " of " << a.candidates.size();
  for (std::size_t i = 1; i < a.loop_closures.size(); ++i)
    EXPECT_GE(a.loop_closures[i - 1].inliers, a.loop_closures[i].inliers);

  config.closure_order = ClosureOrder::kNearest;
  LoopDetector by_distance(config);
  build(by_distance, true);
  const DetectionResult n = revisit(by_distance, 10.0);
  ASSERT_EQ(n.loop_closures.size(), a.loop_closures.size());  // the same closures, reordered
  for (std::size_t i = 1; i < n.loop_closures.size(); ++i) {
    EXPECT_LE(n.loop_closures[i - 1].transform.translation().norm(),
              n.loop_closures[i].transform.translation().norm());
  }
  // The truth: keyframe 1 (at 1 m) is 0.5 m from the revisit, keyframe 2 0.8 m, the others
  // more. Only if verification accepted keyframe 1 must it come first.
  bool has_1 = false;
  for (const LoopClosure& c : n.loop_closures) has_1 = has_1 || c.match_id == 1;
  const uint64_t nearest = has_1 ? 1 : 2;
  EXPECT_EQ(n.loop_closures[0].match_id, nearest);
  const Eigen::Isometry3d truth =
      poseXYYaw(static_cast<double>(nearest), 0, 0).inverse() * poseXYYaw(1.3, 0.4, 20.0);
  const double error = (n.loop_closures[0].transform.translation() - truth.translation()).norm();
  std::cout << "nearest first: keyframe " << n.loop_closures[0].match_id << " of "
            << n.loop_closures.size() << " closures, translation error " << error
            << " m (bound 0.15 m)\n";
  EXPECT_LT(error, 0.15);
}

TEST_F(ClosureFlowTest, TheEvaluationScoresAQueryByTheClosureTheDetectorReturns) {
  // Two entries that differ in closure_order only; the evaluation's match of the revisit query
  // (scan 6) must be each detector's first closure, and its score that closure's inliers.
  LoopDetectorConfig inliers = kittiConfig();
  // The keypoint-overlap check would reject keyframe 1's texture-less quarter (below); it is
  // not what this test is about.
  inliers.verifier.min_keypoint_overlap = 0.0;
  LoopDetectorConfig nearest = inliers;
  nearest.closure_order = ClosureOrder::kNearest;
  LoopDetectorConfig enough = nearest;  // the nearest with at least 0.9 of the most inliers
  enough.nearest_min_inlier_ratio = 0.9;
  DetectorEvaluation evaluation(inliers.projection,
                                {{"inliers", inliers}, {"nearest", nearest}, {"enough", enough}});
  std::vector<PointBuffer> scans;
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 4; ++i) {
    poses.push_back(poseXYYaw(i, 0, 0));
    scans.push_back(seenFrom(place_, poses.back()));
  }
  // Keyframe 1, the nearest to the revisit, without intensity texture in its front-left quarter:
  // fewer keypoints there, so fewer inliers than keyframe 2 (0.8 m away) has.
  PointBuffer& flat = scans[1];
  for (std::size_t i = 0; i < flat.size(); ++i) {
    if (flat.y[i] > 0.0F && flat.x[i] > 0.0F) flat.intensity[i] = 0.0F;
  }
  for (std::size_t i = 0; i < others_.size(); ++i) {
    poses.push_back(poseXYYaw(100.0 * static_cast<double>(i + 1), 50, 0));
    scans.push_back(others_[i]);
  }
  poses.push_back(poseXYYaw(1.3, 0.4, 20.0));
  scans.push_back(seenFrom(place_, poses.back()));
  for (std::size_t i = 0; i < scans.size(); ++i)
    evaluation.process(scans[i].view(), 0.1 * static_cast<double>(i), poses[i]);
  const QueryOutcome& by_inliers = evaluation.outcomes(0).back();
  const QueryOutcome& by_distance = evaluation.outcomes(1).back();
  ASSERT_TRUE(by_inliers.accepted);
  ASSERT_TRUE(by_distance.accepted);
  ASSERT_GE(by_inliers.closures.size(), 2U);  // more than one keyframe to choose from
  EXPECT_EQ(by_inliers.accepted_match, by_inliers.closures[0].match);
  EXPECT_EQ(by_inliers.inliers, by_inliers.closures[0].closure.inliers);
  EXPECT_EQ(by_distance.accepted_match, by_distance.closures[0].match);
  EXPECT_EQ(by_distance.inliers, by_distance.closures[0].closure.inliers);
  EXPECT_EQ(by_distance.accepted_match, 1U);  // 0.5 m away; the others 0.8 m or more
  std::cout << "first closure: scan " << by_inliers.accepted_match << " by inliers ("
            << by_inliers.inliers << "), scan " << by_distance.accepted_match << " by distance ("
            << by_distance.inliers << ")\n";
  // The two orders choose differently here, so the checks above tell them apart.
  EXPECT_NE(by_inliers.accepted_match, by_distance.accepted_match);
  // Keyframe 1 has too few inliers for a ratio of 0.9: the nearest of those with enough.
  const QueryOutcome& by_enough = evaluation.outcomes(2).back();
  ASSERT_TRUE(by_enough.accepted);
  EXPECT_EQ(by_enough.accepted_match, by_enough.closures[0].match);
  EXPECT_NE(by_enough.accepted_match, 1U);
  EXPECT_GE(by_enough.inliers, 0.9 * by_inliers.inliers);
  for (const AcceptedClosure& c : by_enough.closures) {
    if (c.closure.inliers >= 0.9 * by_inliers.inliers) {
      EXPECT_LE(by_enough.closures[0].closure.transform.translation().norm(),
                c.closure.transform.translation().norm());
    }
  }
}

/// Keyframe 0: the place seen from its origin; keyframes 1-3: unrelated scans that the poses put
/// at (0.8, 0), (1.6, 0) turned by 90 degrees, and (2.2, 0.4). A revisit from (2, 0.3) turned by
/// 10 degrees verifies against keyframe 0 only, 2 m away; its nearest neighbours by the poses
/// are keyframes 3 (0.22 m), 2 (0.5 m) and 1 (1.24 m).
class RetargetTest : public ClosureFlowTest {
 protected:
  static Eigen::Isometry3d keyframePose(int i) {
    const Eigen::Isometry3d poses[] = {poseXYYaw(0, 0, 0), poseXYYaw(0.8, 0, 0),
                                       poseXYYaw(1.6, 0, 90), poseXYYaw(2.2, 0.4, 0)};
    return poses[i];
  }
  static Eigen::Isometry3d queryPose() { return poseXYYaw(2.0, 0.3, 10.0); }

  static LoopDetectorConfig config(double radius, int exclusion_window) {
    LoopDetectorConfig c = kittiConfig();
    c.retarget_radius = radius;
    c.exclusion_window = exclusion_window;
    return c;
  }

  /// The revisit's closures through a detector with @p config; the scan's pose as given with it
  /// is @p reported (default: where it was seen from).
  DetectionResult run(const LoopDetectorConfig& config,
                      const std::optional<Eigen::Isometry3d>& reported = std::nullopt) const {
    LoopDetector detector(config);
    detector.process(seenFrom(place_, keyframePose(0)).view(), 0.0, keyframePose(0));
    for (int i = 1; i < 4; ++i) {
      detector.process(others_[static_cast<std::size_t>(i % 2)].view(), 0.1 * i, keyframePose(i));
    }
    DetectionResult r = detector.process(seenFrom(place_, queryPose()).view(), 1.0,
                                         reported ? *reported : queryPose());
    retargeted_ = detector.status().closures_retargeted;
    return r;
  }

  static std::string reasons(const DetectionResult& r) {
    std::string text;
    for (const LoopCandidate& c : r.candidates) {
      text +=
          std::to_string(c.match_id) + " (" + std::to_string(c.inliers) + "): " + c.reason + "; ";
    }
    return text;
  }

  mutable uint64_t retargeted_ = 0;
};

TEST_F(RetargetTest, AClosureGoesToTheMatchsNeighbourNearestTheScan) {
  const DetectionResult off = run(config(0.0, 0));
  // The case: keyframe 0 alone verifies, from 2 m.
  ASSERT_EQ(off.loop_closures.size(), 1U) << "accepted " << accepted(off) << ": " << reasons(off);
  const LoopClosure& verified = off.loop_closures[0];
  ASSERT_EQ(verified.match_id, 0U);
  EXPECT_FALSE(verified.retargeted);
  EXPECT_EQ(verified.verified_match_id, 0U);
  EXPECT_EQ(retargeted_, 0U);

  const DetectionResult on = run(config(10.0, 0));
  ASSERT_EQ(on.loop_closures.size(), 1U);
  const LoopClosure& c = on.loop_closures[0];
  EXPECT_TRUE(c.retargeted);
  EXPECT_EQ(c.verified_match_id, 0U);
  EXPECT_EQ(c.match_id, 3U);
  EXPECT_EQ(retargeted_, 1U);
  ASSERT_TRUE(c.match_pose.has_value());
  EXPECT_TRUE(c.match_pose->isApprox(keyframePose(3)));
  EXPECT_DOUBLE_EQ(c.match_stamp, 0.3);
  EXPECT_EQ(c.inliers, verified.inliers);  // the same fit, another keyframe's frame
  EXPECT_EQ(c.inlier_pairs, verified.inlier_pairs);
  // The pose against the truth (the poses of the scan and of keyframe 3): the bound of the
  // viewpoint tests, 0.3 m and 2 degrees.
  const Eigen::Isometry3d truth = keyframePose(3).inverse() * queryPose();
  const Eigen::Isometry3d error = truth.inverse() * c.transform;
  const double angle = Eigen::AngleAxisd(error.linear()).angle() * 180.0 / M_PI;
  std::printf("[ measured ] retargeted 0 -> 3: %.3f m from the scan, error %.3f m, %.2f deg\n",
              c.transform.translation().norm(), error.translation().norm(), angle);
  EXPECT_LT(error.translation().norm(), 0.3);
  EXPECT_LT(angle, 2.0);
  // Its covariance: the verified one with both blocks rotated into keyframe 3's frame.
  const Eigen::Matrix3d r = (keyframePose(3).inverse() * keyframePose(0)).linear();
  Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Zero();
  j.block<3, 3>(0, 0) = r;
  j.block<3, 3>(3, 3) = r;
  EXPECT_TRUE(c.covariance.isApprox(j * verified.covariance * j.transpose(), 1e-9));
  // The evaluation scores the closure's keyframe and transform.
  for (const LoopCandidate& candidate : on.candidates) {
    if (!candidate.accepted) continue;
    EXPECT_EQ(candidate.match_id, 0U);
    EXPECT_EQ(candidate.closure_match_id, 3U);
    EXPECT_TRUE(candidate.transform.isApprox(c.transform));
  }
}

TEST_F(RetargetTest, OnlyNeighboursWithinTheRadiusAndBeforeTheExclusionWindow) {
  // Keyframe 3 is the scan before the revisit: an exclusion window of one scan leaves it out,
  // and keyframe 2 is the nearest then; with it turned by 90 degrees, its frame is not the
  // match's either.
  const DetectionResult window = run(config(10.0, 1));
  ASSERT_EQ(window.loop_closures.size(), 1U);
  EXPECT_EQ(window.loop_closures[0].match_id, 2U);
  EXPECT_EQ(window.loop_closures[0].verified_match_id, 0U);
  const Eigen::Isometry3d truth = keyframePose(2).inverse() * queryPose();
  EXPECT_LT((truth.inverse() * window.loop_closures[0].transform).translation().norm(), 0.3);
  // A radius of 1.2 m: keyframe 2 (1.6 m from the match) ends the run of neighbours.
  const DetectionResult near = run(config(1.2, 0));
  ASSERT_EQ(near.loop_closures.size(), 1U);
  EXPECT_EQ(near.loop_closures[0].match_id, 1U);
  // 0.5 m: no neighbour, the closure stays.
  const DetectionResult none = run(config(0.5, 0));
  ASSERT_EQ(none.loop_closures.size(), 1U);
  EXPECT_EQ(none.loop_closures[0].match_id, 0U);
  EXPECT_FALSE(none.loop_closures[0].retargeted);
  LoopDetectorConfig bad = config(-1.0, 0);
  ASSERT_EQ(bad.validate().size(), 1U);
  EXPECT_NE(bad.validate()[0].find("retarget_radius"), std::string::npos);
}

TEST_F(RetargetTest, ClosuresLongerThanTheMaximumAreNotReturnedAfterRetargeting) {
  LoopDetectorConfig gated = config(0.0, 0);
  gated.max_closure_distance = 1.5;
  const DetectionResult off = run(gated);
  // The case: keyframe 0 verified (2 m away) and then refused.
  const LoopCandidate* refused = nullptr;
  for (const LoopCandidate& c : off.candidates) {
    if (c.match_id == 0) refused = &c;
  }
  ASSERT_NE(refused, nullptr);
  EXPECT_GT(refused->inliers, 0);
  EXPECT_FALSE(refused->accepted);
  EXPECT_NE(refused->reason.find("max_closure_distance"), std::string::npos) << refused->reason;
  EXPECT_TRUE(off.loop_closures.empty());
  // Retargeted to keyframe 3 (0.21 m), the same fit passes.
  gated.retarget_radius = 10.0;
  const DetectionResult on = run(gated);
  ASSERT_EQ(on.loop_closures.size(), 1U);
  EXPECT_EQ(on.loop_closures[0].match_id, 3U);
  EXPECT_LT(on.loop_closures[0].transform.translation().norm(), 1.5);
  gated.max_closure_distance = -1.0;
  ASSERT_EQ(gated.validate().size(), 1U);
  EXPECT_NE(gated.validate()[0].find("max_closure_distance"), std::string::npos);
}

TEST_F(RetargetTest, AClosureThePosesContradictIsRefused) {
  // The scan is seen from 2 m of keyframe 0, but the pose it comes with says 30 m further on:
  // after about 32 m of travel odometry_check allows 2 m + 0.1 x 32 m between the closure and
  // the poses' relative pose, and the fit is 30 m from it.
  const Eigen::Isometry3d reported = poseXYYaw(32.0, 0.3, 10.0);
  LoopDetectorConfig checked = config(0.0, 0);
  const DetectionResult r = run(checked, reported);
  const LoopCandidate* refused = nullptr;
  for (const LoopCandidate& c : r.candidates) {
    if (c.match_id == 0) refused = &c;
  }
  ASSERT_NE(refused, nullptr);
  EXPECT_GE(refused->inliers, checked.verifier.min_inliers);  // the fit itself verified
  EXPECT_FALSE(refused->accepted);
  EXPECT_NE(refused->reason.find("odometry_check"), std::string::npos) << refused->reason;
  EXPECT_TRUE(r.loop_closures.empty()) << reasons(r);
  // Off, or with room for the disagreement (2 m + 1.0 x 32 m), the same fit is returned.
  checked.odometry_check.max_drift = 0.0;
  EXPECT_EQ(run(checked, reported).loop_closures.size(), 1U);
  checked.odometry_check.max_drift = 1.0;
  EXPECT_EQ(run(checked, reported).loop_closures.size(), 1U);
  // The true pose: no contradiction (RetargetTest's other cases run with the check on).
  EXPECT_EQ(run(config(0.0, 0)).loop_closures.size(), 1U);
  checked.odometry_check.max_drift = -0.1;
  checked.odometry_check.min_error = -1.0;
  const std::vector<std::string> problems = checked.validate();
  ASSERT_EQ(problems.size(), 2U);
  EXPECT_NE(problems[0].find("odometry_check.max_drift"), std::string::npos);
  EXPECT_NE(problems[1].find("odometry_check.min_error"), std::string::npos);
}

TEST_F(ClosureFlowTest, OneClosurePerPlaceByPosesOrByIds) {
  LoopDetectorConfig config = kittiConfig();
  LoopDetector all(config);
  build(all, true);
  const DetectionResult a = revisit(all, 10.0);
  ASSERT_GE(a.loop_closures.size(), 2U) << "accepted " << accepted(a);
  EXPECT_EQ(a.closures_suppressed, 0U);

  // The four keyframes of the place lie within 3 m: one place, one closure, the first by order.
  config.place.radius = 5.0;
  LoopDetector by_radius(config);
  build(by_radius, true);
  const DetectionResult r = revisit(by_radius, 10.0);
  ASSERT_EQ(r.loop_closures.size(), 1U);
  EXPECT_EQ(r.loop_closures[0].match_id, a.loop_closures[0].match_id);
  EXPECT_EQ(r.closures_suppressed, a.loop_closures.size() - 1);
  EXPECT_EQ(by_radius.status().closures_suppressed, a.loop_closures.size() - 1);
  // Half a metre: keyframes 1 m apart are all places of their own.
  config.place.radius = 0.5;
  LoopDetector tight(config);
  build(tight, true);
  EXPECT_EQ(revisit(tight, 10.0).loop_closures.size(), a.loop_closures.size());

  // Without poses the ids decide: keyframes 0-3 are at most 3 apart.
  config.place.radius = 5.0;
  config.place.keyframes = 3;
  LoopDetector by_ids(config);
  build(by_ids, false);
  const DetectionResult i = revisit(by_ids, 10.0, false);
  ASSERT_GE(accepted(i), 2U);
  EXPECT_EQ(i.loop_closures.size(), 1U);
  EXPECT_EQ(i.closures_suppressed, accepted(i) - 1);
}

/// Issue 20, item 5: a closure says in which frame its match keyframe was recorded and where
/// both keyframes were, also for a match stored by an earlier run and for a handed-on closure.
TEST_F(ClosureFlowTest, ClosuresCarryTheKeyframesPosesAndFrameAcrossARestart) {
  LoopDetectorConfig config = kittiConfig();
  config.max_closures_per_scan = 1;
  config.database_dir = test::makeTempDir("ilc_closure_poses");
  {
    LoopDetector first(config);
    first.setFrameId("velodyne");
    build(first, true);
    EXPECT_EQ(first.keyframe(2).frame_id, "velodyne");
  }
  config.keyframe.min_distance = 3.0;
  config.keyframe.max_closures = 0;  // the keyframe's own closure does not use up the hand-on
  LoopDetector second(config);       // session 2, from the database
  ASSERT_EQ(second.size(), 6U);
  EXPECT_EQ(second.keyframe(1).frame_id, "velodyne");
  ASSERT_TRUE(second.keyframe(1).pose.has_value());
  second.setFrameId("os_sensor");
  const Eigen::Isometry3d at = poseXYYaw(1.3, 0.4, 20.0);
  const DetectionResult r = revisit(second, 10.0);
  ASSERT_TRUE(r.keyframe);  // the first scan of a session
  ASSERT_EQ(r.loop_closures.size(), 1U) << "accepted " << accepted(r);
  const LoopClosure& c = r.loop_closures[0];
  ASSERT_LT(c.match_id, 4U);  // a keyframe of the place
  EXPECT_EQ(c.match_session, 1U);
  EXPECT_EQ(c.query_session, 2U);
  EXPECT_EQ(c.match_frame_id, "velodyne");
  ASSERT_TRUE(c.match_pose.has_value());
  ASSERT_TRUE(c.query_pose.has_value());
  EXPECT_TRUE(c.match_pose->isApprox(poseXYYaw(static_cast<double>(c.match_id), 0, 0), 1e-9));
  EXPECT_TRUE(c.query_pose->isApprox(at, 1e-9));
  // The two poses and the verified transform agree (the poses are the truth here).
  const Eigen::Isometry3d relative = c.match_pose->inverse() * *c.query_pose;
  const double error = (relative.translation() - c.transform.translation()).norm();
  std::cout << "closure to keyframe " << c.match_id << ": transform vs the poses' " << error
            << " m (bound 0.15 m)\n";
  EXPECT_LT(error, 0.15);
  EXPECT_EQ(second.keyframe(r.keyframe_id).frame_id, "os_sensor");

  // 0.5 m on, not a keyframe: the closure is handed on to the revisit's keyframe, and so is its
  // query pose.
  const DetectionResult h = revisit(second, 10.1, true, 1.8);
  ASSERT_FALSE(h.keyframe);
  ASSERT_EQ(h.loop_closures.size(), 1U) << "accepted " << accepted(h);
  EXPECT_TRUE(h.loop_closures[0].handed_on);
  EXPECT_EQ(h.loop_closures[0].query_id, r.keyframe_id);
  ASSERT_TRUE(h.loop_closures[0].query_pose.has_value());
  EXPECT_TRUE(h.loop_closures[0].query_pose->isApprox(at, 1e-9));
  EXPECT_EQ(h.loop_closures[0].match_frame_id, "velodyne");

  // Without poses, none is claimed.
  LoopDetectorConfig memory = kittiConfig();
  memory.max_closures_per_scan = 1;
  LoopDetector bare(memory);
  build(bare, false);
  const DetectionResult b = revisit(bare, 10.0, false);
  ASSERT_EQ(b.loop_closures.size(), 1U);
  EXPECT_FALSE(b.loop_closures[0].query_pose.has_value());
  EXPECT_FALSE(b.loop_closures[0].match_pose.has_value());
  EXPECT_EQ(b.loop_closures[0].match_frame_id, "");
}

/// Issue 20, item 6: the thresholds a running detector takes (the nodelet's dynamic_reconfigure).
TEST_F(ClosureFlowTest, ThresholdsChangeWhileTheDetectorRuns) {
  LoopDetector detector(kittiConfig());
  build(detector, true);
  const DetectionResult before = revisit(detector, 10.0);
  ASSERT_GE(before.candidates.size(), 3U);
  ASSERT_GE(before.loop_closures.size(), 2U) << "accepted " << accepted(before);

  RuntimeThresholds t = detector.thresholds();
  EXPECT_EQ(t.min_inliers, 20);
  EXPECT_EQ(t.bev_min_accept_inliers, 40);
  EXPECT_EQ(t.top_k, 5);
  EXPECT_EQ(t.max_closures_per_scan, 0);
  // More inliers than any candidate has pairs: the candidates reach verification and fail it.
  t.min_inliers = 1000;
  detector.setThresholds(t);
  const DetectionResult strict = revisit(detector, 11.0);
  ASSERT_EQ(strict.candidates.size(), before.candidates.size());
  EXPECT_TRUE(strict.loop_closures.empty());
  for (const LoopCandidate& c : strict.candidates) {
    EXPECT_FALSE(c.accepted);
    EXPECT_NE(c.reason.find("too few"), std::string::npos) << c.reason;
  }
  // Back, with one candidate and one closure per scan.
  t.min_inliers = 20;
  t.top_k = 1;
  t.max_closures_per_scan = 1;
  detector.setThresholds(t);
  const DetectionResult one = revisit(detector, 12.0);
  EXPECT_EQ(one.candidates.size(), 1U);
  EXPECT_EQ(one.loop_closures.size(), 1U);
  // A retrieval score no candidate reaches (from a pose no keyframe has): nothing to verify.
  ASSERT_FALSE(revisit(detector, 13.0, true, 2.5).candidates.empty());
  t.min_score = 0.99;
  detector.setThresholds(t);
  EXPECT_TRUE(revisit(detector, 14.0, true, 2.6).candidates.empty());
  // A bad value is refused by name and changes nothing.
  RuntimeThresholds bad = detector.thresholds();
  bad.top_k = 0;
  try {
    detector.setThresholds(bad);
    ADD_FAILURE() << "top_k 0 was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("top_k"), std::string::npos) << e.what();
  }
  EXPECT_EQ(detector.thresholds().top_k, 1);
  EXPECT_EQ(detector.thresholds().min_score, 0.99);
}

TEST_F(ClosureFlowTest, AMinimumTimeBetweenTwoClosuresToOnePlace) {
  LoopDetectorConfig config = kittiConfig();
  config.max_closures_per_scan = 1;
  config.place.radius = 5.0;
  config.place.min_interval = 1.0;
  LoopDetector detector(config);
  build(detector, true);
  // Revisits at 10, 10.5, 10.9 and 11.1 s (each a keyframe, found by the next ones too: within
  // 5 m of the place, so one place with it). Returned: 10 s, then 11.1 s, more than 1 s after
  // the last one returned.
  std::vector<std::size_t> returned, suppressed, found;
  for (const double stamp : {10.0, 10.5, 10.9, 11.1}) {
    const DetectionResult r = revisit(detector, stamp, true, 1.3 + (stamp - 10.0));
    returned.push_back(r.loop_closures.size());
    suppressed.push_back(r.closures_suppressed);
    found.push_back(accepted(r));
  }
  for (std::size_t k = 0; k < found.size(); ++k) ASSERT_GE(found[k], 1U) << "revisit " << k;
  EXPECT_EQ(returned, (std::vector<std::size_t>{1, 0, 0, 1}));
  for (const std::size_t k : {std::size_t{1}, std::size_t{2}})
    EXPECT_EQ(suppressed[k], found[k]) << "revisit " << k;
  // A bag played again (the clock goes back): nothing remembered is in the way.
  const DetectionResult again = revisit(detector, 10.2);
  EXPECT_EQ(again.loop_closures.size(), 1U);
}

}  // namespace
}  // namespace ilc
