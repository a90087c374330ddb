#include "intensity_loop_closure/image/point_buffer.h"

#include <algorithm>

namespace ilc {

void PointBuffer::resize(std::size_t n, bool with_ring, bool with_column) {
  x.resize(n);
  y.resize(n);
  z.resize(n);
  intensity.resize(n);
  valid.assign(n, 1);
  ring.resize(with_ring ? n : 0);
  column.resize(with_column ? n : 0);
  time.clear();
  height = 1;
  width = static_cast<uint32_t>(n);
}

PointView PointBuffer::view() const {
  PointView v;
  v.size = x.size();
  v.x = x.data();
  v.y = y.data();
  v.z = z.data();
  v.intensity = intensity.data();
  v.ring = ring.empty() ? nullptr : ring.data();
  v.column = column.empty() ? nullptr : column.data();
  v.valid = valid.empty() ? nullptr : valid.data();
  v.time = time.size() == x.size() && !time.empty() ? time.data() : nullptr;
  v.height = height;
  v.width = width;
  return v;
}

PointBuffer PointBuffer::fromView(const PointView& view) {
  PointBuffer out;
  const std::size_t n = view.size;
  out.resize(n, view.ring != nullptr, view.column != nullptr);
  std::copy_n(view.x, n, out.x.begin());
  std::copy_n(view.y, n, out.y.begin());
  std::copy_n(view.z, n, out.z.begin());
  std::copy_n(view.intensity, n, out.intensity.begin());
  if (view.ring != nullptr) {
    std::copy_n(view.ring, n, out.ring.begin());
  }
  if (view.column != nullptr) {
    std::copy_n(view.column, n, out.column.begin());
  }
  if (view.time != nullptr) out.time.assign(view.time, view.time + n);
  for (std::size_t i = 0; i < n; ++i) {
    out.valid[i] = static_cast<uint8_t>(view.isValid(i) ? 1 : 0);
  }
  out.height = view.height;
  out.width = view.width;
  return out;
}

}  // namespace ilc
