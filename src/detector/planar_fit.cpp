#include "intensity_loop_closure/detector/planar_fit.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <tuple>

namespace ilc {
namespace {

cv::Point2d toD(const cv::Point2f& p) { return {p.x, p.y}; }

/// The correspondences within @p distance of the motion, ascending.
std::vector<int> inliersOf(const PlanarFit& f, const std::vector<cv::Point2f>& query,
                           const std::vector<cv::Point2f>& match, double distance) {
  std::vector<int> in;
  const double max_sq = distance * distance;
  for (std::size_t i = 0; i < query.size(); ++i) {
    const cv::Point2d d = f.apply(toD(query[i])) - toD(match[i]);
    if (d.dot(d) <= max_sq) in.push_back(static_cast<int>(i));
  }
  return in;
}

}  // namespace

cv::Point2d PlanarFit::apply(const cv::Point2d& p) const {
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  return {c * p.x - s * p.y + x, s * p.x + c * p.y + y};
}

PlanarFit fitPlanar(const std::vector<cv::Point2f>& query, const std::vector<cv::Point2f>& match,
                    const std::vector<int>& indices) {
  if (indices.size() < 2) throw std::invalid_argument("fitPlanar: needs at least 2 points");
  cv::Point2d cq(0, 0);
  cv::Point2d cm(0, 0);
  for (const int i : indices) {
    cq += toD(query[static_cast<std::size_t>(i)]);
    cm += toD(match[static_cast<std::size_t>(i)]);
  }
  const double n = static_cast<double>(indices.size());
  cq *= 1.0 / n;
  cm *= 1.0 / n;
  // The angle maximising sum m_i . R q_i (centred): atan2 of the cross and dot sums.
  double dot = 0.0;
  double cross = 0.0;
  for (const int i : indices) {
    const cv::Point2d q = toD(query[static_cast<std::size_t>(i)]) - cq;
    const cv::Point2d m = toD(match[static_cast<std::size_t>(i)]) - cm;
    dot += q.x * m.x + q.y * m.y;
    cross += q.x * m.y - q.y * m.x;
  }
  PlanarFit f;
  f.yaw = std::atan2(cross, dot);
  const double c = std::cos(f.yaw);
  const double s = std::sin(f.yaw);
  f.x = cm.x - (c * cq.x - s * cq.y);
  f.y = cm.y - (s * cq.x + c * cq.y);
  return f;
}

PlanarFit ransacPlanar(const std::vector<cv::Point2f>& query_in,
                       const std::vector<cv::Point2f>& match_in, double inlier_distance,
                       int iterations, uint32_t seed) {
  if (query_in.size() != match_in.size()) {
    throw std::invalid_argument("ransacPlanar: " + std::to_string(query_in.size()) +
                                " query points but " + std::to_string(match_in.size()) +
                                " match points");
  }
  PlanarFit best;
  const int n = static_cast<int>(query_in.size());
  if (n < 2) return best;
  // The order of the pairs by the sum of their two points (symmetric in the sides).
  std::vector<int> order(query_in.size());
  std::iota(order.begin(), order.end(), 0);
  const auto key = [&](int i) {
    const cv::Point2f& q = query_in[static_cast<std::size_t>(i)];
    const cv::Point2f& m = match_in[static_cast<std::size_t>(i)];
    return std::make_tuple(q.x + m.x, q.y + m.y, q.dot(q) + m.dot(m));
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) < key(b); });
  std::vector<cv::Point2f> query, match;
  for (const int i : order) {
    query.push_back(query_in[static_cast<std::size_t>(i)]);
    match.push_back(match_in[static_cast<std::size_t>(i)]);
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  const double min_sq = 4.0 * inlier_distance * inlier_distance;
  std::vector<int> best_in;
  for (int it = 0; it < iterations; ++it) {
    const int a = pick(rng);
    const int b = pick(rng);
    if (a == b) continue;
    const cv::Point2d dq =
        toD(query[static_cast<std::size_t>(a)]) - toD(query[static_cast<std::size_t>(b)]);
    const cv::Point2d dm =
        toD(match[static_cast<std::size_t>(a)]) - toD(match[static_cast<std::size_t>(b)]);
    const double lq = std::sqrt(dq.dot(dq));
    const double lm = std::sqrt(dm.dot(dm));
    if (lq * lq < min_sq || std::abs(lq - lm) > inlier_distance) continue;
    const PlanarFit f = fitPlanar(query, match, {a, b});
    std::vector<int> in = inliersOf(f, query, match, inlier_distance);
    if (in.size() > best_in.size()) {
      best_in = std::move(in);
      best = f;
    }
  }
  if (best_in.size() < 2) return PlanarFit();
  for (int refit = 0; refit < 2; ++refit) {
    const PlanarFit f = fitPlanar(query, match, best_in);
    std::vector<int> in = inliersOf(f, query, match, inlier_distance);
    if (in.size() < best_in.size() || in.size() < 2) break;
    best = f;
    best_in = std::move(in);
  }
  best.inliers = static_cast<int>(best_in.size());
  for (const int i : best_in) best.inlier_indices.push_back(order[static_cast<std::size_t>(i)]);
  std::sort(best.inlier_indices.begin(), best.inlier_indices.end());
  return best;
}

}  // namespace ilc
