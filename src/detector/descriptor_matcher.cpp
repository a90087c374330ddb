#include "intensity_loop_closure/detector/descriptor_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "intensity_loop_closure/common/descriptor_distance.h"

namespace ilc {
namespace {

/// Nearest and second-nearest distances of each row of one side.
struct Nearest {
  double best = std::numeric_limits<double>::infinity();
  double second = std::numeric_limits<double>::infinity();
  int index = -1;
  void offer(double d, int i) {
    if (d < best) {
      second = best;
      best = d;
      index = i;
    } else if (d < second) {
      second = d;
    }
  }
};

/// The pairs that pass the ratio test, the distance bound and the directions of @p config,
/// from the nearest and second-nearest of each row of both sides.
std::vector<std::pair<int, int>> matchWith(int rows_a, int rows_b,
                                           const std::vector<Nearest>& forward,
                                           const std::vector<Nearest>& backward,
                                           double max_distance, const MatcherConfig& config) {
  const auto passes = [&](const Nearest& n) {
    if (n.index < 0 || n.best > max_distance) return false;
    return !(config.ratio < 1.0 && std::isfinite(n.second) && n.best >= config.ratio * n.second);
  };
  std::vector<std::pair<int, int>> pairs;
  const bool both = config.directions == MatchDirections::kBoth;
  for (int i = 0; i < rows_a; ++i) {
    const Nearest& f = forward[static_cast<std::size_t>(i)];
    if (!passes(f)) continue;
    const Nearest& back = backward[static_cast<std::size_t>(f.index)];
    if ((config.mutual || both) && back.index != i) continue;
    if (both && !passes(back)) continue;
    pairs.emplace_back(i, f.index);
  }
  if (config.directions == MatchDirections::kEither) {
    // The pairs of the other direction too, so that the set does not depend on which scan is
    // the query (each direction's ratio test keeps pairs the other's rejects).
    for (int j = 0; j < rows_b; ++j) {
      const Nearest& b = backward[static_cast<std::size_t>(j)];
      if (!passes(b)) continue;
      if (config.mutual && forward[static_cast<std::size_t>(b.index)].index != j) continue;
      pairs.emplace_back(b.index, j);
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  }
  return pairs;
}

/// The pairs for any distance (floats): the nearest of both sides, then the decisions above.
template <typename Distance>
std::vector<std::pair<int, int>> matchWith(int rows_a, int rows_b, const Distance& distance,
                                           double max_distance, const MatcherConfig& config) {
  std::vector<Nearest> forward(static_cast<std::size_t>(rows_a));
  std::vector<Nearest> backward(static_cast<std::size_t>(rows_b));
  for (int i = 0; i < rows_a; ++i) {
    Nearest& f = forward[static_cast<std::size_t>(i)];
    for (int j = 0; j < rows_b; ++j) {
      const double d = distance(i, j);
      f.offer(d, j);
      backward[static_cast<std::size_t>(j)].offer(d, i);
    }
  }
  return matchWith(rows_a, rows_b, forward, backward, max_distance, config);
}

/// Nearest and second-nearest of integer distances; kNone stands for no distance (infinity).
struct NearestInt {
  static constexpr uint16_t kNone = UINT16_MAX;
  uint16_t best = kNone;
  uint16_t second = kNone;
  int index = -1;
  void offer(uint16_t d, int i) {
    if (d < second) {
      if (d < best) {
        second = best;
        best = d;
        index = i;
      } else {
        second = d;
      }
    }
  }
  /// Nearest's view: the same decisions on doubles.
  Nearest asNearest() const {
    Nearest n;
    n.index = index;
    if (index >= 0) n.best = best;
    if (second != kNone) n.second = second;
    return n;
  }
};

/// matchWith() for a table of Hamming distances (rows_a x rows_b, row-major, each below kNone):
/// the same pairs, from integer comparisons and one pass over the table.
std::vector<std::pair<int, int>> matchTable(const std::vector<uint16_t>& table, int rows_a,
                                            int rows_b, double max_distance,
                                            const MatcherConfig& config) {
  const auto nb = static_cast<std::size_t>(rows_b);
  std::vector<NearestInt> backward(nb);
  std::vector<Nearest> forward(static_cast<std::size_t>(rows_a));
  const uint16_t* row = table.data();
  for (int i = 0; i < rows_a; ++i, row += nb) {
    NearestInt f;
    NearestInt* back = backward.data();
    for (std::size_t j = 0; j < nb; ++j) {
      const uint16_t d = row[j];
      f.offer(d, static_cast<int>(j));
      back[j].offer(d, i);
    }
    forward[static_cast<std::size_t>(i)] = f.asNearest();
  }
  std::vector<Nearest> back(nb);
  for (std::size_t j = 0; j < nb; ++j) back[j] = backward[j].asNearest();
  // The decisions of matchWith() on the nearest of both sides.
  return matchWith(rows_a, rows_b, forward, back, max_distance, config);
}

/// Every Hamming distance between the rows of @p a and @p b (a.rows x b.rows, row-major), in one
/// ILC_POPCNT_CLONES function: inlined into the matcher's lambdas, the distances would take the
/// baseline target's software popcount instead of the POPCNT instruction.
ILC_POPCNT_CLONES void hammingTable(const cv::Mat& a, const cv::Mat& b,
                                    std::vector<uint16_t>& table) {
  const auto bytes = static_cast<std::size_t>(a.cols);
  const auto rows_b = static_cast<std::size_t>(b.rows);
  table.resize(static_cast<std::size_t>(a.rows) * rows_b);
  uint16_t* out = table.data();
  for (int i = 0; i < a.rows; ++i, out += rows_b) {
    const uint8_t* row = a.ptr(i);
    if (bytes == 32) {
      for (std::size_t j = 0; j < rows_b; ++j)
        out[j] = static_cast<uint16_t>(hammingDistanceFixed<4>(row, b.ptr(static_cast<int>(j))));
    } else if (bytes == 64) {
      for (std::size_t j = 0; j < rows_b; ++j)
        out[j] = static_cast<uint16_t>(hammingDistanceFixed<8>(row, b.ptr(static_cast<int>(j))));
    } else {
      for (std::size_t j = 0; j < rows_b; ++j)
        out[j] = static_cast<uint16_t>(hammingDistance(row, b.ptr(static_cast<int>(j)), bytes));
    }
  }
}

}  // namespace

std::vector<std::pair<int, int>> matchDescriptors(const cv::Mat& query, const cv::Mat& candidate,
                                                  const MatcherConfig& config) {
  if (query.empty() || candidate.empty()) return {};
  if (query.type() != candidate.type() || query.cols != candidate.cols) {
    throw std::invalid_argument("matchDescriptors: descriptors of different formats");
  }
  const cv::Mat a = query.isContinuous() ? query : query.clone();
  const cv::Mat b = candidate.isContinuous() ? candidate : candidate.clone();
  if (a.type() == CV_8UC1) {
    const auto bytes = static_cast<std::size_t>(a.cols);
    // max_hamming is per 256 bits (ORB's length): longer descriptors get proportionally more.
    const double max_d = config.max_hamming * static_cast<double>(8 * bytes) / 256.0;
    if (bytes > 8000) throw std::invalid_argument("matchDescriptors: descriptors over 8000 bytes");
    std::vector<uint16_t> table;
    hammingTable(a, b, table);
    return matchTable(table, a.rows, b.rows, max_d, config);
  }
  if (a.type() != CV_32FC1) throw std::invalid_argument("matchDescriptors: unsupported type");
  const auto dims = static_cast<std::size_t>(a.cols);
  const double max_sq = config.max_l2 * config.max_l2;
  // Squared distances keep the order; the ratio test is applied to distances, so compare the
  // squares with the squared ratio.
  MatcherConfig squared = config;
  squared.ratio = config.ratio * config.ratio;
  return matchWith(
      a.rows, b.rows,
      [&](int i, int j) {
        return double(squaredL2Distance(a.ptr<float>(i), b.ptr<float>(j), dims));
      },
      max_sq, squared);
}

std::vector<std::pair<int, int>> guidedMatches(const cv::Mat& query,
                                               const std::vector<cv::Point3f>& query_points,
                                               const cv::Mat& candidate,
                                               const std::vector<cv::Point3f>& candidate_points,
                                               const Eigen::Isometry3d& prior, double radius,
                                               const MatcherConfig& config) {
  if (query.empty() || candidate.empty()) return {};
  if (query.type() != candidate.type() || query.cols != candidate.cols ||
      (query.type() != CV_8UC1 && query.type() != CV_32FC1)) {
    throw std::invalid_argument("guidedMatches: descriptors of different or unsupported formats");
  }
  if (query_points.size() != static_cast<std::size_t>(query.rows) ||
      candidate_points.size() != static_cast<std::size_t>(candidate.rows)) {
    throw std::invalid_argument("guidedMatches: one point per descriptor row is needed");
  }
  const cv::Mat a = query.isContinuous() ? query : query.clone();
  const cv::Mat b = candidate.isContinuous() ? candidate : candidate.clone();
  const bool binary = a.type() == CV_8UC1;
  const auto cols = static_cast<std::size_t>(a.cols);  // bytes or floats
  const double max_d =
      binary ? config.max_hamming * static_cast<double>(8 * cols) / 256.0 : config.max_l2;
  const auto distance = [&](int i, int j) {
    if (binary) return double(hammingDistance(a.ptr(i), b.ptr(j), cols));
    return std::sqrt(double(squaredL2Distance(a.ptr<float>(i), b.ptr<float>(j), cols)));
  };
  const double radius_sq = radius * radius;
  std::vector<Nearest> forward(static_cast<std::size_t>(a.rows));
  std::vector<Nearest> backward(static_cast<std::size_t>(b.rows));
  for (int i = 0; i < a.rows; ++i) {
    const cv::Point3f& q = query_points[static_cast<std::size_t>(i)];
    if (!std::isfinite(q.x)) continue;
    const Eigen::Vector3d moved = prior * Eigen::Vector3d(q.x, q.y, q.z);
    for (int j = 0; j < b.rows; ++j) {
      const cv::Point3f& m = candidate_points[static_cast<std::size_t>(j)];
      if (!std::isfinite(m.x)) continue;
      if ((moved - Eigen::Vector3d(m.x, m.y, m.z)).squaredNorm() > radius_sq) continue;
      const double d = distance(i, j);
      forward[static_cast<std::size_t>(i)].offer(d, j);
      backward[static_cast<std::size_t>(j)].offer(d, i);
    }
  }
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < a.rows; ++i) {
    const Nearest& f = forward[static_cast<std::size_t>(i)];
    if (f.index < 0 || f.best > max_d) continue;
    if (backward[static_cast<std::size_t>(f.index)].index != i) continue;
    pairs.emplace_back(i, f.index);
  }
  return pairs;
}

}  // namespace ilc
