#pragma once
/// @file point_buffer.h
/// @brief Owning storage for one scan's points, with a PointView onto it.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "intensity_loop_closure/image/point_view.h"

namespace ilc {

/// @brief Owns the arrays of one scan (structure of arrays, as PointView expects).
struct PointBuffer {
  std::vector<float> x, y, z;    ///< metres
  std::vector<float> intensity;  ///< sensor units
  std::vector<uint16_t> ring;    ///< empty when the source has no beam index
  std::vector<uint16_t> column;  ///< empty when the source has no column index
  std::vector<uint8_t> valid;    ///< 1 = return, 0 = no return
  std::vector<float> time;       ///< seconds from the cloud's stamp; empty when the source has none
  uint32_t height = 1;           ///< rows of an organised cloud (1 when unorganised)
  uint32_t width = 0;            ///< columns of an organised cloud (size when unorganised)

  /// @brief Resizes every array to @p n points; ring/column arrays only when requested, and
  /// clears the time array (the decoder fills it when the cloud has per-point times).
  void resize(std::size_t n, bool with_ring, bool with_column);
  std::size_t size() const { return x.size(); }
  /// @brief A view onto the arrays; valid while the buffer is neither resized nor destroyed.
  PointView view() const;
  /// @brief Copies a view into a new buffer.
  static PointBuffer fromView(const PointView& view);
};

}  // namespace ilc
