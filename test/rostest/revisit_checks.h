#pragma once
/// @file revisit_checks.h
/// @brief Checks of loop closures against the simulator's ground truth, shared by the revisit,
/// persistence and rviz tests.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/LoopClosure.h"
#include "revisit_bags.h"

namespace ilc {
namespace test {

/// @brief The ground truth of the processed scans, by keyframe id.
struct KeyframeTruth {
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
};

/// @brief The ground truth of both bags' scans in the order they are played (first, second).
KeyframeTruth truthOf(const RevisitBags& bags);

/// @brief Tolerances of a loop closure against the ground truth.
struct ClosureTolerance {
  double translation = 0.3;  ///< metres
  double rotation_deg = 2.0;
  /// The matched keyframe at most this many metres from the query (keyframes are about 1 m
  /// apart in the revisit bags): a true loop at the evaluation's widest distance. (The
  /// bird's-eye view sees 40 m around the sensor, and closes with a keyframe a few metres
  /// beyond the nearest one with the right pose.)
  double max_match_distance = 10.0;
  /// A closure of the bird's-eye planar fit alone (source bev_planar): its translation at most
  /// this far off, the trust issue's bound of an imprecise closure (0.5 m), since the planar fit
  /// measures on an image of 0.4 m cells.
  double planar_translation = 0.5;
};
/// @brief For the best closure of a scan (the first: most inliers).
inline ClosureTolerance bestClosureTolerance() { return {}; }
/// @brief For the other accepted candidates of a scan: the transform still within the
/// verifier's inlier distance.
inline ClosureTolerance otherClosureTolerance() { return {0.5, 3.0, 10.0, 0.5}; }

/// @brief Checks one closure (with gtest EXPECTs): stamps of both keyframes, verified, inliers,
/// match id near the keyframe nearest to the query (among ids up to @p last_candidate), and the
/// transform against the ground truth. Returns the translation error (metres).
double checkClosure(const intensity_loop_closure::LoopClosure& c, const KeyframeTruth& truth,
                    std::size_t last_candidate, const ClosureTolerance& tolerance);

/// @brief checkClosure for every closure of one scan: the first with bestClosureTolerance(), the
/// others with otherClosureTolerance(). Returns the best closure's translation error.
template <typename Closures>
double checkClosures(const Closures& closures, const KeyframeTruth& truth,
                     std::size_t last_candidate) {
  double best = 0.0;
  for (std::size_t i = 0; i < closures.size(); ++i) {
    const double e = checkClosure(closures[i], truth, last_candidate,
                                  i == 0 ? bestClosureTolerance() : otherClosureTolerance());
    if (i == 0) best = e;
  }
  return best;
}

}  // namespace test
}  // namespace ilc
