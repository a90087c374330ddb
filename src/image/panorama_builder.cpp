#include "intensity_loop_closure/image/panorama_builder.h"

#include <stdexcept>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/image/intensity_mapping.h"
#include "intensity_loop_closure/image/row_filling.h"
#include "intensity_loop_closure/image/spherical_projection.h"

namespace ilc {

void finishPanorama(Panorama& pano, const ProjectionConfig& config) {
  if (config.fill_empty_rows) {
    const std::vector<int> empty = findEmptyRows(pano.mask, config.empty_row_ratio);
    const int filled = fillEmptyRows(pano, empty);
    pano.pixels_filled += filled;
    // Count the rows that actually received pixels (edge rows cannot be interpolated).
    for (int r : empty) {
      if (cv::countNonZero(pano.mask.row(r) == kPixelFilled) > 0) ++pano.empty_rows_filled;
    }
  }
  if (config.fill_isolated_pixels) {
    pano.pixels_filled += fillIsolatedPixels(pano, config.fill_max_range_ratio);
  }
  mapIntensity(pano.raw_intensity, pano.mask, config.intensity, pano.intensity);
}

PanoramaBuilder::PanoramaBuilder(const ProjectionConfig& config) : config_(config) {
  throwIfProblems(config_.validate(), "projection");
}

bool isFiringMajor(const ProjectionConfig& config, const PointView& points) {
  if (!points.organised() || points.ring == nullptr ||
      static_cast<int>(points.width) != config.height ||
      static_cast<int>(points.height) == config.height) {
    return false;
  }
  // Each row's column is the ring (velodyne_pointcloud sets it where there is no return too);
  // an Ouster grid's ring is its row. The first, middle and last rows are checked.
  for (const uint32_t row : {0U, points.height / 2, points.height - 1}) {
    const std::size_t first = static_cast<std::size_t>(row) * points.width;
    for (uint32_t col = 0; col < points.width; ++col) {
      if (points.ring[first + col] != col) return false;
    }
  }
  return true;
}

ProjectionMode resolveProjectionMode(const ProjectionConfig& config, const PointView& points) {
  if (config.mode != ProjectionMode::kAuto) return config.mode;
  // velodyne_pointcloud's organised cloud is a grid too, but of firings: its ring field places
  // each point, as for the unorganised cloud of the same driver.
  if (isFiringMajor(config, points)) return ProjectionMode::kRing;
  if (points.organised() || (points.ring != nullptr && points.column != nullptr)) {
    return ProjectionMode::kOrganised;
  }
  if (points.ring != nullptr) return ProjectionMode::kRing;
  return ProjectionMode::kSpherical;
}

Panorama PanoramaBuilder::build(const PointView& points) const {
  Panorama pano;
  build(points, pano);
  return pano;
}

void PanoramaBuilder::build(const PointView& points, Panorama& pano) const {
  const ProjectionMode mode = resolveMode(points);
  switch (mode) {
    case ProjectionMode::kOrganised:
      if (points.organised()) {
        // projectOrganised writes every pixel of a full grid: no clearing needed.
        resetPanorama(pano, static_cast<int>(points.height), static_cast<int>(points.width), false);
      } else if (points.ring != nullptr && points.column != nullptr) {
        resetPanorama(pano, config_.height, config_.width);
      } else {
        throw std::invalid_argument(
            "projection mode 'organised' needs an organised cloud (height > 1) or ring and "
            "column fields; this cloud has height " +
            std::to_string(points.height) + " and width " + std::to_string(points.width));
      }
      projectOrganised(points, config_, pano);
      break;
    case ProjectionMode::kRing:
      if (points.ring == nullptr) {
        throw std::invalid_argument(
            "projection mode 'ring' needs a ring field; this cloud has none");
      }
      resetPanorama(pano, config_.height, config_.width);
      projectRing(points, config_, pano);
      break;
    case ProjectionMode::kSpherical:
    case ProjectionMode::kAuto:
      resetPanorama(pano, config_.height, config_.width);
      projectSpherical(points, config_, pano);
      break;
  }
  pano.mode = mode;
  finishPanorama(pano, config_);
}

}  // namespace ilc
