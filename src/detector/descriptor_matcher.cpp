#include "intensity_loop_closure/detector/descriptor_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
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

/// The Hamming distances of row @p a to every row of @p b, into @p out (b.rows entries), for
/// descriptors other than 32 bytes (those go through hamming256Rows()).
ILC_ALWAYS_INLINE void hammingRow(const uint8_t* a, const cv::Mat& b, std::size_t bytes,
                                  uint16_t* out) {
  const auto rows_b = static_cast<std::size_t>(b.rows);
  const uint8_t* row = b.ptr(0);  // continuous: row j at row + j * bytes
  if (bytes == 64) {
    for (std::size_t j = 0; j < rows_b; ++j)
      out[j] = static_cast<uint16_t>(hammingDistanceFixed<8>(a, row + j * 64));
  } else {
    for (std::size_t j = 0; j < rows_b; ++j)
      out[j] = static_cast<uint16_t>(hammingDistance(a, row + j * bytes, bytes));
  }
}

/// The Hamming distances of a 256-bit query row (four 64-bit words @p q) to @p nb rows kept as
/// four arrays (word w of row j at words[w * nb + j]): in this layout the loop is four XORs and
/// popcounts per row across the arrays, which a vector popcount does 8 rows at a time.
ILC_ALWAYS_INLINE void hamming256Rows(const uint64_t* q, const uint64_t* words, std::size_t nb,
                                      uint16_t* out) {
  const uint64_t* const w0 = words;
  const uint64_t* const w1 = words + nb;
  const uint64_t* const w2 = words + 2 * nb;
  const uint64_t* const w3 = words + 3 * nb;
  const uint64_t q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
  for (std::size_t j = 0; j < nb; ++j) {
    const uint64_t d = static_cast<uint64_t>(__builtin_popcountll(q0 ^ w0[j])) +
                       static_cast<uint64_t>(__builtin_popcountll(q1 ^ w1[j])) +
                       static_cast<uint64_t>(__builtin_popcountll(q2 ^ w2[j])) +
                       static_cast<uint64_t>(__builtin_popcountll(q3 ^ w3[j]));
    out[j] = static_cast<uint16_t>(d);
  }
}

/// matchWith() for binary descriptors (continuous, at most 8000 bytes, so that every distance
/// is below kNone, and fewer than 65535 rows a side, so that row indices fit beside them): the
/// distances of one query row at a time, the nearest and second-nearest of each side from
/// branch-free integer minima (the first of equal nearest wins, as Nearest::offer() decides), then
/// the same decisions. Compiled as the functions below: the baseline target's software popcount
/// would cost several times more.
ILC_ALWAYS_INLINE std::vector<std::pair<int, int>> matchBinaryBody(const cv::Mat& a,
                                                                   const cv::Mat& b,
                                                                   double max_distance,
                                                                   const MatcherConfig& config) {
  constexpr uint16_t kNone = UINT16_MAX;
  const auto bytes = static_cast<std::size_t>(a.cols);
  const auto na = static_cast<std::size_t>(a.rows);
  const auto nb = static_cast<std::size_t>(b.rows);
  const auto nb16 = static_cast<uint16_t>(b.rows);
  std::vector<uint16_t> row(nb);
  std::vector<uint16_t> back_best(nb, kNone), back_second(nb, kNone);
  std::vector<uint16_t> back_index(nb, kNone);
  std::vector<Nearest> forward(na);
  uint16_t* const d = row.data();
  uint16_t* const bb = back_best.data();
  uint16_t* const bs = back_second.data();
  uint16_t* const bi = back_index.data();
  // 32-byte descriptors (ORB): the candidate's rows as four arrays of words.
  std::vector<uint64_t> words;
  if (bytes == 32) {
    words.resize(4 * nb);
    for (std::size_t j = 0; j < nb; ++j) {
      for (std::size_t w = 0; w < 4; ++w) {
        std::memcpy(&words[w * nb + j], b.ptr(static_cast<int>(j)) + 8 * w, 8);
      }
    }
  }
  for (std::size_t i = 0; i < na; ++i) {
    if (bytes == 32) {
      uint64_t q[4];
      std::memcpy(q, a.ptr(static_cast<int>(i)), 32);
      hamming256Rows(q, words.data(), nb, d);
    } else {
      hammingRow(a.ptr(static_cast<int>(i)), b, bytes, d);
    }
    // This row's nearest (the first of the smallest), and the smallest of the others: three
    // passes of minima, which the compiler vectorises.
    uint16_t best = kNone;
    for (std::size_t j = 0; j < nb; ++j) best = d[j] < best ? d[j] : best;
    uint16_t first = kNone;
    for (uint16_t j = 0; j < nb16; ++j) {
      const auto mask = static_cast<uint16_t>(-static_cast<int>(d[j] == best));
      const auto c = static_cast<uint16_t>((j & mask) | (kNone & ~mask));
      first = c < first ? c : first;
    }
    const std::size_t index = first;
    uint16_t second = kNone;
    for (uint16_t j = 0; j < nb16; ++j) {
      const auto mask = static_cast<uint16_t>(-static_cast<int>(j == first));
      const auto c = static_cast<uint16_t>(d[j] | mask);  // kNone at the nearest
      second = c < second ? c : second;
    }
    Nearest& f = forward[i];
    f.index = static_cast<int>(index);
    f.best = best;
    if (second != kNone) f.second = second;
    // Every candidate row's nearest so far: rows of the query come in order, so a strictly
    // smaller distance takes the place (Nearest::offer() without its branches).
    const auto qi = static_cast<uint16_t>(i);
    for (std::size_t j = 0; j < nb; ++j) {
      const uint16_t v = d[j];
      const auto closer = static_cast<uint16_t>(-static_cast<int>(v < bb[j]));  // all ones or 0
      const uint16_t kept = bs[j] < v ? bs[j] : v;
      bs[j] = static_cast<uint16_t>((bb[j] & closer) | (kept & ~closer));
      bb[j] = static_cast<uint16_t>((v & closer) | (bb[j] & ~closer));
      bi[j] = static_cast<uint16_t>((qi & closer) | (bi[j] & ~closer));
    }
  }
  std::vector<Nearest> backward(nb);
  for (std::size_t j = 0; j < nb; ++j) {
    Nearest& n = backward[j];
    n.index = bi[j];  // every row was offered: na >= 1
    n.best = bb[j];
    if (bs[j] != kNone) n.second = bs[j];
  }
  return matchWith(a.rows, b.rows, forward, backward, max_distance, config);
}

ILC_POPCNT_CLONES std::vector<std::pair<int, int>> matchBinaryScalar(const cv::Mat& a,
                                                                     const cv::Mat& b,
                                                                     double max_distance,
                                                                     const MatcherConfig& config) {
  return matchBinaryBody(a, b, max_distance, config);
}

#if ILC_HAS_VECTOR_POPCNT_TARGET
/// With AVX-512 (vectorPopcount()): the distances 8 rows per popcount instruction, the minima
/// 32 distances per instruction.
ILC_VECTOR_POPCNT_TARGET std::vector<std::pair<int, int>> matchBinaryVector(
    const cv::Mat& a, const cv::Mat& b, double max_distance, const MatcherConfig& config) {
  return matchBinaryBody(a, b, max_distance, config);
}
#endif

std::vector<std::pair<int, int>> matchBinary(const cv::Mat& a, const cv::Mat& b,
                                             double max_distance, const MatcherConfig& config) {
#if ILC_HAS_VECTOR_POPCNT_TARGET
  if (vectorPopcount()) return matchBinaryVector(a, b, max_distance, config);
#endif
  return matchBinaryScalar(a, b, max_distance, config);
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
    if (a.rows < UINT16_MAX && b.rows < UINT16_MAX) return matchBinary(a, b, max_d, config);
    return matchWith(  // row indices beyond 16 bits: the plain loop
        a.rows, b.rows,
        [&](int i, int j) { return double(hammingDistance(a.ptr(i), b.ptr(j), bytes)); }, max_d,
        config);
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

// Compiled with and without POPCNT (ILC_POPCNT_CLONES): its Hamming distances are inlined here.
ILC_POPCNT_CLONES std::vector<std::pair<int, int>> guidedMatches(
    const cv::Mat& query, const std::vector<cv::Point3f>& query_points, const cv::Mat& candidate,
    const std::vector<cv::Point3f>& candidate_points, const Eigen::Isometry3d& prior, double radius,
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
