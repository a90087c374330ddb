#include "intensity_loop_closure/ros/timing_window.h"

#include <algorithm>
#include <cmath>

namespace ilc {

TimingWindow::TimingWindow(std::size_t capacity) : samples_(capacity < 1 ? 1 : capacity, 0.0) {}

void TimingWindow::add(double value) {
  samples_[next_] = value;
  next_ = (next_ + 1) % samples_.size();
  size_ = std::min(size_ + 1, samples_.size());
}

std::vector<double> TimingWindow::sorted() const {
  std::vector<double> s(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(size_));
  std::sort(s.begin(), s.end());
  return s;
}

double TimingWindow::median() const {
  if (size_ == 0) return 0.0;
  const std::vector<double> s = sorted();
  const std::size_t m = size_ / 2;
  return size_ % 2 == 1 ? s[m] : 0.5 * (s[m - 1] + s[m]);
}

double TimingWindow::percentile(double p) const {
  if (size_ == 0) return 0.0;
  const std::vector<double> s = sorted();
  const double rank = std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(size_));
  const std::size_t k = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return s[std::min(k, size_ - 1)];
}

double TimingWindow::max() const {
  if (size_ == 0) return 0.0;
  return *std::max_element(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(size_));
}

}  // namespace ilc
