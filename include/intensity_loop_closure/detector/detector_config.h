#pragma once
/// @file detector_config.h
/// @brief What configures the loop detector: the index, the descriptor matcher, and the whole
/// pipeline's settings, each with validate().

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "intensity_loop_closure/detector/geometric_verifier.h"
#include "intensity_loop_closure/features/feature_extractor.h"
#include "intensity_loop_closure/image/bev_image.h"
#include "intensity_loop_closure/image/deskew.h"
#include "intensity_loop_closure/image/projection_config.h"
#include "intensity_loop_closure/index/hbst/hbst_index.h"
#include "intensity_loop_closure/refine/icp_refiner.h"

namespace ilc {

/// @brief Which place-recognition index retrieves the candidates.
enum class IndexType {
  kHbst,  ///< Hamming-distance binary search tree (binary descriptors only)
  kBow,   ///< bag-of-words vocabulary tree with an inverted file (any descriptor)
};
IndexType parseIndexType(const std::string& text);
std::string toString(IndexType type);

/// @brief Which nearest-neighbour directions pair two descriptors.
enum class MatchDirections {
  kQuery,   ///< query to candidate only (ratio test in that direction)
  kEither,  ///< the pairs of either direction (each with its own ratio test)
  kBoth,    ///< mutual nearest neighbours that pass the ratio test in both directions
};
MatchDirections parseMatchDirections(const std::string& text);
std::string toString(MatchDirections directions);

/// @brief How descriptors of a query and a candidate are paired for verification.
struct MatcherConfig {
  /// A pair is kept when the nearest neighbour is closer than this fraction of the second
  /// nearest (Lowe's ratio test); 1 = off.
  /// Measured on a KITTI scan seen from poses 1-3 m and up to 180 degrees away
  /// (test_loop_detector): 0.95 with max_hamming 64 and no mutual check gives 18-89 inliers and
  /// recovers every pose within 0.16 m; 0.85 with a mutual check loses the 2-3 m cases.
  double ratio = 0.95;
  /// Binary descriptors: at most this many differing bits per 256 bits of descriptor (ORB's
  /// length), so the threshold follows the descriptor's length: BRISK's 512 bits get twice it.
  int max_hamming = 64;
  /// Float descriptors: at most this Euclidean distance (SURF and learned descriptors are unit
  /// length, so distances lie in 0..2).
  double max_l2 = 0.7;
  /// Keep only pairs that are each other's nearest neighbour.
  bool mutual = false;
  /// Which directions of the nearest-neighbour search make a pair (kBoth and kEither give the
  /// same pairs for (A, B) and (B, A), so that verification decides the same both ways).
  /// Measured on the simulated drive (seed 1, every accepted closure judged by its pose, other
  /// checks at their defaults of then): query 504 accepted / 12 wrong by more than 2 m / 10
  /// degrees, either 486 / 11, both 485 / 6 (recall at 100 % precision 0.25, 0.22, 0.27).
  MatchDirections directions = MatchDirections::kBoth;
};

/// @brief When a scan becomes a keyframe (is kept in the database for later scans to find).
/// A scan with a pose (tf or odometry, the pose process() is given) is a keyframe when it moved
/// at least min_distance or turned at least min_rotation_deg from the last keyframe; a scan
/// without one when max_interval seconds passed since the last keyframe. A criterion at 0 is
/// off; with both pose criteria off every scan with a pose is a keyframe, with max_interval 0
/// every scan without one. The first scan of a session is a keyframe, and so is a scan whose
/// stamp is before the last keyframe's (a bag played again, a clock reset) or that has a pose
/// when the last keyframe had none.
struct KeyframeConfig {
  double min_distance = 0.0;      ///< metres
  double min_rotation_deg = 0.0;  ///< degrees
  double max_interval = 0.0;      ///< seconds of scan time
  /// Scans that are not keyframes are queried too. A closure of such a scan is handed on from
  /// the last keyframe (query_id, query_stamp and transform are that keyframe's, by the motion
  /// between the two poses) when both have a pose; without poses the scan is kept as a keyframe.
  bool query_all = true;
  /// At most this many closures per keyframe, its own and those handed on to it (0: no
  /// limit): the scans between two keyframes would otherwise hand on one measurement of one
  /// place several times. Later ones are left out (DetectionResult::closures_suppressed).
  int max_closures = 1;

  /// @brief Every problem, naming the parameter (keyframe.*), its value and the allowed values.
  std::vector<std::string> validate() const;
  /// @brief Whether every scan becomes a keyframe (all criteria off).
  bool everyScan() const {
    return min_distance <= 0.0 && min_rotation_deg <= 0.0 && max_interval <= 0.0;
  }
};

/// @brief Which of a scan's accepted closures comes first (max_closures_per_scan keeps the first).
enum class ClosureOrder {
  kInliers,  ///< most inliers first
  /// shortest verified translation first, the match keyframe nearest the scan, among the
  /// closures with at least nearest_min_inlier_ratio of the most inliers (the others follow,
  /// most inliers first)
  kNearest,
};
ClosureOrder parseClosureOrder(const std::string& text);
std::string toString(ClosureOrder order);

/// @brief The order of one scan's accepted closures (LoopDetectorConfig::closure_order).
struct ClosureRanking {
  ClosureOrder order = ClosureOrder::kInliers;
  double nearest_min_inlier_ratio = 0.0;
  int most_inliers = 0;  ///< among the scan's accepted closures

  /// @brief Whether a closure with @p inliers_a inliers and @p distance_a metres of verified
  /// translation comes before one with @p inliers_b and @p distance_b (false on a tie).
  bool before(int inliers_a, double distance_a, int inliers_b, double distance_b) const {
    if (order == ClosureOrder::kNearest) {
      const double floor = nearest_min_inlier_ratio * most_inliers;
      const bool near_a = inliers_a >= floor, near_b = inliers_b >= floor;
      if (near_a != near_b) return near_a;
      if (near_a && distance_a != distance_b) return distance_a < distance_b;
    }
    return inliers_a > inliers_b;
  }
};

/// @brief Closures to one place: neighbouring keyframes of one session, by their poses or ids.
/// Of a scan's closures to one place only the first (by closure_order) is returned
/// (non-maximum suppression), and a closure to a place that had one less than min_interval
/// seconds before is left out; both count in DetectionResult::closures_suppressed.
struct PlaceConfig {
  /// Match keyframes of one session whose poses are at most this many metres apart are one
  /// place (0: off). With max_closures_per_scan 1 it changes nothing.
  double radius = 5.0;
  /// ...and, when either has no pose, those at most this many keyframe ids apart (0: off).
  int keyframes = 0;
  /// Seconds of scan time between two closures to one place (0: off; needs radius or
  /// keyframes). A car driving through a revisited street then gives one closure per interval.
  double min_interval = 0.0;

  /// @brief Every problem, naming the parameter (place.*), its value and the allowed values.
  std::vector<std::string> validate() const;
  /// @brief Whether two keyframes are one place by these rules.
  bool samePlace(uint32_t session_a, uint64_t id_a, const Eigen::Isometry3d* pose_a,
                 uint32_t session_b, uint64_t id_b, const Eigen::Isometry3d* pose_b) const;
};

/// @brief A verified closure the poses the scans come with contradict is refused. Within one
/// session the relative pose of two keyframes by those poses (odometry, tf) is good to a
/// fraction of the path between them; a closure whose translation is further from it than
/// min_error + max_drift x path is a wrong fit (a near-identity fit of two places 76 m apart
/// after 100 m of travel, on the simulated drive; the odometry there is off by at most 1.3 % of
/// the path). Keyframes without a pose, or of another session, are not checked.
struct OdometryCheckConfig {
  double max_drift = 0.1;  ///< fraction of the path between the two keyframes (0: off)
  double min_error = 2.0;  ///< metres always allowed (the closure's own error, short paths)

  /// @brief Every problem, naming the parameter (odometry_check.*), its value and the allowed
  /// values.
  std::vector<std::string> validate() const;
  /// @brief The disagreement allowed after @p path metres of travel.
  double allowed(double path) const { return min_error + max_drift * path; }
};

/// @brief Everything that configures a detector.
struct LoopDetectorConfig {
  ProjectionConfig projection;
  FeatureConfig features;
  IndexType index = IndexType::kHbst;
  HbstConfig hbst;
  /// BoW: vocabulary file written by `ilc train-vocabulary` (required for kBow).
  std::string vocabulary_path;
  /// BoW: divide scores by the query's score against the previous scan (DBoW2's normalisation).
  bool bow_normalise = false;
  /// Candidates among the most recent this-many scans are ignored (paper: 120).
  int exclusion_window = 120;
  /// ...and those of the last this-many seconds of scan time (0: off).
  double exclusion_seconds = 0.0;
  /// ...and those fewer than this many metres of travel back (by the poses the scans come with;
  /// 0: off). A robot that stands still then does not close loops with itself.
  double exclusion_distance = 0.0;
  /// Which scans are kept as keyframes.
  KeyframeConfig keyframe;
  /// The best this-many candidates by retrieval score are verified (or reported, without
  /// verification).
  int top_k = 5;
  /// At most this many of a scan's accepted closures are returned, the first by closure_order
  /// (0: all).
  /// The others are as accepted in the candidates, but a backend given several closures of one
  /// scan to neighbouring keyframes of the same place counts one measurement several times.
  int max_closures_per_scan = 1;
  /// Which accepted closure of a scan comes first.
  ClosureOrder closure_order = ClosureOrder::kInliers;
  /// closure_order nearest: the nearest among the closures with at least this fraction of the
  /// most inliers (0: the nearest of all).
  double nearest_min_inlier_ratio = 0.0;
  /// @brief The ranking of closures for a scan whose accepted closures have at most
  /// @p most_inliers inliers.
  ClosureRanking closureRanking(int most_inliers) const {
    return {closure_order, nearest_min_inlier_ratio, most_inliers};
  }
  /// Closures to neighbouring keyframes of one place.
  PlaceConfig place;
  /// Metres (0: off): an accepted closure is re-expressed to the keyframe nearest the scan
  /// among the match keyframe's neighbours of its session whose poses are at most this far from
  /// the match's (by the verified transform and the motion between the poses). Keyframes are
  /// seen from a few metres to tens of metres away; a pose graph takes a closure between the
  /// nodes nearest each other best, and the evaluation counts a closure true within 5 m.
  double retarget_radius = 10.0;
  /// Metres (0: off): a verified closure whose transform (after retargeting) is longer than this
  /// is not returned; its candidate says why. Such closures have the right pose on the simulated
  /// drives, yet the backend's trajectory error is lower without them
  /// (doc/configuration.md#retargeting).
  double max_closure_distance = 6.0;
  /// Closures the poses contradict are refused.
  OdometryCheckConfig odometry_check;
  /// Candidates need at least this retrieval score (HBST: fraction of query descriptors matched,
  /// BoW: L1 score, both 0..1).
  double min_score = 0.0;
  /// Off reproduces the paper's pure retrieval: the best candidate is reported unverified.
  bool verification = true;
  MatcherConfig matcher;
  VerifierConfig verifier;
  /// Optional GICP refinement of accepted candidates (keyframes then keep a downsampled cloud).
  IcpConfig icp;
  /// Optional bird's-eye channel: a second image, index and verification path per scan, for
  /// revisits from the other lane or the opposite direction (bev_image.h).
  BevConfig bev;
  /// Motion within a sweep (deskew.h). Applied before process() by whoever has the scan's motion
  /// (the nodelet from tf, `ilc evaluate` / `ilc detect` from --odometry, `ilc match` from
  /// --velocity-a/-b); the detector itself takes the scan as given.
  DeskewConfig deskew;
  /// Database directory ("" = in memory only, nothing persists).
  std::string database_dir;
  /// Query the database without inserting (localisation against a saved map).
  bool read_only = false;
  /// The index is snapshotted every this-many keyframes (0: only on shutdown and on request).
  int snapshot_interval = 500;
  /// When writing a keyframe to the database fails (disk full, read-only, I/O error), the
  /// keyframe is still queried, indexed and kept in memory, up to this many; later ones are
  /// queried only (not kept) until the database takes writes again (at least 1: the keyframe
  /// whose commit failed is indexed already). The default, 12000, is 20 minutes of scans at
  /// 10 Hz when every scan is a keyframe.
  int memory_fallback_keyframes = 12000;
  /// Held keyframes are written again after 1 s of scan time, then after 2, 4, ... up to this
  /// many seconds between attempts (scan stamps: deterministic offline, wall time live).
  double database_retry_max_interval = 60.0;

  /// @brief Every problem of the configuration, naming the parameter, its value and the allowed
  /// values; empty when valid.
  std::vector<std::string> validate() const;
};

}  // namespace ilc
