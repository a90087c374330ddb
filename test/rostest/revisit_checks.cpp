#include "revisit_checks.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "intensity_loop_closure/ros/loop_closure_messages.h"

namespace ilc {
namespace test {

KeyframeTruth truthOf(const RevisitBags& bags) {
  KeyframeTruth truth;
  for (const SimulatedBag* b : {&bags.first, &bags.second}) {
    truth.stamps.insert(truth.stamps.end(), b->stamps.begin(), b->stamps.end());
    truth.poses.insert(truth.poses.end(), b->poses.begin(), b->poses.end());
  }
  return truth;
}

double checkClosure(const intensity_loop_closure::LoopClosure& c, const KeyframeTruth& truth,
                    std::size_t last_candidate, const ClosureTolerance& tol) {
  const std::size_t n = truth.poses.size();
  EXPECT_LT(c.query_id, n);
  EXPECT_LT(c.match_id, n);
  if (c.query_id >= n || c.match_id >= n) return 1e9;
  const std::size_t q = static_cast<std::size_t>(c.query_id);
  const std::size_t m = static_cast<std::size_t>(c.match_id);
  EXPECT_NEAR(c.header.stamp.toSec(), truth.stamps[q], 1e-6);
  EXPECT_NEAR(c.match_stamp.toSec(), truth.stamps[m], 1e-6);
  EXPECT_TRUE(c.verified);
  EXPECT_GE(c.matches, c.inliers);
  EXPECT_GE(c.inliers, 15U);
  EXPECT_GT(c.score, 0.0);
  EXPECT_LE(c.score, 1.0);
  for (int i = 0; i < 6; ++i) EXPECT_GT(c.covariance[static_cast<std::size_t>(7 * i)], 0.0);
  // The expected match: the keyframe nearest to the query among those it may match.
  const std::vector<Eigen::Isometry3d> candidates(
      truth.poses.begin(),
      truth.poses.begin() + static_cast<std::ptrdiff_t>(std::min(last_candidate + 1, n)));
  std::size_t nearest = 0;
  double best = 1e18;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double d = (candidates[i].translation() - truth.poses[q].translation()).norm();
    if (d < best) {
      best = d;
      nearest = i;
    }
  }
  const double apart = (truth.poses[m].translation() - truth.poses[q].translation()).norm();
  EXPECT_LE(apart, tol.max_match_distance)
      << "query " << q << " matched " << m << " " << apart << " m away, nearest keyframe "
      << nearest << " (" << best << " m away)";
  // p_match = T * p_query, T = pose(match)^-1 * pose(query).
  const Eigen::Isometry3d expected = truth.poses[m].inverse() * truth.poses[q];
  const Eigen::Isometry3d got = fromTransformMsg(c.transform);
  const Eigen::Isometry3d error = expected.inverse() * got;
  const double t_err = error.translation().norm();
  const double r_err = Eigen::AngleAxisd(error.rotation()).angle() * 180.0 / M_PI;
  const bool planar = c.source == intensity_loop_closure::LoopClosure::SOURCE_BEV_PLANAR;
  EXPECT_LT(t_err, planar ? std::max(tol.translation, tol.planar_translation) : tol.translation)
      << "query " << q << " match " << m << ": expected t = " << expected.translation().transpose()
      << ", got " << got.translation().transpose() << " (source " << int(c.source) << ", "
      << c.inliers << " inliers)";
  EXPECT_LT(r_err, tol.rotation_deg) << "query " << q << " match " << m;
  return t_err;
}

}  // namespace test
}  // namespace ilc
