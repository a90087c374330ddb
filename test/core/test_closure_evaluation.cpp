// Revisit categories and closure pose errors on hand-made poses: every expected number is worked
// out by hand in the comments (a road along x, lanes 3.5 m apart, headings 0 or 180 degrees).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "intensity_loop_closure/eval/closure_evaluation.h"

namespace ilc {
namespace {

Eigen::Isometry3d pose2d(double x, double y, double yaw_deg) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(x, y, 0.0);
  p.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).matrix();
  return p;
}

TEST(RevisitCategories, LaneAndDirectionFromTheNearestEarlierScan) {
  // Scans 0-2 drive east along y = 0. Window 2, distance 5: scan i may revisit scans j < i - 2.
  //  3: (0.5, 0.3) heading 10 deg  -> nearest 0 at 0.58 m, lateral 0.3 m, 10 deg: same/same
  //  4: (1.0, 3.5) heading -5 deg  -> nearest 1 (x = 1) 3.5 m, lateral 3.5: other/same
  //  5: (2.0, 0.5) heading 180 deg -> nearest 2 at 0.5 m: same lane, opposite
  //  6: (0.0, -3.5) heading 175    -> nearest 0 at 3.5 m, lateral 3.5, 175 deg: other/opposite
  //  7: (50, 0) far from all       -> none
  std::vector<std::optional<Eigen::Isometry3d>> poses = {
      pose2d(0, 0, 0),    pose2d(1, 0, 0),     pose2d(2, 0, 0),      pose2d(0.5, 0.3, 10),
      pose2d(1, 3.5, -5), pose2d(2, 0.5, 180), pose2d(0, -3.5, 175), pose2d(50, 0, 0)};
  LoopTruthConfig truth;
  truth.distance = 5.0;
  truth.exclusion_window = 2;
  const std::vector<RevisitInfo> r = classifyRevisits(poses, truth);
  ASSERT_EQ(r.size(), poses.size());
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(r[static_cast<std::size_t>(i)].category, RevisitCategory::kNone);
  EXPECT_EQ(r[3].category, RevisitCategory::kSameLaneSameDirection);
  EXPECT_EQ(*r[3].nearest, 0U);
  EXPECT_NEAR(r[3].lateral_offset, 0.3, 1e-12);
  EXPECT_NEAR(r[3].heading_change_deg, 10.0, 1e-9);
  EXPECT_EQ(r[4].category, RevisitCategory::kOtherLaneSameDirection);
  EXPECT_EQ(*r[4].nearest, 1U);
  EXPECT_NEAR(r[4].distance, 3.5, 1e-12);
  EXPECT_EQ(r[5].category, RevisitCategory::kSameLaneOppositeDirection);
  EXPECT_EQ(*r[5].nearest, 2U);
  EXPECT_NEAR(r[5].heading_change_deg, 180.0, 1e-9);
  EXPECT_EQ(r[6].category, RevisitCategory::kOtherLaneOppositeDirection);
  EXPECT_EQ(*r[6].nearest, 0U);
  EXPECT_NEAR(r[6].heading_change_deg, 175.0, 1e-9);
  EXPECT_EQ(r[7].category, RevisitCategory::kNone);
  EXPECT_FALSE(r[7].nearest.has_value());
}

TEST(RevisitCategories, LateralOffsetIsMeasuredInTheEarlierScansFrame) {
  // The earlier scan heads north (90 deg): a query 3 m east of it is 3 m to its side, one 3 m
  // north of it is straight ahead (lateral 0) whatever the query's own heading.
  std::vector<std::optional<Eigen::Isometry3d>> poses = {pose2d(0, 0, 90), pose2d(3, 0, 90),
                                                         pose2d(0, 3, 0)};
  LoopTruthConfig truth;
  truth.distance = 3.5;
  truth.exclusion_window = 0;
  const std::vector<RevisitInfo> r = classifyRevisits(poses, truth);
  EXPECT_NEAR(r[1].lateral_offset, 3.0, 1e-12);
  EXPECT_EQ(r[1].category, RevisitCategory::kOtherLaneSameDirection);
  EXPECT_EQ(*r[2].nearest, 0U);  // 3 m from scan 0, 4.24 m from scan 1
  EXPECT_NEAR(r[2].lateral_offset, 0.0, 1e-12);
  EXPECT_NEAR(r[2].heading_change_deg, 90.0, 1e-9);
  // 90 deg is not more than the 90 deg threshold: same direction.
  EXPECT_EQ(r[2].category, RevisitCategory::kSameLaneSameDirection);
  RevisitCategoryConfig c;
  c.heading_deg = 89.0;
  c.lateral_offset = 3.5;
  const std::vector<RevisitInfo> r2 = classifyRevisits(poses, truth, c);
  EXPECT_EQ(r2[1].category, RevisitCategory::kSameLaneSameDirection);
  EXPECT_EQ(r2[2].category, RevisitCategory::kSameLaneOppositeDirection);
}

TEST(RevisitCategories, ScansWithoutPoseAndInvalidThresholds) {
  std::vector<std::optional<Eigen::Isometry3d>> poses = {pose2d(0, 0, 0), std::nullopt,
                                                         pose2d(0, 1, 0)};
  LoopTruthConfig truth;
  truth.exclusion_window = 0;
  const std::vector<RevisitInfo> r = classifyRevisits(poses, truth);
  EXPECT_EQ(r[1].category, RevisitCategory::kNone);
  EXPECT_EQ(*r[2].nearest, 0U);
  RevisitCategoryConfig bad;
  bad.heading_deg = 200.0;
  EXPECT_THROW(classifyRevisits(poses, truth, bad), std::invalid_argument);
  EXPECT_EQ(toString(RevisitCategory::kOtherLaneOppositeDirection),
            "other_lane_opposite_direction");
}

TEST(ClosurePoseError, TranslationRotationAndNeesByHand) {
  const Eigen::Isometry3d truth = pose2d(2.0, 1.0, 150.0);
  // 0.3 m off along x, 0.4 m along y (0.5 m), 3 degrees more yaw.
  Eigen::Isometry3d est = pose2d(2.3, 1.4, 153.0);
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity();
  cov(0, 0) = 0.09;  // sigma x 0.3 m: (0.3 / 0.3)^2 = 1
  cov(1, 1) = 0.16;  // sigma y 0.4 m: 1
  const double yaw_sd = 3.0 * M_PI / 180.0;
  cov(5, 5) = yaw_sd * yaw_sd;  // 1
  const ClosurePoseError e = closurePoseError(est, truth, cov);
  EXPECT_NEAR(e.translation_m, 0.5, 1e-12);
  EXPECT_NEAR(e.rotation_deg, 3.0, 1e-9);
  EXPECT_NEAR(e.nees, 3.0, 1e-9);
  // The rotation error is on the left (R_est R_true^T), about the match frame's axes: a roll of
  // the estimate by 2 deg applied on the left appears as 2 deg about x.
  Eigen::Isometry3d rolled = truth;
  rolled.linear() =
      Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).matrix() * truth.linear();
  Eigen::Matrix<double, 6, 6> roll_only = Eigen::Matrix<double, 6, 6>::Identity() * 1e6;
  roll_only(3, 3) = std::pow(1.0 * M_PI / 180.0, 2);  // sigma 1 deg: (2 / 1)^2 = 4
  EXPECT_NEAR(closurePoseError(rolled, truth, roll_only).nees, 4.0, 1e-6);
  EXPECT_TRUE(std::isnan(closurePoseError(est, truth, Eigen::Matrix<double, 6, 6>::Zero()).nees));
  // Without a covariance: the same errors, no NEES.
  const ClosurePoseError bare = closurePoseError(est, truth);
  EXPECT_NEAR(bare.translation_m, 0.5, 1e-12);
  EXPECT_NEAR(bare.rotation_deg, 3.0, 1e-9);
  EXPECT_TRUE(std::isnan(bare.nees));
}

TEST(ClosurePoseError, NeesOfSamplesFromTheCovarianceAveragesSix) {
  // Errors drawn from the covariance itself: the mean of e^T S^-1 e is the dimension, 6
  // (chi-square with 6 degrees of freedom; 4000 samples: standard error sqrt(12 / 4000) = 0.055).
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j)  // metres for x, y, z; a tenth for the angles (radians)
      a(i, j) = (i == j ? 0.05 : 0.01) * (1.0 + 0.1 * i) * (i < 3 ? 1.0 : 0.1);
  const Eigen::Matrix<double, 6, 6> cov = a * a.transpose();
  std::vector<ClosurePoseError> errors;
  const Eigen::Isometry3d truth = pose2d(1.0, -2.0, 30.0);
  for (int k = 0; k < 4000; ++k) {
    Eigen::Matrix<double, 6, 1> z;
    for (int i = 0; i < 6; ++i) z(i) = n01(rng);
    const Eigen::Matrix<double, 6, 1> d = a * z;
    Eigen::Isometry3d est = truth;
    est.translation() += d.head<3>();
    const Eigen::Vector3d w = d.tail<3>();
    est.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).matrix() * truth.linear();
    errors.push_back(closurePoseError(est, truth, cov));
  }
  const ClosurePoseSummary s = summariseClosurePoses(errors);
  EXPECT_EQ(s.nees_count, 4000U);
  EXPECT_NEAR(s.nees_mean, 6.0, 0.25);  // > 4 standard errors
  EXPECT_EQ(s.wrong_2m_10deg, 0U);
}

TEST(ClosurePoseSummary, CountsAndQuantilesByHand) {
  std::vector<ClosurePoseError> e(5);
  // translation: 0.1, 0.2, 0.6 (imprecise), 3.0 (wrong), 0.3; rotation 1, 1, 1, 1, 12 (wrong).
  const double t[] = {0.1, 0.2, 0.6, 3.0, 0.3};
  const double r[] = {1.0, 1.0, 1.0, 1.0, 12.0};
  for (std::size_t i = 0; i < 5; ++i) {
    e[i].translation_m = t[i];
    e[i].rotation_deg = r[i];
    e[i].nees = static_cast<double>(i + 1);  // 1..5
  }
  const ClosurePoseSummary s = summariseClosurePoses(e);
  EXPECT_EQ(s.accepted, 5U);
  EXPECT_EQ(s.wrong_2m_10deg, 2U);  // 3.0 m, and 12 deg
  EXPECT_EQ(s.wrong_05m_2deg, 3U);  // 0.6 m too
  EXPECT_DOUBLE_EQ(s.translation_m.p50, 0.3);
  EXPECT_DOUBLE_EQ(s.translation_m.max, 3.0);
  // p95: position 0.95 * 4 = 3.8 in 0.1 0.2 0.3 0.6 3.0: 0.6 + 0.8 * 2.4 = 2.52.
  EXPECT_NEAR(s.translation_m.p95, 2.52, 1e-12);
  EXPECT_EQ(s.nees_count, 3U);  // the two wrong ones (nees 4, 5) are left out
  EXPECT_DOUBLE_EQ(s.nees_mean, 2.0);
  EXPECT_TRUE(std::isnan(summariseClosurePoses({}).nees_mean));
}

}  // namespace
}  // namespace ilc
