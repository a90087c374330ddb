#pragma once
/// @file bev_image.h
/// @brief The bird's-eye view of a scan: a metric grid over the ground around the sensor whose
/// cells hold how high the scene rises above the ground there. A revisit from the other lane or
/// the opposite direction changes a panorama a great deal, but it only moves and turns this
/// image: a 2D rigid motion (MapClosures, Gupta et al. 2024, and BVMatch / BEVPlace use
/// bird's-eye images for this reason).

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "intensity_loop_closure/image/panorama.h"

namespace ilc {

/// @brief How the bird's-eye image is formed, and its features and use by the detector.
struct BevConfig {
  bool enabled = false;    ///< a second image, index and verification path per scan
  double cell_size = 0.4;  ///< metres per pixel
  double range = 40.0;     ///< metres: the image covers [-range, range] in x and y
  /// Heights above the scan's ground (see BevImage::ground_z), metres: a cell shows 0 below
  /// min_height (the ground, curbs, road paint) and saturates at max_height, which a wall
  /// a few metres away reaches within a 64-beam sensor's field of view.
  double min_height = 0.3;
  double max_height = 3.0;
  /// The road's own texture too (paint, patches, manholes): cells with only ground-level
  /// points within ground_range show their brightest intensity in the lower half of the grey
  /// levels (1..128), cells where the scene rises the upper half (128..255).
  bool ground_intensity = true;
  double ground_range = 20.0;  ///< metres from the sensor (beyond, a 64-beam scan's rings
                               ///< leave most ground cells empty)
  int max_features = 500;      ///< ORB keypoints on the image
  int fast_threshold = 20;
  /// ORB pyramid levels. The image is metric (a revisit does not change its scale), but the
  /// coarser levels see the street's layout: on the simulated drive (seed 1) 3 levels find 59
  /// of 129 other-lane revisits where 1 finds 47.
  int levels = 3;
  int top_k = 5;                 ///< candidates the bird's-eye index adds per scan
  double inlier_distance = 1.0;  ///< metres, 2D fit of the bird's-eye keypoints
  /// 2D inliers needed before the guided 3D verification is tried. Correct seeds of other-lane
  /// revisits of the simulated drive have 42-132; on another town (seed 3) a seed of 12 led the
  /// guided pairs to a wrong closure 221 m away (the only one there), which 20 stops.
  int min_inliers = 20;
  /// A planar fit with at least this many inliers, spread over at least min_spread metres, is
  /// a closure on its own when the panorama's pairs do not verify (0: never): its pose is the
  /// planar motion with height, roll and pitch from the two ground planes.
  int min_accept_inliers = 40;
  double min_spread = 3.0;  ///< metres, second principal spread of those inliers
  /// Metres around a query keypoint moved by the 2D fit within which its panorama pair is
  /// searched (the fit's error at the far keypoints, ~1 degree at 40 m, fits within it).
  double guided_radius = 1.5;
  /// Floors of the covariance of such a planar closure on its own (x, y, z in metres; roll,
  /// pitch, yaw in degrees), growing per metre between the two sensors, as the verifier's
  /// (VerifierConfig::min_translation_sd): its x, y and yaw come from bird's-eye keypoints on a
  /// 0.4 m grid, so it is less precise than a 3D fit of panorama pairs. On the simulated drive
  /// (seed 1, 3 m keyframes) the rms errors of these closures in x and yaw were 0.22 m and
  /// 0.50 degrees, those of fits of the panorama's pairs 0.06 m and 0.13 degrees; with these
  /// floors their mean NEES is 5.2.
  double planar_translation_sd = 0.035;
  double planar_rotation_sd = 0.2;
  double planar_translation_sd_per_m = 0.015;
  double planar_rotation_sd_per_m = 0.03;

  /// @brief Problems naming the parameter, its value and the allowed range; empty when valid.
  std::vector<std::string> validate() const;
  /// @brief What shapes a database's bird's-eye features (the StoreShape entry).
  std::string toString() const;
};

/// @brief One bird's-eye image.
struct BevImage {
  cv::Mat image;          ///< CV_8UC1, rows = cols = size(); 0 where nothing rises
  double ground_z = 0.0;  ///< metres, sensor frame: the 10th percentile of the points' z
  /// The ground plane z = a x + b y + c (sensor frame) fitted to the points near ground_z
  /// 3-25 m around the sensor; (0, 0, ground_z) when too few are.
  cv::Vec3d ground_plane{0.0, 0.0, 0.0};
  double cell_size = 0.4;
  double range = 40.0;
  int size() const { return image.rows; }
  /// @brief Sensor-frame x, y (metres) of the centre of pixel (@p col, @p row) (sub-pixel).
  cv::Point2f toMetric(float col, float row) const;
  /// @brief Pixel (col, row) of sensor-frame x, y.
  cv::Point2f toPixel(float x, float y) const;
};

/// @brief The bird's-eye image of @p pano's 3D points (measured pixels only): +x (forward) is
/// up in the image (row decreasing), +y (left) is left (column decreasing). Throws
/// std::invalid_argument for an invalid @p config or a panorama without points.
BevImage buildBevImage(const Panorama& pano, const BevConfig& config);

/// @brief The same from a list of points (metres, sensor frame) and, for ground_intensity, their
/// 8-bit intensities (same length; empty: the ground shows nothing).
BevImage buildBevImage(const std::vector<cv::Point3f>& points, const BevConfig& config,
                       const std::vector<uint8_t>& intensities = {});

}  // namespace ilc
