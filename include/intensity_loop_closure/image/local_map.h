#pragma once
/// @file local_map.h
/// @brief Keyframe images from the last few scans when one scan is too sparse (a 16-beam sensor;
/// 32 beams whose scans have too few keypoints): the scans are registered by the poses they come
/// with and rendered as one panorama from the newest scan's pose, at a vertical resolution the
/// features need.
///
/// A VLP-16 scan is 16 rows: too few for FAST to find corners. While the sensor moves, the same
/// surfaces are seen at other elevations, so the last N scans together fill the rows between the
/// beams. Each scan is kept in its own sensor frame with its world pose (tf or odometry, at the
/// start of its sweep, after deskewing); rendering moves them into the newest scan's frame and
/// projects them spherically over the preset's field of view with `local_map.rows` rows. As for
/// one scan, the nearest range wins a pixel (occlusion); its intensity is the mean of every point
/// in that pixel within `range_ratio` of the nearest range (the same surface seen from several
/// scans and beams, not whichever came last). Empty pixels between measured ones in a column are
/// interpolated, then row filling and the intensity mapping of the projection apply.

#include <Eigen/Geometry>
#include <cstddef>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "intensity_loop_closure/image/panorama.h"
#include "intensity_loop_closure/image/point_buffer.h"
#include "intensity_loop_closure/image/point_view.h"
#include "intensity_loop_closure/image/projection_config.h"

namespace ilc {

/// @brief How keyframe images are formed from several scans (`local_map:` in a sensor preset or
/// the detector configuration).
struct LocalMapConfig {
  bool enabled = false;      ///< on in the vlp16 preset
  int scans = 8;             ///< at most this many scans in the map (the newest included)
  double distance = 12.0;    ///< metres: older scans farther than this from the newest are dropped
                             ///< (0 = no limit)
  double min_spacing = 0.3;  ///< metres: a scan nearer than this to the previous one (and
  double min_rotation_deg = 5.0;  ///< turned less than this) replaces it instead of being added,
                                  ///< so a sensor standing still keeps distinct viewpoints
  int rows = 64;                  ///< rows of the panorama, over the projection's field of view
  double range_ratio = 0.05;  ///< points of a pixel within this fraction of its nearest range are
                              ///< averaged into its intensity
  int fill_gap_rows = 3;      ///< empty runs of at most this many pixels in a column, between two
                              ///< measured pixels of similar range, are interpolated (0 = off)
  double max_gap = 1.0;       ///< seconds between two scans above which the map restarts
  double max_jump = 5.0;      ///< metres between two scans' poses above which the map restarts
  std::size_t max_points = 2000000;  ///< bound on the points kept (oldest scans dropped first)

  /// @brief Problems with the values; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief What LocalMap::add() did with a scan.
enum class LocalMapOutcome {
  kAccumulated,  ///< added to the map (or replaced the previous scan, standing still)
  kRestarted,    ///< the gap or the pose jump from the previous scan was too large: a new map
  kNoPose,       ///< no pose came with the scan: the map holds this scan alone (single scan)
};

/// @brief Short name ("accumulated", "restarted", "no_pose").
std::string toString(LocalMapOutcome outcome);

/// @brief The last scans with their poses, rendered as one panorama.
class LocalMap {
 public:
  /// @brief Throws std::invalid_argument listing every problem of either configuration.
  LocalMap(const LocalMapConfig& config, const ProjectionConfig& projection);

  /// @brief Adds a scan (already deskewed: its points in the sensor frame at @p stamp) with the
  /// world pose of that frame. Invalid, non-finite and out-of-range points are not kept, and the
  /// scan keeps one point per pixel of the rendered grid as it sees it (the nearest, with the
  /// mean intensity of its surface), which bounds a scan's share of the map by the grid's size.
  /// Without a pose the map is cleared and holds this scan alone.
  LocalMapOutcome add(const PointView& scan, double stamp,
                      const std::optional<Eigen::Isometry3d>& world_T_sensor);
  /// @brief Panorama of the map seen from the newest scan's pose (its frame), rows x
  /// projection.width; empty pixels where nothing was seen. Reuses @p pano's images.
  void render(Panorama& pano) const;
  Panorama render() const;
  /// @brief The map's points in the newest scan's frame (for display: `~local_map`).
  PointBuffer cloud() const;
  void clear();

  std::size_t scans() const { return scans_.size(); }
  std::size_t points() const { return points_; }
  /// @brief Bytes held by the kept points.
  std::size_t bytes() const { return points_ * 4 * sizeof(float); }
  /// @brief Metres from the oldest kept scan to the newest (straight line).
  double extent() const;
  const LocalMapConfig& config() const { return config_; }
  /// @brief The projection of a rendered panorama (spherical, config.rows rows).
  const ProjectionConfig& projection() const { return projection_; }

 private:
  struct Scan {
    double stamp = 0.0;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    std::vector<float> xyzi;  ///< x, y, z, intensity per point
  };
  void trim();

  LocalMapConfig config_;
  ProjectionConfig projection_;
  std::deque<Scan> scans_;
  std::size_t points_ = 0;
  bool posed_ = false;  ///< the scans came with poses (else the map holds one scan)
  // Scratch of render(), kept between calls.
  mutable std::vector<int> pixel_;
  mutable std::vector<float> range_;
  mutable std::vector<float> nearest_;
  mutable std::vector<int> nearest_point_;
  mutable std::vector<float> sum_;
  mutable std::vector<int> count_;
  mutable std::vector<float> transformed_;
  std::vector<float> raw_;  ///< add(): the scan's returns
};

}  // namespace ilc
