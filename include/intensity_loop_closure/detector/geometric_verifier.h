#pragma once
/// @file geometric_verifier.h
/// @brief Geometric verification of a loop candidate from 3D-3D correspondences: RANSAC on
/// minimal sets of three, a closed-form least-squares rigid fit (Umeyama / Horn, without
/// scale), refinement on the inliers, and the covariance of the result. Beyond the paper, which
/// stops at image retrieval: every keypoint carries the 3D point of its pixel.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ilc {

/// @brief RANSAC and acceptance parameters.
struct VerifierConfig {
  int max_iterations = 500;      ///< RANSAC iterations at most
  double confidence = 0.999;     ///< stop early once an outlier-free sample is this likely
  double inlier_distance = 0.5;  ///< metres between a moved query point and its match
  /// Accept only with at least this many inliers: unrelated real scans reach 14-16 (KITTI,
  /// Ouster), and a near-identity pose between two streets of one width 18 in a simulated town.
  int min_inliers = 20;
  double min_inlier_ratio = 0.25;  ///< ... and at least this fraction of the correspondences
  /// ... and only when the fit determines the rotation: the rotation's standard deviation about
  /// its least determined axis at most this, degrees (0 = no limit). Inliers bunched on one
  /// facade or a few objects fit a wrong transform loosely. Measured on the simulated town drive
  /// (seed 1, `ilc evaluate`, FAST-ORB-HBST, every accepted closure judged by its pose): alone,
  /// 0.5 left 3 closures wrong by more than 2 m / 10 degrees among 477 (repeated buildings 36 m
  /// away, 19-24 inliers, 0.41-0.48 degrees) and 0.4 none among 456 (max F1 0.574); with the
  /// keypoint overlap check below, 0.5 leaves none among 473 (max F1 0.595). The fits of real
  /// KITTI views 1-3 m away have up to 0.27 (test_loop_detector prints them).
  double max_rotation_sd = 0.5;
  /// Degenerate inlier sets (each 0 = off; every measure is taken in both scans' frames and the
  /// worse one decides, so that (A, B) and (B, A) get the same decision):
  /// at most this fraction of the inliers within near_range of either sensor: points that move
  /// with the sensor (the vehicle, the person carrying it) or a passing object fit the identity.
  /// (The simulated drives have no such points: it caught nothing there.)
  double max_near_fraction = 0.5;
  double near_range = 2.0;  ///< metres
  /// the inliers span at least this many degrees of azimuth (360 minus the largest gap).
  double min_azimuth_span = 0.0;
  /// the inliers' second principal standard deviation at least this, metres (not on one line;
  /// on the simulated drive the rotation check already rejects every such set first).
  double min_line_spread = 0.3;
  /// the inliers' heights (10th to 90th percentile of z) span at least this, metres (not only
  /// road markings on the ground plane, which repeat along a road). On the simulated drive
  /// (seed 1, with the other checks at their defaults) the only 3 closures wrong by more than
  /// 2 m / 10 degrees (70-190 m away) had inliers spanning 0.011-0.015 m of height; correct ones
  /// span 0.5 m or more (median 2.3), but the real KITTI 00 revisit 52 / 4501, whose intensity
  /// features are mostly road markings, spans only 0.21 m: hence 0.1.
  double min_height_spread = 0.1;
  double min_sample_spread = 0.5;  ///< metres: a minimal sample's points must span a triangle
                                   ///< with every side at least this long (no degenerate sets)
  /// Dense consistency of an accepted fit (checked by the loop detector, which has every
  /// keypoint): at least this fraction of all keypoints with a 3D point, not only the paired
  /// ones, must land within overlap_distance of a keypoint of the other scan, in both
  /// directions (the smaller fraction decides; 0 = off). Objects that move with the sensor
  /// (traffic alongside) fit a transform on their own; the rest of the two scenes then disagree.
  /// Measured on the simulated drive (seed 1): correct closures 0.53-0.98 (1st percentile
  /// 0.64, median 0.89); on seed 5 the two closures wrong by more than 2 m / 10 degrees (near
  /// identity, 190 and 267 m away, 15 inliers each) have 0.43 and 0.30.
  double min_keypoint_overlap = 0.5;
  /// The same for a fit of the panorama's own descriptor pairs (not the bird's-eye paths, whose
  /// correct closures reach down to 0.50): seed 1, with keyframes 2 m apart, a near-identity fit
  /// of two places 190 m apart (30 inliers, rotation sd 0.48 degrees) had 0.54, while correct
  /// panorama closures had at least 0.595 (every scan a keyframe: 0.64). 0 = off.
  double min_panorama_overlap = 0.0;
  double overlap_distance = 1.0;  ///< metres
  /// The covariance reported with an accepted fit: covariance_scale times the fit's
  /// sigma^2 (J^T J)^-1, plus min_translation_sd^2 on x, y, z and min_rotation_sd^2 on roll,
  /// pitch, yaw. The fit alone ignores what is common to all pairs (motion within a sweep,
  /// keypoint placement on a pixel grid), so it is far too confident for a backend: on the
  /// simulated drive (seed 1, poses at mid-sweep) the fit alone gives a mean NEES of 220
  /// (consistent: 6); floors of 0.05 m and 0.3 degrees gave 5.6 (0.07 m / 0.3: 3.8; 0.1 m / 0.3:
  /// 2.7) with every accepted closure of the panorama pipeline. With the bird's-eye view, one
  /// closure per scan (the best fit) and the floors growing with the distance (below), 0.05 m /
  /// 0.3 degrees give 3.6 there and 2.2 on the short route; 0.035 m / 0.2 degrees give 5.0 and
  /// 3.7 (trajectory errors after the backend 0.166 and 0.109 m). Since the bird's-eye planar
  /// closures have floors of their own (BevConfig::planar_translation_sd): 0.025 m / 0.14
  /// degrees with 0.01 m / 0.02 degrees per metre. With the planar closures' floors, fits of
  /// the panorama's pairs (seed 1, 3 m keyframes; rms error in x 0.06 m, in yaw 0.13 degrees)
  /// had a mean NEES of 1.7 and the bird's-eye guided ones 4.1; with these, 2.9 and 7.0.
  double covariance_scale = 1.0;
  double min_translation_sd = 0.025;  ///< metres
  double min_rotation_sd = 0.14;      ///< degrees
  /// The floors grow by these per metre between the two sensors: the error of a fit grows
  /// with the change of viewpoint (keypoints of one surface seen from further apart are not
  /// the same points).
  /// On the simulated drive (seed 1), with floors of 0.05 m / 0.3 degrees and one closure per
  /// scan: mean NEES 8.3 without this growth (bird's-eye guided pairs only; trajectory error
  /// after the backend 0.178 m), 3.4 with 0.025 m / 0.05 degrees (0.157 m); the package's
  /// configuration 2.6 with 0.025 / 0.05 and 3.6 with 0.015 / 0.03 (0.155 and 0.162 m).
  double translation_sd_per_m = 0.01;  ///< metres per metre
  double rotation_sd_per_m = 0.02;     ///< degrees per metre
  int refine_iterations = 3;           ///< re-fit on the inliers and re-collect them at most this
                                       ///< often, while the MSAC cost (sum of min(e^2, d^2)) falls
  uint32_t seed = 42;                  ///< RANSAC sampling is deterministic for a seed

  /// @brief Problems naming the parameter, its value and the allowed range; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief Shape of an inlier set, each figure the worse of the two scans' frames.
struct InlierGeometry {
  double near_fraction = 0.0;     ///< of the inliers within VerifierConfig::near_range
  double azimuth_span_deg = 0.0;  ///< 360 minus the largest azimuth gap between inliers
  double line_spread = 0.0;       ///< metres, second principal standard deviation
  double height_spread = 0.0;     ///< metres, 90th minus 10th percentile of z (quantile())
};

/// @brief The shape of the points @p indices of @p points in their sensor frame (the worse
/// over both sets is what the verifier judges); @p near_range in metres.
InlierGeometry inlierGeometry(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<int>& indices, double near_range);

/// @brief Outcome of verifying one candidate.
struct VerificationResult {
  bool accepted = false;
  int correspondences = 0;  ///< correspondences offered
  int inliers = 0;
  double inlier_ratio = 0.0;
  double rmse = 0.0;  ///< metres, over the inliers
  /// Degrees, the rotation's standard deviation about its least determined axis, from both
  /// point sets (what VerifierConfig::max_rotation_sd limits; the same for (A, B) and (B, A)).
  double rotation_sd = 0.0;
  InlierGeometry geometry;  ///< of the inliers (the worse of the two frames)
  /// Pose of the query sensor frame in the match sensor frame: p_match = transform * p_query.
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  /// Covariance of the transform over (x, y, z, roll, pitch, yaw), metres and radians, from the
  /// inlier fit: sigma^2 (J^T J)^-1 with sigma^2 the residual variance.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  std::vector<int> inlier_indices;  ///< into the correspondence arrays
  std::string reason;               ///< why it was rejected ("" when accepted)
};

/// @brief The rigid transform T minimising sum_i w_i |T src_i - dst_i|^2 (Umeyama 1991 without
/// scale; SVD with the reflection fix). Needs at least 3 points that are not collinear.
Eigen::Isometry3d fitRigid(const std::vector<Eigen::Vector3d>& src,
                           const std::vector<Eigen::Vector3d>& dst,
                           const std::vector<int>& indices);

/// @brief Covariance of @p transform (x, y, z, roll, pitch, yaw) from the residuals of the
/// given correspondences (see VerificationResult::covariance).
Eigen::Matrix<double, 6, 6> fitCovariance(const Eigen::Isometry3d& transform,
                                          const std::vector<Eigen::Vector3d>& src,
                                          const std::vector<Eigen::Vector3d>& dst,
                                          const std::vector<int>& indices);

/// @brief The rotation's standard deviation about its least determined axis in a covariance
/// over (x, y, z, roll, pitch, yaw): the square root of the largest eigenvalue of the rotation
/// block, degrees (independent of the frame the rotation is expressed in).
double rotationStdDevDeg(const Eigen::Matrix<double, 6, 6>& covariance);

/// @brief The same from both point sets of a fit (query points moved by @p transform and match
/// points, centred, averaged), so that the figure of (A, B) and of (B, A) with the inverse
/// transform are equal: sqrt(sigma^2 / lambda_min(M)) with M = mean over both sets of
/// sum_i (|c_i|^2 I - c_i c_i^T), degrees.
double symmetricRotationStdDevDeg(const Eigen::Isometry3d& transform,
                                  const std::vector<Eigen::Vector3d>& src,
                                  const std::vector<Eigen::Vector3d>& dst,
                                  const std::vector<int>& indices);

/// @brief The fraction of @p query points that @p transform (p_match = T p_query) moves within
/// @p distance metres of some @p match point, and the same from @p match with the inverse: the
/// smaller of the two (symmetric in the sides). 0 when either set is empty.
double keypointOverlap(const Eigen::Isometry3d& transform,
                       const std::vector<Eigen::Vector3d>& query,
                       const std::vector<Eigen::Vector3d>& match, double distance);

/// @brief Verifies with a fixed configuration (validated at construction).
class GeometricVerifier {
 public:
  /// @brief Throws std::invalid_argument listing every problem of @p config.
  explicit GeometricVerifier(const VerifierConfig& config);

  /// @brief Estimates the transform taking @p query points onto @p match points (same length,
  /// correspondence i = (query[i], match[i])) and decides whether to accept it. Symmetric: the
  /// pairs are visited in an order that does not depend on which side is the query, so
  /// verify(m, q) makes the same decision with the inverse transform.
  VerificationResult verify(const std::vector<Eigen::Vector3d>& query,
                            const std::vector<Eigen::Vector3d>& match) const;

  const VerifierConfig& config() const { return config_; }

 private:
  VerifierConfig config_;
};

}  // namespace ilc
