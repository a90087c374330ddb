#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Eigenvalues>

#include "intensity_loop_closure/detector/geometric_verifier.h"
#include "test_poses.h"

namespace ilc {
namespace {

using test::pose;

double angleDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

/// Points like a LiDAR's keypoints (2-40 m around the sensor), their images under @p truth
/// with @p noise metres of noise, and a fraction @p outliers replaced by random points.
void makeCorrespondences(const Eigen::Isometry3d& truth, int n, double outliers, double noise,
                         std::vector<Eigen::Vector3d>& q, std::vector<Eigen::Vector3d>& m,
                         uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> az(-M_PI, M_PI), r(2.0, 40.0), h(-1.8, 6.0), u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, noise);
  q.clear();
  m.clear();
  for (int i = 0; i < n; ++i) {
    const double a = az(rng), d = r(rng);
    const Eigen::Vector3d p(d * std::cos(a), d * std::sin(a), h(rng));
    q.push_back(p);
    if (u(rng) < outliers) {
      const double b = az(rng), e = r(rng);
      m.emplace_back(e * std::cos(b), e * std::sin(b), h(rng));
    } else {
      m.push_back(truth * p + Eigen::Vector3d(g(rng), g(rng), g(rng)));
    }
  }
}

TEST(FitRigid, RecoversAnExactTransform) {
  const Eigen::Isometry3d truth = pose(1.5, -2.0, 0.3, 2.5, 0.1, -0.05);
  std::vector<Eigen::Vector3d> q, m;
  makeCorrespondences(truth, 20, 0.0, 0.0, q, m, 1);
  std::vector<int> all(20);
  for (int i = 0; i < 20; ++i) all[static_cast<std::size_t>(i)] = i;
  const Eigen::Isometry3d t = fitRigid(q, m, all);
  EXPECT_LT((t.translation() - truth.translation()).norm(), 1e-9);
  EXPECT_LT(angleDeg(t, truth), 1e-7);
  EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-12);  // a rotation, never a reflection
}

TEST(GeometricVerifier, RecoversAKnownTransformWithHalfTheCorrespondencesWrong) {
  const GeometricVerifier verifier{VerifierConfig{}};
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    const Eigen::Isometry3d truth = pose(0.3 * seed, -1.0, 0.05, 0.6 * seed - 3.0);
    std::vector<Eigen::Vector3d> q, m;
    makeCorrespondences(truth, 200, 0.5, 0.05, q, m, seed);
    const VerificationResult r = verifier.verify(q, m);
    ASSERT_TRUE(r.accepted) << r.reason;
    EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 0.05) << seed;
    EXPECT_LT(angleDeg(r.transform, truth), 0.5) << seed;
    EXPECT_GT(r.inlier_ratio, 0.4);
    EXPECT_LT(r.inlier_ratio, 0.6);
    EXPECT_NEAR(r.rmse, 0.05 * std::sqrt(3.0), 0.03);
    // The covariance is positive definite and its translation part is small for 100 inliers
    // with 5 cm noise.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(r.covariance);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    // The reported covariance is the fit's plus the floors (0.025 m and 0.14 degrees by
    // default, plus 0.01 m and 0.02 degrees per metre between the two sensors).
    const Eigen::Matrix<double, 6, 6> fit = fitCovariance(r.transform, q, m, r.inlier_indices);
    const double apart = r.transform.translation().norm();
    const double floor_t = std::pow(0.025 + 0.01 * apart, 2.0);
    const double floor_r = std::pow((0.14 + 0.02 * apart) * M_PI / 180.0, 2.0);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r.covariance(k, k), fit(k, k) + floor_t, 1e-12);
      EXPECT_NEAR(r.covariance(k + 3, k + 3), fit(k + 3, k + 3) + floor_r, 1e-12);
    }
    EXPECT_NEAR(r.covariance(0, 5), fit(0, 5), 1e-12);
    EXPECT_LT(fit(0, 0), 1e-3);
  }
  // covariance_scale multiplies the fit's part only.
  VerifierConfig c;
  c.covariance_scale = 4.0;
  c.min_translation_sd = 0.0;
  c.min_rotation_sd = 0.0;
  c.translation_sd_per_m = 0.0;
  c.rotation_sd_per_m = 0.0;
  std::vector<Eigen::Vector3d> q, m;
  makeCorrespondences(pose(1.0, -1.0, 0.05, 0.4), 200, 0.5, 0.05, q, m, 3);
  const VerificationResult r = GeometricVerifier(c).verify(q, m);
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_TRUE(
      r.covariance.isApprox(4.0 * fitCovariance(r.transform, q, m, r.inlier_indices), 1e-9));
}

/// Noise comparable to the inlier distance (as with keypoints' 3D points seen from 2 m away):
/// some true pairs fall outside 0.5 m whatever the transform, and the result must still be
/// about as good as the least-squares fit on the true pairs, not the RANSAC hypothesis of three
/// points.
TEST(GeometricVerifier, RefinesToTheLeastSquaresFitWhenNoiseIsNearTheInlierDistance) {
  const GeometricVerifier verifier{VerifierConfig{}};
  double error = 0.0;
  double oracle_error = 0.0;
  const int runs = 40;
  for (int seed = 1; seed <= runs; ++seed) {
    const Eigen::Isometry3d truth = pose(0.1 * seed, 1.0, 0.0, 0.15 * seed - 3.0);
    std::vector<Eigen::Vector3d> q, m;
    makeCorrespondences(truth, 120, 0.4, 0.18, q, m, static_cast<uint32_t>(100 + seed));
    const VerificationResult r = verifier.verify(q, m);
    ASSERT_TRUE(r.accepted) << r.reason;
    // The oracle: the fit on the pairs that are not outliers (their match is near truth * q).
    std::vector<int> good;
    for (int i = 0; i < static_cast<int>(q.size()); ++i) {
      const auto k = static_cast<std::size_t>(i);
      if ((truth * q[k] - m[k]).norm() < 1.5) good.push_back(i);
    }
    const Eigen::Isometry3d oracle = fitRigid(q, m, good);
    error += (r.transform.translation() - truth.translation()).norm() / runs;
    oracle_error += (oracle.translation() - truth.translation()).norm() / runs;
  }
  std::printf(
      "noise 0.18 m per axis: mean translation error %.4f m (least squares on the true "
      "pairs: %.4f m)\n",
      error, oracle_error);
  // Measured: 0.036 m against 0.031 m; keeping the RANSAC hypothesis whenever the fit loses an
  // inlier (the rule before) gave 0.040 m.
  EXPECT_LT(error, 1.2 * oracle_error);
}

/// Inliers bunched in a small region (one object 20 m away) leave the rotation loose: the
/// covariance says so and the candidate is rejected; the same pairs spread around the sensor
/// determine it and are accepted.
TEST(GeometricVerifier, RejectsAFitThatDoesNotDetermineTheRotation) {
  const Eigen::Isometry3d truth = pose(1.0, 0.5, 0.0, 0.2);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> u(-0.4, 0.4), az(-M_PI, M_PI), r(3.0, 30.0);
  const auto make = [&](bool bunched) {
    std::vector<Eigen::Vector3d> q, m;
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d p =
          bunched ? Eigen::Vector3d(20.0 + u(rng), u(rng), 1.0 + u(rng)) : [&] {
            const double a = az(rng), d = r(rng);
            return Eigen::Vector3d(d * std::cos(a), d * std::sin(a), u(rng));
          }();
      q.push_back(p);
      m.push_back(truth * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    return std::make_pair(q, m);
  };
  VerifierConfig c;
  c.min_sample_spread = 0.1;  // the bunched points are within 0.8 m of each other
  const GeometricVerifier verifier(c);
  const auto [bq, bm] = make(true);
  const VerificationResult loose = verifier.verify(bq, bm);
  EXPECT_FALSE(loose.accepted);
  EXPECT_NE(loose.reason.find("rotation not determined"), std::string::npos) << loose.reason;
  EXPECT_GE(loose.inliers, 30);  // it has the inliers; it is the geometry that fails
  const auto [sq, sm] = make(false);
  const VerificationResult firm = verifier.verify(sq, sm);
  EXPECT_TRUE(firm.accepted) << firm.reason;
  EXPECT_LT(angleDeg(firm.transform, truth), 0.5);
  std::printf("rotation sd: bunched inliers %.2f deg (error %.2f deg), spread %.3f deg\n",
              loose.rotation_sd, angleDeg(loose.transform, truth), firm.rotation_sd);
  // Without the limit the bunched inliers are still caught: they hardly leave a line (second
  // principal spread 0.8 m / sqrt(12) = 0.23 m); without both checks the fit is accepted.
  c.max_rotation_sd = 0.0;
  const VerificationResult line = GeometricVerifier(c).verify(bq, bm);
  EXPECT_FALSE(line.accepted);
  EXPECT_NE(line.reason.find("on a line"), std::string::npos) << line.reason;
  c.min_line_spread = 0.0;
  EXPECT_TRUE(GeometricVerifier(c).verify(bq, bm).accepted);
  c.max_rotation_sd = -1.0;
  EXPECT_THROW(GeometricVerifier{c}, std::invalid_argument);
}

TEST(GeometricVerifier, RejectsUnrelatedCorrespondences) {
  const GeometricVerifier verifier{VerifierConfig{}};
  std::vector<Eigen::Vector3d> q, m;
  makeCorrespondences(pose(0, 0, 0, 0), 200, 1.0, 0.0, q, m, 3);  // all outliers
  const VerificationResult r = verifier.verify(q, m);
  EXPECT_FALSE(r.accepted);
  EXPECT_LT(r.inliers, 15);
  EXPECT_FALSE(r.reason.empty());
  // Too few correspondences at all.
  q.resize(5);
  m.resize(5);
  EXPECT_FALSE(verifier.verify(q, m).accepted);
  EXPECT_THROW(verifier.verify(q, std::vector<Eigen::Vector3d>(4)), std::invalid_argument);
}

TEST(GeometricVerifier, IsDeterministicForASeed) {
  const GeometricVerifier verifier{VerifierConfig{}};
  std::vector<Eigen::Vector3d> q, m;
  makeCorrespondences(pose(2, 1, 0, 1.0), 150, 0.6, 0.05, q, m, 9);
  const VerificationResult a = verifier.verify(q, m), b = verifier.verify(q, m);
  EXPECT_EQ(a.inlier_indices, b.inlier_indices);
  EXPECT_TRUE(a.transform.isApprox(b.transform));
}

/// Swapping the sides (verify(m, q)) must give the same decision and the inverse transform: the
/// pairs are visited in a side-independent order and every test is symmetric.
TEST(GeometricVerifier, SwappingTheSidesGivesTheSameDecisionAndTheInverse) {
  const GeometricVerifier verifier{VerifierConfig{}};
  int accepted = 0, rejected = 0;
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    std::vector<Eigen::Vector3d> q, m;
    // Outlier fractions from 0.5 to 0.94: some accepted, some not.
    const double outliers = 0.5 + 0.04 * static_cast<double>(seed - 1);
    makeCorrespondences(pose(2.5, -1.0, 0.1, 2.6), 90, outliers, 0.08, q, m, seed);
    const VerificationResult ab = verifier.verify(q, m);
    const VerificationResult ba = verifier.verify(m, q);
    EXPECT_EQ(ab.accepted, ba.accepted)
        << "seed " << seed << ": " << ab.reason << " / " << ba.reason;
    EXPECT_EQ(ab.inlier_indices, ba.inlier_indices) << "seed " << seed;
    EXPECT_NEAR(ab.rotation_sd, ba.rotation_sd, 1e-9 * (1.0 + ab.rotation_sd));
    if (ab.inliers >= 3) {
      const Eigen::Isometry3d round_trip = ab.transform * ba.transform;
      EXPECT_LT(round_trip.translation().norm(), 1e-9) << "seed " << seed;
      EXPECT_LT(Eigen::AngleAxisd(round_trip.linear()).angle(), 1e-9) << "seed " << seed;
    }
    (ab.accepted ? accepted : rejected) += 1;
  }
  EXPECT_GT(accepted, 0);  // both outcomes were exercised
  EXPECT_GT(rejected, 0);
}

/// The rotation's determinacy does not depend on the frame: the figure is an eigenvalue, so a
/// fit and its inverse report the same, and it never understates the largest of roll, pitch and
/// yaw of the covariance.
TEST(GeometricVerifier, RotationStdDevIsTheLeastDeterminedAxis) {
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  const double a = 0.5 * M_PI / 180.0, b = 0.1 * M_PI / 180.0;
  // Variance a^2 about (x + y) / sqrt(2), b^2 about the other two axes: diagonal entries are
  // (a^2 + b^2) / 2, below a^2.
  const Eigen::Vector3d u = Eigen::Vector3d(1, 1, 0).normalized();
  const Eigen::Matrix3d rot =
      b * b * Eigen::Matrix3d::Identity() + (a * a - b * b) * u * u.transpose();
  cov.bottomRightCorner<3, 3>() = rot;
  EXPECT_NEAR(rotationStdDevDeg(cov), 0.5, 1e-9);
}

/// Degenerate inlier sets are rejected, each by its own check, after RANSAC found the inliers
/// (each case first asserts that it has them).
TEST(GeometricVerifier, RejectsDegenerateInlierSets) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.03);
  const Eigen::Isometry3d truth = pose(3.0, 0.5, 0.0, M_PI);
  const auto spread = [&](double az0, double az1, double r0, double r1, double z0,
                          double z1) -> Eigen::Vector3d {
    const double a = az0 + (az1 - az0) * u(rng), r = r0 + (r1 - r0) * u(rng);
    return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z0 + (z1 - z0) * u(rng));
  };
  const auto build = [&](const auto& point, const Eigen::Isometry3d& t) {
    std::vector<Eigen::Vector3d> q, m;
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d p = point();
      q.push_back(p);
      m.push_back(t * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    return std::make_pair(q, m);
  };
  VerifierConfig c;
  c.min_sample_spread = 0.2;
  // 1. Points that move with the sensor (0.5-1.8 m away, the same in both scans): the identity.
  {
    const auto [q, m] = build([&] { return spread(-M_PI, M_PI, 0.5, 1.8, -1.0, 1.0); },
                              Eigen::Isometry3d::Identity());
    const VerificationResult r = GeometricVerifier(c).verify(q, m);
    EXPECT_GE(r.inliers, 35);
    EXPECT_FALSE(r.accepted);
    EXPECT_NE(r.reason.find("near the sensor"), std::string::npos) << r.reason;
    EXPECT_DOUBLE_EQ(r.geometry.near_fraction, 1.0);
  }
  // 2. One straight kerb 5 m to the side (the rotation about it is undetermined; with the
  //    rotation check off, the line check says why).
  {
    const auto [q, m] = build(
        [&]() -> Eigen::Vector3d {
          return Eigen::Vector3d(-20.0 + 40.0 * u(rng), 5.0, -1.5) +
                 0.02 * Eigen::Vector3d(u(rng), u(rng), u(rng));
        },
        truth);
    VerifierConfig k = c;
    k.max_rotation_sd = 0.0;
    const VerificationResult r = GeometricVerifier(k).verify(q, m);
    EXPECT_GE(r.inliers, 35);
    EXPECT_FALSE(r.accepted);
    EXPECT_NE(r.reason.find("on a line"), std::string::npos) << r.reason;
    EXPECT_LT(r.geometry.line_spread, 0.3);
  }
  // 3. Road markings only (z = -1.7 m everywhere, 4-25 m around): rejected when a height spread
  //    is required; the same markings with poles (z up to 4 m) are accepted.
  {
    VerifierConfig k = c;
    k.min_height_spread = 0.5;
    const auto [q, m] = build([&] { return spread(-M_PI, M_PI, 4.0, 25.0, -1.7, -1.7); }, truth);
    const VerificationResult r = GeometricVerifier(k).verify(q, m);
    EXPECT_GE(r.inliers, 35);
    EXPECT_FALSE(r.accepted);
    EXPECT_NE(r.reason.find("one height"), std::string::npos) << r.reason;
    const auto [q2, m2] = build([&] { return spread(-M_PI, M_PI, 4.0, 25.0, -1.7, 4.0); }, truth);
    EXPECT_TRUE(GeometricVerifier(k).verify(q2, m2).accepted);
  }
  // 4. Every inlier in one 20 degree sector: rejected when 60 degrees are required.
  {
    VerifierConfig k = c;
    k.min_azimuth_span = 60.0;
    const auto [q, m] =
        build([&] { return spread(0.3, 0.3 + 20.0 * M_PI / 180.0, 5.0, 30.0, -1.5, 5.0); }, truth);
    k.max_rotation_sd = 0.0;
    const VerificationResult r = GeometricVerifier(k).verify(q, m);
    EXPECT_GE(r.inliers, 35);
    EXPECT_FALSE(r.accepted);
    EXPECT_NE(r.reason.find("azimuth sector"), std::string::npos) << r.reason;
  }
}

TEST(InlierGeometry, FiguresByHand) {
  // Four points: azimuths 0, 90, 180 and -90 degrees (largest gap 90: span 270), ranges 1, 3, 3,
  // 3 (one within 2 m: 25 %), heights 0, 0, 1, 2.
  const std::vector<Eigen::Vector3d> p = {{1, 0, 0}, {0, 3, 0}, {-3, 0, 1}, {0, -3, 2}};
  const InlierGeometry g = inlierGeometry(p, {0, 1, 2, 3}, 2.0);
  EXPECT_DOUBLE_EQ(g.near_fraction, 0.25);
  EXPECT_NEAR(g.azimuth_span_deg, 270.0, 1e-9);
  // z sorted 0 0 1 2: 10th percentile at 0.3 -> 0, 90th at 2.7 -> 1 + 0.7 = 1.7.
  EXPECT_NEAR(g.height_spread, 1.7, 1e-12);
  // Collinear points: no second principal direction.
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {5, 5, 5}};
  EXPECT_NEAR(inlierGeometry(line, {0, 1, 2, 3}, 2.0).line_spread, 0.0, 1e-7);
}

TEST(VerifierConfig, ValidateNamesTheParameter) {
  VerifierConfig c;
  c.inlier_distance = -1.0;
  c.min_inliers = 1;
  const auto problems = c.validate();
  ASSERT_EQ(problems.size(), 2U);
  EXPECT_NE(problems[0].find("inlier_distance = -1"), std::string::npos);
  EXPECT_THROW(GeometricVerifier{c}, std::invalid_argument);
}

}  // namespace
}  // namespace ilc
