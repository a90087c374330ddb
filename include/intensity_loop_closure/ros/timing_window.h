#pragma once
/// @file timing_window.h
/// @brief Median, 95th percentile and maximum of the most recent N samples (milliseconds per
/// scan in the nodelet's status).

#include <cstddef>
#include <vector>

namespace ilc {

/// @brief The last @p capacity samples of one quantity.
class TimingWindow {
 public:
  explicit TimingWindow(std::size_t capacity = 200);

  void add(double value);
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return samples_.size(); }
  /// @brief Median (mean of the two middle samples for an even count); 0 when empty.
  double median() const;
  /// @brief Nearest-rank percentile, @p p in [0, 1]: the smallest sample with at least p of the
  /// samples at or below it; 0 when empty.
  double percentile(double p) const;
  double max() const;

 private:
  std::vector<double> sorted() const;

  std::vector<double> samples_;  ///< ring buffer
  std::size_t next_ = 0;
  std::size_t size_ = 0;
};

}  // namespace ilc
