#pragma once
/// @file panorama_builder.h
/// @brief Scan to intensity panorama: projection, row filling, intensity mapping.

#include "intensity_loop_closure/image/panorama.h"
#include "intensity_loop_closure/image/point_view.h"
#include "intensity_loop_closure/image/projection_config.h"

namespace ilc {

/// @brief The steps after placing the points, as PanoramaBuilder::build() takes them: empty
/// rows and isolated pixels filled (as @p config asks) and the intensity mapped to 8 bits.
void finishPanorama(Panorama& pano, const ProjectionConfig& config);

/// @brief True for velodyne_pointcloud's organised layout (`organize_cloud: true`): a grid of one
/// row per firing whose columns are the beams (width = @p config's height, the ring field = the
/// column in its first, middle and last rows; NaN where a beam had no return), as opposed to
/// Ouster's one row per beam (ring = row).
bool isFiringMajor(const ProjectionConfig& config, const PointView& points);

/// @brief The path a cloud takes under @p config: its mode, or for kAuto an organised grid of one
/// row per beam (or ring and column fields) -> organised, a ring field -> ring (a firing-major
/// grid too), otherwise spherical.
ProjectionMode resolveProjectionMode(const ProjectionConfig& config, const PointView& points);

/// @brief Builds panoramas with a fixed configuration (validated at construction).
class PanoramaBuilder {
 public:
  /// @brief Throws std::invalid_argument listing every problem of @p config.
  explicit PanoramaBuilder(const ProjectionConfig& config);

  /// @brief The panorama of one scan. Throws std::invalid_argument when the requested path
  /// cannot be used with this cloud (e.g. kOrganised on an unorganised cloud).
  Panorama build(const PointView& points) const;
  /// @brief Same, reusing the images of @p pano (no allocation when the size is unchanged).
  void build(const PointView& points, Panorama& pano) const;

  /// @brief resolveProjectionMode() with this builder's configuration.
  ProjectionMode resolveMode(const PointView& points) const {
    return resolveProjectionMode(config_, points);
  }

  const ProjectionConfig& config() const { return config_; }

 private:
  ProjectionConfig config_;
};

}  // namespace ilc
