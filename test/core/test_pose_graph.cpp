#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "intensity_loop_closure/backend/pose_graph.h"
#include "intensity_loop_closure/eval/trajectory_error.h"
#include "test_poses.h"

namespace ilc {
namespace {

using test::pose;

/// The rotation vector Log(R).
Eigen::Vector3d logRotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

/// (x, y, z, roll, pitch, yaw) covariance with one standard deviation for the translation
/// (metres) and one for the rotation (radians).
Covariance6 diagonal(double translation_sd, double rotation_sd) {
  Covariance6 c = Covariance6::Zero();
  c.diagonal().head<3>().setConstant(translation_sd * translation_sd);
  c.diagonal().tail<3>().setConstant(rotation_sd * rotation_sd);
  return c;
}

/// Applies an error in the edge convention of pose_graph.h: R' = Exp(dtheta) R, t' = t + dt.
Eigen::Isometry3d perturb(const Eigen::Isometry3d& t, const Eigen::Vector3d& dt,
                          const Eigen::Vector3d& dtheta) {
  Eigen::Isometry3d out = t;
  out.translation() += dt;
  if (dtheta.norm() > 0.0) {
    out.linear() =
        Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()).toRotationMatrix() * t.linear();
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// A square drive: 4 sides x 10 m, a keyframe every metre, driven twice (80 keyframes; keyframe
// k + 40 revisits keyframe k, 0.4 m to the left and 3 degrees turned, so that the loop
// transforms are not the identity).
//
// Odometry: the model given to the graph is OdometryNoise{0.05 m, 0.02 rad per sqrt(m)}; the
// odometry actually measured has a yaw bias of 0.01 rad per metre (half the model's standard
// deviation per edge: a drift the model admits) and Gaussian noise of 0.02 m and 0.003 rad per
// metre on every axis (seeded). After one lap the heading is ~0.4 rad off and the positions
// metres off.
//
// Loop closures: the true relative pose of (k, k + 40) with the covariance a verifier reports
// for a good fit: 5 cm and 0.005 rad (0.3 degrees) standard deviation.
// ---------------------------------------------------------------------------------------------
constexpr int kLap = 40;
constexpr int kPoses = 2 * kLap;
constexpr double kYawBias = 0.01;           // radians per metre
constexpr double kTranslationNoise = 0.02;  // metres per metre
constexpr double kRotationNoise = 0.003;    // radians per metre
const OdometryNoise kOdometryModel{0.05, 0.02, 0.1};
const Covariance6 kLoopCovariance = diagonal(0.05, 0.005);

struct Drive {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<Eigen::Isometry3d> odometry;  // integrated measured motions, odometry[0] = truth[0]
};

Drive squareDrive(uint32_t seed) {
  Drive d;
  for (int k = 0; k < kPoses; ++k) {
    const int s = k % kLap;  // metres along the perimeter
    const int side = s / 10;
    const double along = s % 10;
    const double corners[4][2] = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
    const double yaw = side * M_PI / 2.0;
    Eigen::Isometry3d t = pose(corners[side][0] + along * std::cos(yaw),
                               corners[side][1] + along * std::sin(yaw), 0.0, yaw);
    if (k >= kLap) t = t * pose(0.0, 0.4, 0.0, 0.05);
    d.truth.push_back(t);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> tn(0.0, kTranslationNoise), rn(0.0, kRotationNoise);
  d.odometry.push_back(d.truth[0]);
  for (std::size_t k = 1; k < d.truth.size(); ++k) {
    const Eigen::Isometry3d motion = d.truth[k - 1].inverse() * d.truth[k];
    const Eigen::Vector3d dt(tn(rng), tn(rng), tn(rng));
    const Eigen::Vector3d dtheta(rn(rng), rn(rng), kYawBias + rn(rng));
    d.odometry.push_back(d.odometry.back() * perturb(motion, dt, dtheta));
  }
  return d;
}

struct Outlier {
  std::size_t match, query;
  Eigen::Isometry3d transform;
};

/// @p count wrong closures: a lap-2 keyframe paired with a lap-1 keyframe at least 6 m from its
/// true match, with a small transform (what perceptual aliasing produces) and a confident
/// covariance (2 cm, 0.002 rad).
std::vector<Outlier> wrongClosures(const Drive& d, int count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> query(kLap + 2, kPoses - 1), match(0, kLap - 1);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  std::vector<Outlier> out;
  while (static_cast<int>(out.size()) < count) {
    const int q = query(rng), m = match(rng);
    const double apart = (d.truth[static_cast<std::size_t>(q)].translation() -
                          d.truth[static_cast<std::size_t>(m)].translation())
                             .norm();
    if (apart < 6.0) continue;
    out.push_back({static_cast<std::size_t>(m), static_cast<std::size_t>(q),
                   pose(offset(rng), offset(rng), 0.0, 0.2 * offset(rng))});
  }
  return out;
}
const Covariance6 kOutlierCovariance = diagonal(0.02, 0.002);

struct DriveResult {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<LoopEdgeState> correct;  // states of the correct closures
  std::vector<LoopEdgeState> wrong;    // states of the wrong closures
  PoseGraphSummary last;
};

/// Runs the drive as a robot would: a node and an odometry edge per keyframe; on lap 2 the
/// closure (k - 40, k) and any wrong closure of keyframe k, then optimise().
DriveResult runDrive(const Drive& d, const std::vector<Outlier>& outliers,
                     const PoseGraphConfig& config) {
  PoseGraph graph(config);
  std::vector<std::size_t> correct_ids, wrong_ids;
  DriveResult r;
  for (std::size_t k = 0; k < d.odometry.size(); ++k) {
    EXPECT_EQ(graph.addPose(d.odometry[k]), k);
    if (k > 0) {
      const Eigen::Isometry3d motion = d.odometry[k - 1].inverse() * d.odometry[k];
      graph.addOdometryEdge(k - 1, k, odometryCovariance(motion, kOdometryModel));
    }
    if (k < kLap) continue;
    const std::size_t match = k - kLap;
    correct_ids.push_back(
        graph.addLoopEdge(match, k, d.truth[match].inverse() * d.truth[k], kLoopCovariance));
    for (const Outlier& o : outliers) {
      if (o.query == k) {
        wrong_ids.push_back(graph.addLoopEdge(o.match, o.query, o.transform, kOutlierCovariance));
      }
    }
    r.last = graph.optimise();
  }
  r.poses = graph.poses();
  for (std::size_t id : correct_ids) r.correct.push_back(graph.loopEdge(id));
  for (std::size_t id : wrong_ids) r.wrong.push_back(graph.loopEdge(id));
  return r;
}

double ate(const std::vector<Eigen::Isometry3d>& estimate, const Drive& d) {
  return absoluteTrajectoryError(estimate, d.truth).rmse;
}

double largestDistance(const std::vector<Eigen::Isometry3d>& a,
                       const std::vector<Eigen::Isometry3d>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    m = std::max(m, (a[i].translation() - b[i].translation()).norm());
  }
  return m;
}

// Bound for the optimised drive: with exact closures what is left is the odometry noise inside
// the closed 40 m ring, seen twice. A random walk of 2 cm per metre tied down at both ends
// (a Brownian bridge) has a standard deviation of 2 cm * sqrt(40 / 4) = 6.3 cm at the far side,
// / sqrt(2) for two laps = 4.5 cm; the heading noise (3 mrad per metre, same bridge: 6.7 mrad)
// over the ~5 m from the square's centre adds about 3.4 cm. So ~6 cm at worst, less in RMS over
// the ring: 0.1 m has room for the seed's luck and is still 1/20 of the odometry's error.
constexpr double kAteGoal = 0.1;  // metres

TEST(PoseGraph, SquareDriveTwiceWithDriftingOdometryIsCorrectedByTheLoopClosures) {
  const Drive d = squareDrive(7);
  const double odometry_ate = ate(d.odometry, d);
  std::printf("odometry ATE %.3f m\n", odometry_ate);  // measured 1.318 m
  // The case is worth closing: the odometry alone is more than ten times the goal off (its
  // heading is 0.8 rad off at the end; the rigid alignment of the ATE hides part of that).
  ASSERT_GT(odometry_ate, 10.0 * kAteGoal);

  const DriveResult r = runDrive(d, {}, PoseGraphConfig{});
  const double optimised_ate = ate(r.poses, d);
  std::printf("optimised ATE %.4f m, %d iterations in the last update\n", optimised_ate,
              r.last.iterations);  // measured 0.0398 m (local updates), 0.0385 m (full solves)
  EXPECT_LT(optimised_ate, kAteGoal);
  EXPECT_TRUE(r.last.converged) << r.last.report;
  EXPECT_EQ(r.last.loop_edges, static_cast<std::size_t>(kLap));
  // Correct closures that agree with the solution keep their weight: under the chi^2 model
  // 5 % (2 of 40) would exceed the loss scale; exact closures should do better.
  int downweighted = 0;
  for (const LoopEdgeState& s : r.correct) downweighted += s.downweighted ? 1 : 0;
  EXPECT_LE(downweighted, 2);
  EXPECT_EQ(r.last.loop_edges_downweighted, static_cast<std::size_t>(downweighted));

  // The same graph solved once at the end (cold, from odometry) reaches the same solution.
  PoseGraph batch;
  for (std::size_t k = 0; k < d.odometry.size(); ++k) {
    batch.addPose(d.odometry[k]);
    if (k > 0) {
      batch.addOdometryEdge(
          k - 1, k,
          odometryCovariance(d.odometry[k - 1].inverse() * d.odometry[k], kOdometryModel));
    }
    if (k >= kLap) {
      batch.addLoopEdge(k - kLap, k, d.truth[k - kLap].inverse() * d.truth[k], kLoopCovariance);
    }
  }
  const PoseGraphSummary s = batch.optimise();
  EXPECT_TRUE(s.converged) << s.report;
  EXPECT_LT(s.final_cost, s.initial_cost);
  EXPECT_EQ(s.free_nodes, static_cast<std::size_t>(kPoses - 1));  // the first solve is full
  // The incremental run made local updates (the default), which hold the oldest nodes: it is
  // within the goal but not the full solution (measured: up to 0.154 m apart at single nodes).
  std::printf("local updates vs full solve: %.3f m at most\n",
              largestDistance(batch.poses(), r.poses));
  // A full solve from there reaches the batch solution: two minima of the same cost, apart by
  // the solver's function_tolerance only.
  const DriveResult full = [&] {
    PoseGraphConfig c;
    c.local_update = false;
    return runDrive(d, {}, c);
  }();
  EXPECT_LT(ate(full.poses, d), kAteGoal);
  EXPECT_LT(largestDistance(batch.poses(), full.poses), 0.01);
}

TEST(PoseGraph, ALocalUpdateMovesOnlyTheNodesFromTheMarginBeforeTheClosuresMatch) {
  // A 200 m straight drive whose odometry underestimates each metre by 1 cm; one closure
  // 50 -> 199 with the true relative pose (149 m, odometry says 147.5). Least squares: the
  // closure is what moves the nodes here (Cauchy would weigh the 3 m against the odometry).
  PoseGraphConfig config;
  config.loop_loss = RobustLoss::kNone;
  config.local_margin = 20;
  PoseGraph graph(config);
  for (int i = 0; i < 200; ++i) {
    const std::size_t k = graph.addPose(pose(0.99 * i, 0.0, 0.0, 0.0));
    if (k > 0) graph.addOdometryEdge(k - 1, k, diagonal(0.02, 0.002));
  }
  graph.addLoopEdge(0, 10, pose(10.0, 0.0, 0.0, 0.0), diagonal(0.02, 0.002));
  const PoseGraphSummary first = graph.optimise();
  EXPECT_EQ(first.free_nodes, 199u);  // the first solve is full
  const std::vector<Eigen::Isometry3d> before = graph.poses();
  graph.addLoopEdge(50, 199, pose(149.0, 0.0, 0.0, 0.0), diagonal(0.02, 0.002));
  const PoseGraphSummary local = graph.optimise();
  // Free: nodes 30 (= 50 - 20) to 199.
  EXPECT_EQ(local.free_nodes, 170u);
  for (std::size_t i = 0; i < 30; ++i) {
    EXPECT_EQ(graph.pose(i).translation(), before[i].translation()) << i;  // held: unchanged
  }
  EXPECT_GT(graph.pose(199).translation().x() - before[199].translation().x(), 1.0);
  // optimiseAll() frees every node but the first.
  const PoseGraphSummary all = graph.optimiseAll();
  EXPECT_EQ(all.free_nodes, 199u);
  EXPECT_TRUE(all.converged) << all.report;
  // Nothing new: a local update re-solves only the newest margin.
  EXPECT_EQ(graph.optimise().free_nodes, 21u);
}

TEST(PoseGraph, WrongClosuresAreDownweightedByTheRobustLossAndDamageTheMapWithout) {
  const Drive d = squareDrive(7);
  const std::vector<Outlier> outliers = wrongClosures(d, 10, 99);
  const double odometry_ate = ate(d.odometry, d);
  // Full solves: the property tested is the cost function's. (Local updates hold different
  // nodes when a wrong closure reaches further back, which adds their own approximation.)
  PoseGraphConfig config;
  config.local_update = false;
  const DriveResult clean = runDrive(d, {}, config);
  const DriveResult robust = runDrive(d, outliers, config);
  PoseGraphConfig plain = config;
  plain.loop_loss = RobustLoss::kNone;
  const DriveResult damaged = runDrive(d, outliers, plain);
  const double robust_ate = ate(robust.poses, d), damaged_ate = ate(damaged.poses, d);
  std::printf("ATE: odometry %.3f, clean %.4f, 10 wrong + Cauchy %.4f, 10 wrong + none %.3f m\n",
              odometry_ate, ate(clean.poses, d), robust_ate, damaged_ate);
  // measured: 1.318, 0.0385, 0.0378, 5.537 m; over seeds 1-12 Cauchy 0.028-0.055 m, the
  // largest node distance to the clean solution 0.024-0.088 m, none 5.0-5.6 m

  ASSERT_EQ(robust.wrong.size(), 10u);
  // Every wrong closure reached the graph with a residual far outside its covariance.
  for (const LoopEdgeState& s : robust.wrong) {
    EXPECT_TRUE(s.downweighted) << s.match << " -> " << s.query << ": " << s.whitened_residual;
    EXPECT_GT(s.whitened_residual, 10.0 * PoseGraphConfig{}.loss_scale);
  }
  int correct_downweighted = 0;
  for (const LoopEdgeState& s : robust.correct) correct_downweighted += s.downweighted ? 1 : 0;
  EXPECT_LE(correct_downweighted, 2);  // as without the wrong ones (chi^2 95 %: 2 of 40)
  EXPECT_EQ(robust.last.loop_edges_downweighted,
            static_cast<std::size_t>(correct_downweighted) + 10u);

  // Not worse than odometry, and as good as the goal for the clean drive.
  EXPECT_LT(robust_ate, odometry_ate);
  EXPECT_LT(robust_ate, kAteGoal);
  // Close to the outlier-free solution: a downweighted wrong closure still pulls with the
  // Cauchy loss's bounded influence; 0.1 m is the same goal as for the map itself.
  EXPECT_LT(largestDistance(robust.poses, clean.poses), kAteGoal);

  // Without a loss the ten confident wrong closures fold the map: many times the goal.
  EXPECT_GT(damaged_ate, 5.0 * kAteGoal);
  EXPECT_EQ(damaged.last.loop_edges_downweighted, 0u);  // no loss: every weight is 1
}

TEST(PoseGraph, HuberIsNotEnoughForConfidentWrongClosures) {
  // Why Cauchy is the default: Huber's weight c / r only caps a wrong closure's pull at c
  // standard deviations of its (small) covariance, so ten confident wrong closures still fold
  // the map, where Cauchy's pull falls as 1 / r and they are left out.
  const Drive d = squareDrive(7);
  const std::vector<Outlier> outliers = wrongClosures(d, 10, 99);
  PoseGraphConfig huber;
  huber.loop_loss = RobustLoss::kHuber;
  const DriveResult h = runDrive(d, outliers, huber);
  const DriveResult c = runDrive(d, outliers, PoseGraphConfig{});
  const double huber_ate = ate(h.poses, d), cauchy_ate = ate(c.poses, d);
  std::printf("ATE with 10 wrong closures: Huber %.3f m, Cauchy %.4f m\n", huber_ate,
              cauchy_ate);  // measured 4.800 m, 0.0395 m
  EXPECT_LT(cauchy_ate, kAteGoal);
  EXPECT_GT(huber_ate, 5.0 * kAteGoal);
}

TEST(PoseGraph, ALoopEdgePlacesTheQueryAtTheMatchTimesTheTransform) {
  // p_match = T * p_query, so the query's pose is T_world_match * T; a non-symmetric T
  // (translation and yaw and pitch) tells this from T^-1 and from T * T_world_match.
  const Eigen::Isometry3d match_pose = pose(5.0, -2.0, 0.3, 1.2, 0.05, -0.02);
  const Eigen::Isometry3d t = pose(3.0, 1.0, 0.5, 0.7, 0.1);
  for (const RobustLoss loss : {RobustLoss::kNone, RobustLoss::kCauchy}) {
    PoseGraphConfig config;
    config.loop_loss = loss;
    PoseGraph graph(config);
    graph.addPose(match_pose);
    graph.addPose(pose(0.0, 0.0, 0.0, 0.0));  // a start far from the answer
    const std::size_t id = graph.addLoopEdge(0, 1, t, kLoopCovariance);
    EXPECT_EQ(id, 0u);
    const PoseGraphSummary s = graph.optimise();
    EXPECT_TRUE(s.converged) << s.report;
    const Eigen::Isometry3d expected = match_pose * t;
    EXPECT_LT((graph.pose(1).translation() - expected.translation()).norm(), 1e-6)
        << toString(loss);
    EXPECT_LT(logRotation(graph.pose(1).linear() * expected.linear().transpose()).norm(), 1e-6);
    const LoopEdgeState state = graph.loopEdge(id);
    EXPECT_EQ(state.match, 0u);
    EXPECT_EQ(state.query, 1u);
    EXPECT_LT(state.whitened_residual, 1e-4);
    EXPECT_NEAR(state.weight, 1.0, 1e-6);
  }
  // The other way round: node 1 as the match puts node 1 at node 0 * T^-1.
  PoseGraph graph;
  graph.addPose(match_pose);
  graph.addPose(pose(0.0, 0.0, 0.0, 0.0));
  graph.addLoopEdge(1, 0, t, kLoopCovariance);
  graph.optimise();
  const Eigen::Isometry3d expected = match_pose * t.inverse();
  EXPECT_LT((graph.pose(1).translation() - expected.translation()).norm(), 1e-6);
  EXPECT_LT(logRotation(graph.pose(1).linear() * expected.linear().transpose()).norm(), 1e-6);
}

TEST(PoseGraph, TwoEdgesThatDisagreeMeetWhereTheirInformationWeighsThem) {
  // Edge A: node 1 at x = 0, yaw = 0 with covariance C; edge B: x = 1 m, yaw = 0.1 rad with
  // 100 C. Least squares (no loss) puts node 1 at the information-weighted mean:
  // x = (0 * 100 + 1 * 1) / 101 m, yaw = 0.1 / 101 rad. Translation and rotation of node 1 do
  // not interact (node 0 is fixed) and rotations about one axis commute, so it is exact.
  PoseGraphConfig config;
  config.loop_loss = RobustLoss::kNone;
  PoseGraph graph(config);
  graph.addPose(Eigen::Isometry3d::Identity());
  graph.addPose(pose(0.5, 0.5, 0.0, 0.5));
  const Covariance6 c = diagonal(0.1, 0.01);
  graph.addOdometryEdge(0, 1, Eigen::Isometry3d::Identity(), c);
  graph.addLoopEdge(0, 1, pose(1.0, 0.0, 0.0, 0.1), 100.0 * c);
  const PoseGraphSummary s = graph.optimise();
  EXPECT_TRUE(s.converged) << s.report;
  const Eigen::Isometry3d p = graph.pose(1);
  EXPECT_NEAR(p.translation().x(), 1.0 / 101.0, 1e-8);
  EXPECT_NEAR(p.translation().y(), 0.0, 1e-8);
  EXPECT_NEAR(logRotation(p.linear()).z(), 0.1 / 101.0, 1e-8);
  // Swapping the covariances moves it to 100 / 101 of the way.
  PoseGraph swapped(config);
  swapped.addPose(Eigen::Isometry3d::Identity());
  swapped.addPose(pose(0.5, 0.5, 0.0, 0.5));
  swapped.addOdometryEdge(0, 1, Eigen::Isometry3d::Identity(), 100.0 * c);
  swapped.addLoopEdge(0, 1, pose(1.0, 0.0, 0.0, 0.1), c);
  swapped.optimise();
  EXPECT_NEAR(swapped.pose(1).translation().x(), 100.0 / 101.0, 1e-8);
  EXPECT_NEAR(logRotation(swapped.pose(1).linear()).z(), 10.0 / 101.0, 1e-8);
  // The residual of edge B in whitened units: 100 / 101 m over a standard deviation of 1 m,
  // and 0.1 * 100 / 101 rad over 0.1 rad: sqrt(2) * 100 / 101.
  EXPECT_NEAR(graph.loopEdge(0).whitened_residual, std::sqrt(2.0) * 100.0 / 101.0, 1e-6);
}

TEST(PoseGraph, TheFirstPoseIsTheGaugeAndStaysWhereOdometryPutIt) {
  const Eigen::Isometry3d first = pose(1.0, 2.0, 3.0, 0.4, 0.1, 0.2);
  // Least squares, so that the two edges meet half way (a robust loss would side with one).
  PoseGraphConfig config;
  config.loop_loss = RobustLoss::kNone;
  PoseGraph graph(config);
  graph.addPose(first);
  graph.addPose(first * pose(1.0, 0.0, 0.0, 0.0));
  // A closure that says node 0 is 2 m behind node 1, contradicting odometry's 1 m: only node 1
  // may move.
  graph.addOdometryEdge(0, 1, diagonal(0.1, 0.01));
  graph.addLoopEdge(1, 0, pose(-2.0, 0.0, 0.0, 0.0), diagonal(0.1, 0.01));
  graph.optimise();
  EXPECT_TRUE(graph.pose(0).isApprox(first, 1e-12));
  EXPECT_TRUE(graph.odometryPose(0).isApprox(first, 1e-12));
  // Half way (1.5 m) up to the solver's stopping tolerance (measured 1.49995 m).
  EXPECT_NEAR((graph.pose(1).translation() - first.translation()).norm(), 1.5, 1e-3);
}

TEST(PoseGraph, NodesAddedAfterASolveContinueFromTheCorrectedTrajectory) {
  // Least squares: the closure below is 20 standard deviations of the odometry off, which the
  // Cauchy loss would (rightly) mostly reject; here it is the correction being tested.
  PoseGraphConfig config;
  config.loop_loss = RobustLoss::kNone;
  PoseGraph graph(config);
  const Eigen::Isometry3d step = pose(1.0, 0.0, 0.0, 0.1);
  std::vector<Eigen::Isometry3d> odometry = {Eigen::Isometry3d::Identity()};
  for (int i = 1; i < 5; ++i) odometry.push_back(odometry.back() * step);
  for (std::size_t i = 0; i < odometry.size(); ++i) {
    graph.addPose(odometry[i]);
    // Before any solve the estimate is the odometry.
    EXPECT_TRUE(graph.pose(i).isApprox(odometry[i], 1e-12));
    if (i > 0) graph.addOdometryEdge(i - 1, i, diagonal(0.05, 0.005));
  }
  // A closure moves node 4 by a metre sideways.
  graph.addLoopEdge(0, 4, odometry[4] * pose(0.0, 1.0, 0.0, 0.0), diagonal(0.01, 0.001));
  const PoseGraphSummary first = graph.optimise();
  EXPECT_TRUE(first.converged) << first.report;
  ASSERT_GT((graph.pose(4).translation() - odometry[4].translation()).norm(), 0.5);

  const Eigen::Isometry3d next = odometry[4] * step;
  graph.addPose(next);
  const Eigen::Isometry3d expected = graph.pose(4) * step;
  EXPECT_TRUE(graph.pose(5).isApprox(expected, 1e-12));
  EXPECT_TRUE(graph.odometryPose(5).isApprox(next, 1e-12));
  graph.addOdometryEdge(4, 5, diagonal(0.05, 0.005));

  // Warm start: the new node is consistent with its edge, so the solve starts at the previous
  // optimum's cost and has nothing left to do.
  const PoseGraphSummary second = graph.optimise();
  EXPECT_NEAR(second.initial_cost, first.final_cost, 1e-9 * (1.0 + first.final_cost));
  EXPECT_LE(second.final_cost, second.initial_cost);
  EXPECT_LE(second.iterations, 2);
}

TEST(PoseGraph, OdometryCovarianceGrowsWithTheDistanceAndHasAFloor) {
  const OdometryNoise noise{0.02, 0.002, 0.1};
  const Covariance6 c = odometryCovariance(pose(3.0, 4.0, 0.0, 0.3), noise);  // 5 m
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(c(i, i), 0.02 * 0.02 * 5.0, 1e-15);
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(c(i, i), 0.002 * 0.002 * 5.0, 1e-15);
  EXPECT_EQ((c - Covariance6(c.diagonal().asDiagonal())).cwiseAbs().maxCoeff(), 0.0);
  // Standing still (a turn on the spot) counts as 0.1 m.
  const Covariance6 still = odometryCovariance(pose(0.0, 0.0, 0.0, 0.5), noise);
  EXPECT_NEAR(still(0, 0), 0.02 * 0.02 * 0.1, 1e-15);
  EXPECT_NEAR(still(5, 5), 0.002 * 0.002 * 0.1, 1e-15);
  // Around a block back to the same street: the path length counts, never less than the line.
  const Covariance6 around = odometryCovariance(pose(3.0, 4.0, 0.0, 0.3), noise, 400.0);
  EXPECT_NEAR(around(0, 0), 0.02 * 0.02 * 400.0, 1e-12);
  EXPECT_NEAR(around(5, 5), 0.002 * 0.002 * 400.0, 1e-15);
  EXPECT_NEAR(odometryCovariance(pose(3.0, 4.0, 0.0, 0.3), noise, 1.0)(0, 0), c(0, 0), 1e-15);
  EXPECT_THROW(odometryCovariance(pose(1.0, 0.0, 0.0, 0.0), OdometryNoise{0.0, 0.002, 0.1}),
               std::invalid_argument);
  EXPECT_EQ(OdometryNoise{}.validate().size(), 0u);
  EXPECT_EQ((OdometryNoise{-1.0, 0.0, 0.0}.validate().size()), 3u);
}

TEST(PoseGraph, ValidateNamesEveryBadParameter) {
  EXPECT_TRUE(PoseGraphConfig{}.validate().empty());
  PoseGraphConfig c;
  c.loss_scale = 0.0;
  c.max_iterations = 0;
  c.function_tolerance = 0.0;
  c.num_threads = 0;
  const std::vector<std::string> problems = c.validate();
  ASSERT_EQ(problems.size(), 4u);
  EXPECT_NE(problems[0].find("loss_scale = 0"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("max_iterations = 0"), std::string::npos) << problems[1];
  EXPECT_NE(problems[2].find("function_tolerance"), std::string::npos) << problems[2];
  EXPECT_NE(problems[3].find("num_threads"), std::string::npos) << problems[3];
  try {
    PoseGraph graph(c);
    FAIL() << "an invalid configuration was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("invalid pose graph configuration"), std::string::npos);
  }
  // Without a loss the scale is not used.
  PoseGraphConfig none;
  none.loop_loss = RobustLoss::kNone;
  none.loss_scale = 0.0;
  EXPECT_TRUE(none.validate().empty());
  EXPECT_EQ(parseRobustLoss("cauchy"), RobustLoss::kCauchy);
  EXPECT_EQ(parseRobustLoss("huber"), RobustLoss::kHuber);
  EXPECT_EQ(parseRobustLoss("none"), RobustLoss::kNone);
  EXPECT_EQ(toString(RobustLoss::kHuber), "huber");
  EXPECT_THROW(parseRobustLoss("tukey"), std::invalid_argument);
}

/// The message of the exception @p f throws as @p E ("" when it throws nothing).
template <typename E, typename F>
std::string messageOf(F f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

TEST(PoseGraph, BadIndicesAndMeasurementsAreRejectedWithAClearMessage) {
  PoseGraph graph;
  graph.addPose(Eigen::Isometry3d::Identity());
  graph.addPose(pose(1.0, 0.0, 0.0, 0.0));
  const Covariance6 c = diagonal(0.1, 0.01);
  EXPECT_EQ(messageOf<std::out_of_range>([&] { graph.addOdometryEdge(0, 5, c); }),
            "addOdometryEdge: node 5 does not exist (the graph has 2 nodes)");
  EXPECT_EQ(messageOf<std::out_of_range>(
                [&] { graph.addLoopEdge(7, 1, Eigen::Isometry3d::Identity(), c); }),
            "addLoopEdge: node 7 does not exist (the graph has 2 nodes)");
  EXPECT_EQ(messageOf<std::invalid_argument>(
                [&] { graph.addLoopEdge(1, 1, Eigen::Isometry3d::Identity(), c); }),
            "addLoopEdge: an edge from node 1 to itself");
  EXPECT_THROW(graph.pose(2), std::out_of_range);
  EXPECT_THROW(graph.odometryPose(2), std::out_of_range);
  EXPECT_EQ(messageOf<std::out_of_range>([&] { graph.loopEdge(0); }),
            "loopEdge: loop edge 0 does not exist (the graph has 0 loop edges)");

  Covariance6 singular = c;
  singular(5, 5) = 0.0;
  EXPECT_NE(messageOf<std::invalid_argument>([&] {
              graph.addLoopEdge(0, 1, Eigen::Isometry3d::Identity(), singular);
            }).find("not positive definite"),
            std::string::npos);
  Covariance6 asymmetric = c;
  asymmetric(0, 1) = 0.001;
  EXPECT_NE(messageOf<std::invalid_argument>([&] {
              graph.addOdometryEdge(0, 1, Eigen::Isometry3d::Identity(), asymmetric);
            }).find("not symmetric"),
            std::string::npos);
  Covariance6 nan = c;
  nan(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(graph.addOdometryEdge(0, 1, Eigen::Isometry3d::Identity(), nan),
               std::invalid_argument);
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(graph.addLoopEdge(0, 1, bad, c), std::invalid_argument);
  EXPECT_THROW(graph.addPose(bad), std::invalid_argument);
  // Nothing was added by the rejected calls.
  EXPECT_EQ(graph.size(), 2u);
  EXPECT_EQ(graph.odometryEdgeCount(), 0u);
  EXPECT_EQ(graph.loopEdgeCount(), 0u);
}

TEST(PoseGraph, AGraphWithoutEdgesHasNothingToSolve) {
  PoseGraph graph;
  EXPECT_TRUE(graph.optimise().converged);
  graph.addPose(pose(1.0, 2.0, 3.0, 0.1));
  const PoseGraphSummary s = graph.optimise();
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.iterations, 0);
  EXPECT_TRUE(graph.pose(0).isApprox(pose(1.0, 2.0, 3.0, 0.1), 1e-12));
}

}  // namespace
}  // namespace ilc
