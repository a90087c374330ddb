#pragma once
/// @file point_view.h
/// @brief A plain, non-owning view of one LiDAR scan: the input of the whole core.

#include <cstddef>
#include <cstdint>

namespace ilc {

/// @brief Non-owning structure-of-arrays view of the points of one scan.
///
/// Coordinates are metres in the sensor frame (x forward, y left, z up); intensity is in the
/// sensor's own units (e.g. Ouster signal photons, Velodyne 0-255). Optional arrays are null
/// when the driver does not provide them.
struct PointView {
  std::size_t size = 0;              ///< number of points
  const float* x = nullptr;          ///< metres
  const float* y = nullptr;          ///< metres
  const float* z = nullptr;          ///< metres
  const float* intensity = nullptr;  ///< sensor units
  const uint16_t* ring = nullptr;    ///< beam index per point (driver numbering), optional
  const uint16_t* column = nullptr;  ///< column index per point, optional
  const uint8_t* valid = nullptr;    ///< 0 = no return; null means "valid where finite"
  const float* time = nullptr;  ///< seconds from the cloud's stamp at which the point was measured
  uint32_t height = 1;          ///< organised layout: rows (beams); 1 when unorganised
  uint32_t width = 0;           ///< organised layout: columns; point i is (i / width, i % width)

  /// @brief True when the points form a height x width grid (one row per beam).
  bool organised() const {
    return height > 1 && width > 0 && static_cast<std::size_t>(height) * width == size;
  }
  /// @brief True when point @p i is marked as a return (does not check finiteness).
  bool isValid(std::size_t i) const { return valid == nullptr || valid[i] != 0; }
};

}  // namespace ilc
