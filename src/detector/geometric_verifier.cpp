#include "intensity_loop_closure/detector/geometric_verifier.h"

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/common/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace ilc {
namespace {

/// The pairs within sqrt(max_sq) of @p t (into @p out when given) and, into @p cost when
/// given, the MSAC cost of @p t (Torr & Zisserman 2000): sum over all pairs of min(e^2, max_sq),
/// which rewards both support and precision.
int countInliers(const Eigen::Isometry3d& t, const std::vector<Eigen::Vector3d>& src,
                 const std::vector<Eigen::Vector3d>& dst, double max_sq, std::vector<int>* out,
                 double* cost = nullptr) {
  int n = 0;
  double sum = 0.0;
  if (out != nullptr) out->clear();
  for (std::size_t i = 0; i < src.size(); ++i) {
    const double e = (t * src[i] - dst[i]).squaredNorm();
    sum += std::min(max_sq, e);
    if (e <= max_sq) {
      ++n;
      if (out != nullptr) out->push_back(static_cast<int>(i));
    }
  }
  if (cost != nullptr) *cost = sum;
  return n;
}

/// Every side of the triangle at least @p spread long, in both point sets.
bool wellSpread(const std::vector<Eigen::Vector3d>& p, const int* s, double spread) {
  const double sq = spread * spread;
  return (p[static_cast<std::size_t>(s[0])] - p[static_cast<std::size_t>(s[1])]).squaredNorm() >=
             sq &&
         (p[static_cast<std::size_t>(s[1])] - p[static_cast<std::size_t>(s[2])]).squaredNorm() >=
             sq &&
         (p[static_cast<std::size_t>(s[0])] - p[static_cast<std::size_t>(s[2])]).squaredNorm() >=
             sq;
}

}  // namespace

std::vector<std::string> VerifierConfig::validate() const {
  std::vector<std::string> problems;
  auto bad = [&](const std::string& name, double value, const std::string& allowed) {
    problems.push_back(describeProblem(name, value, allowed));
  };
  if (max_iterations < 1 || max_iterations > 1000000)
    bad("max_iterations", max_iterations, "1 to 1000000");
  if (!(confidence > 0.0 && confidence < 1.0)) bad("confidence", confidence, "between 0 and 1");
  if (!(inlier_distance > 0.0)) bad("inlier_distance", inlier_distance, "more than 0 metres");
  if (min_inliers < 3) bad("min_inliers", min_inliers, "3 or more");
  if (!(max_rotation_sd >= 0.0)) {
    bad("max_rotation_sd", max_rotation_sd, "0 (no limit) or more degrees");
  }
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) {
    bad("min_inlier_ratio", min_inlier_ratio, "0 to 1");
  }
  if (!(min_sample_spread >= 0.0)) bad("min_sample_spread", min_sample_spread, "0 or more metres");
  if (!(max_near_fraction >= 0.0 && max_near_fraction <= 1.0))
    bad("max_near_fraction", max_near_fraction, "0 (off) to 1");
  if (!(near_range >= 0.0)) bad("near_range", near_range, "0 or more metres");
  if (!(min_azimuth_span >= 0.0 && min_azimuth_span <= 360.0))
    bad("min_azimuth_span", min_azimuth_span, "0 (off) to 360 degrees");
  if (!(min_line_spread >= 0.0)) bad("min_line_spread", min_line_spread, "0 (off) or more metres");
  if (!(min_height_spread >= 0.0))
    bad("min_height_spread", min_height_spread, "0 (off) or more metres");
  if (!(min_keypoint_overlap >= 0.0 && min_keypoint_overlap <= 1.0))
    bad("min_keypoint_overlap", min_keypoint_overlap, "0 (off) to 1");
  if (!(min_panorama_overlap >= 0.0 && min_panorama_overlap <= 1.0))
    bad("min_panorama_overlap", min_panorama_overlap, "0 (off) to 1");
  if (!(overlap_distance > 0.0)) bad("overlap_distance", overlap_distance, "more than 0 metres");
  if (!(covariance_scale > 0.0) || !std::isfinite(covariance_scale))
    bad("covariance_scale", covariance_scale, "more than 0, finite");
  if (!(min_translation_sd >= 0.0) || !std::isfinite(min_translation_sd))
    bad("min_translation_sd", min_translation_sd, "0 or more metres");
  if (!(min_rotation_sd >= 0.0) || !std::isfinite(min_rotation_sd))
    bad("min_rotation_sd", min_rotation_sd, "0 or more degrees");
  if (!(translation_sd_per_m >= 0.0) || !std::isfinite(translation_sd_per_m))
    bad("translation_sd_per_m", translation_sd_per_m, "0 or more metres per metre");
  if (!(rotation_sd_per_m >= 0.0) || !std::isfinite(rotation_sd_per_m))
    bad("rotation_sd_per_m", rotation_sd_per_m, "0 or more degrees per metre");
  if (refine_iterations < 0 || refine_iterations > 100)
    bad("refine_iterations", refine_iterations, "0 to 100");
  return problems;
}

Eigen::Isometry3d fitRigid(const std::vector<Eigen::Vector3d>& src,
                           const std::vector<Eigen::Vector3d>& dst,
                           const std::vector<int>& indices) {
  Eigen::Vector3d mu_s = Eigen::Vector3d::Zero(), mu_d = Eigen::Vector3d::Zero();
  for (int i : indices) {
    mu_s += src[static_cast<std::size_t>(i)];
    mu_d += dst[static_cast<std::size_t>(i)];
  }
  const double n = static_cast<double>(indices.size());
  mu_s /= n;
  mu_d /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    cov += (dst[static_cast<std::size_t>(i)] - mu_d) *
           (src[static_cast<std::size_t>(i)] - mu_s).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  // Umeyama's correction: a reflection (det < 0) is turned into the nearest rotation.
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s(2, 2) = -1.0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = svd.matrixU() * s * svd.matrixV().transpose();
  t.translation() = mu_d - t.linear() * mu_s;
  return t;
}

double rotationStdDevDeg(const Eigen::Matrix<double, 6, 6>& covariance) {
  const Eigen::Matrix3d block = covariance.bottomRightCorner<3, 3>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (block + block.transpose()),
                                                           Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(eig.eigenvalues().maxCoeff(), 0.0)) * 180.0 / M_PI;
}

double symmetricRotationStdDevDeg(const Eigen::Isometry3d& transform,
                                  const std::vector<Eigen::Vector3d>& src,
                                  const std::vector<Eigen::Vector3d>& dst,
                                  const std::vector<int>& indices) {
  if (indices.size() < 3) return std::numeric_limits<double>::infinity();
  // With the translation free, the rotation's information is sum_i [c_i]x^T [c_i]x over the
  // centred points (the Schur complement of the fit's J^T J); [c]x^T [c]x = |c|^2 I - c c^T.
  // Taken over both sets (query points in the match frame, match points), a swap of the sides
  // only rotates M by R^T: same eigenvalues.
  Eigen::Vector3d mean_s = Eigen::Vector3d::Zero(), mean_d = Eigen::Vector3d::Zero();
  double ssr = 0.0;
  for (int i : indices) {
    const Eigen::Vector3d a = transform * src[static_cast<std::size_t>(i)];
    const Eigen::Vector3d& b = dst[static_cast<std::size_t>(i)];
    mean_s += a;
    mean_d += b;
    ssr += (a - b).squaredNorm();
  }
  const double n = static_cast<double>(indices.size());
  mean_s /= n;
  mean_d /= n;
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d a = transform * src[static_cast<std::size_t>(i)] - mean_s;
    const Eigen::Vector3d b = dst[static_cast<std::size_t>(i)] - mean_d;
    m += 0.5 * (a.squaredNorm() * Eigen::Matrix3d::Identity() - a * a.transpose());
    m += 0.5 * (b.squaredNorm() * Eigen::Matrix3d::Identity() - b * b.transpose());
  }
  const double dof = 3.0 * n - 6.0;
  const double sigma2 = dof > 0.0 ? std::max(ssr / dof, 1e-6) : 1.0;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m, Eigen::EigenvaluesOnly);
  const double lambda = eig.eigenvalues().minCoeff();
  if (!(lambda > 0.0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(sigma2 / lambda) * 180.0 / M_PI;
}

double keypointOverlap(const Eigen::Isometry3d& transform,
                       const std::vector<Eigen::Vector3d>& query,
                       const std::vector<Eigen::Vector3d>& match, double distance) {
  if (query.empty() || match.empty()) return 0.0;
  const double sq = distance * distance;
  std::vector<Eigen::Vector3d> moved;
  moved.reserve(query.size());
  for (const Eigen::Vector3d& p : query) moved.push_back(transform * p);
  // Brute force: a few hundred keypoints a side, and only for accepted fits.
  std::vector<char> match_hit(match.size(), 0);
  std::size_t query_hits = 0;
  for (const Eigen::Vector3d& p : moved) {
    bool hit = false;
    for (std::size_t j = 0; j < match.size(); ++j) {
      if ((p - match[j]).squaredNorm() <= sq) {
        hit = true;
        match_hit[j] = 1;
      }
    }
    if (hit) ++query_hits;
  }
  const auto match_hits =
      static_cast<std::size_t>(std::count(match_hit.begin(), match_hit.end(), 1));
  return std::min(static_cast<double>(query_hits) / static_cast<double>(query.size()),
                  static_cast<double>(match_hits) / static_cast<double>(match.size()));
}

InlierGeometry inlierGeometry(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<int>& indices, double near_range) {
  InlierGeometry g;
  if (indices.empty()) return g;
  const double n = static_cast<double>(indices.size());
  std::vector<double> azimuths, heights;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t near = 0;
  for (int i : indices) {
    const Eigen::Vector3d& p = points[static_cast<std::size_t>(i)];
    if (p.norm() < near_range) ++near;
    azimuths.push_back(std::atan2(p.y(), p.x()) * 180.0 / M_PI);
    heights.push_back(p.z());
    mean += p;
  }
  mean /= n;
  g.near_fraction = static_cast<double>(near) / n;
  std::sort(azimuths.begin(), azimuths.end());
  double gap = 360.0 - (azimuths.back() - azimuths.front());  // across +-180
  for (std::size_t k = 1; k < azimuths.size(); ++k)
    gap = std::max(gap, azimuths[k] - azimuths[k - 1]);
  g.azimuth_span_deg = 360.0 - gap;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d c = points[static_cast<std::size_t>(i)] - mean;
    cov += c * c.transpose();
  }
  cov /= n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov, Eigen::EigenvaluesOnly);
  g.line_spread = std::sqrt(std::max(eig.eigenvalues()(1), 0.0));  // ascending order
  g.height_spread = quantile(heights, 0.9) - quantile(heights, 0.1);
  return g;
}

Eigen::Matrix<double, 6, 6> fitCovariance(const Eigen::Isometry3d& transform,
                                          const std::vector<Eigen::Vector3d>& src,
                                          const std::vector<Eigen::Vector3d>& dst,
                                          const std::vector<int>& indices) {
  // Residual r_i = R p_i + t - q_i. For a perturbation (dt, dtheta) applied on the left,
  // dr/dt = I and dr/dtheta = -[R p_i]x (small angles: roll, pitch, yaw about x, y, z).
  Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
  double ssr = 0.0;
  for (int i : indices) {
    const Eigen::Vector3d rp = transform.linear() * src[static_cast<std::size_t>(i)];
    const Eigen::Vector3d r = rp + transform.translation() - dst[static_cast<std::size_t>(i)];
    ssr += r.squaredNorm();
    Eigen::Matrix<double, 3, 6> j;
    j.leftCols<3>() = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d skew;
    skew << 0.0, -rp.z(), rp.y(), rp.z(), 0.0, -rp.x(), -rp.y(), rp.x(), 0.0;
    j.rightCols<3>() = -skew;
    jtj += j.transpose() * j;
  }
  const double dof = 3.0 * static_cast<double>(indices.size()) - 6.0;
  const double sigma2 = dof > 0.0 ? std::max(ssr / dof, 1e-6) : 1.0;
  return sigma2 * jtj.completeOrthogonalDecomposition().pseudoInverse();
}

GeometricVerifier::GeometricVerifier(const VerifierConfig& config) : config_(config) {
  throwIfProblems(config_.validate(), "verification");
}

VerificationResult GeometricVerifier::verify(const std::vector<Eigen::Vector3d>& query_in,
                                             const std::vector<Eigen::Vector3d>& match_in) const {
  if (query_in.size() != match_in.size()) {
    throw std::invalid_argument("verify: " + std::to_string(query_in.size()) +
                                " query points but " + std::to_string(match_in.size()) +
                                " match points");
  }
  // The pairs in an order that swapping the sides does not change (by the sum of the two
  // points, which is symmetric), so that RANSAC draws the same samples for (A, B) and (B, A).
  std::vector<int> order(query_in.size());
  std::iota(order.begin(), order.end(), 0);
  const auto key = [&](int i) {
    const Eigen::Vector3d sum =
        query_in[static_cast<std::size_t>(i)] + match_in[static_cast<std::size_t>(i)];
    const double norms = query_in[static_cast<std::size_t>(i)].squaredNorm() +
                         match_in[static_cast<std::size_t>(i)].squaredNorm();
    return std::make_tuple(sum.x(), sum.y(), sum.z(), norms);
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) < key(b); });
  std::vector<Eigen::Vector3d> query, match;
  query.reserve(order.size());
  match.reserve(order.size());
  for (int i : order) {
    query.push_back(query_in[static_cast<std::size_t>(i)]);
    match.push_back(match_in[static_cast<std::size_t>(i)]);
  }
  VerificationResult result;
  const int n = static_cast<int>(query.size());
  result.correspondences = n;
  if (n < std::max(3, config_.min_inliers)) {
    result.reason = "too few correspondences (" + std::to_string(n) + ")";
    return result;
  }
  const double max_sq = config_.inlier_distance * config_.inlier_distance;
  std::mt19937 rng(config_.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best = 0;
  Eigen::Isometry3d best_t = Eigen::Isometry3d::Identity();
  std::vector<int> sample(3);
  int needed = config_.max_iterations;
  for (int it = 0; it < needed; ++it) {
    sample[0] = pick(rng);
    sample[1] = pick(rng);
    sample[2] = pick(rng);
    if (sample[0] == sample[1] || sample[1] == sample[2] || sample[0] == sample[2]) continue;
    if (!wellSpread(query, sample.data(), config_.min_sample_spread) ||
        !wellSpread(match, sample.data(), config_.min_sample_spread)) {
      continue;
    }
    const Eigen::Isometry3d t = fitRigid(query, match, sample);
    const int inliers = countInliers(t, query, match, max_sq, nullptr);
    if (inliers > best) {
      best = inliers;
      best_t = t;
      // Adaptive stopping (Fischler & Bolles): iterations for the given confidence.
      const double w = static_cast<double>(inliers) / n;
      const double p_good = w * w * w;
      if (p_good > 0.999999) {
        needed = it + 1;
      } else if (p_good > 0.0) {
        const double k = std::log(1.0 - config_.confidence) / std::log(1.0 - p_good);
        needed = std::min(config_.max_iterations, static_cast<int>(std::ceil(k)));
      }
    }
  }
  if (best < 3) {
    result.reason = "no consistent minimal set";
    return result;
  }
  // Refinement: the least-squares fit on the inliers replaces the hypothesis of three points
  // when it explains the pairs better by the MSAC cost, even if a pair or two then falls just
  // outside the inlier distance. (Requiring that no inlier be lost kept the three-point
  // hypothesis on three of test_loop_detector's eight KITTI views, 2-2.5 m away: 0.15-0.23 m
  // off, against at most 0.05 m for the fit.)
  std::vector<int> inliers;
  double cost = 0.0;
  countInliers(best_t, query, match, max_sq, &inliers, &cost);
  for (int r = 0; r < config_.refine_iterations; ++r) {
    const Eigen::Isometry3d refined = fitRigid(query, match, inliers);
    std::vector<int> again;
    double refined_cost = 0.0;
    countInliers(refined, query, match, max_sq, &again, &refined_cost);
    if (!(refined_cost < cost)) break;
    if (again.size() < 3) break;
    best_t = refined;
    cost = refined_cost;
    const bool same = again == inliers;
    inliers.swap(again);
    if (same) break;
  }
  result.transform = best_t;
  result.inliers = static_cast<int>(inliers.size());
  result.inlier_ratio = static_cast<double>(result.inliers) / n;
  double ssr = 0.0;
  for (int i : inliers) {
    ssr += (best_t * query[static_cast<std::size_t>(i)] - match[static_cast<std::size_t>(i)])
               .squaredNorm();
  }
  result.rmse = std::sqrt(ssr / std::max(1, result.inliers));
  result.covariance = config_.covariance_scale * fitCovariance(best_t, query, match, inliers);
  // The floors grow with the distance between the two sensors (the same for the inverse).
  const double apart = best_t.translation().norm();
  const double t_floor = config_.min_translation_sd + config_.translation_sd_per_m * apart;
  const double rot_floor =
      (config_.min_rotation_sd + config_.rotation_sd_per_m * apart) * M_PI / 180.0;
  for (int k = 0; k < 3; ++k) {
    result.covariance(k, k) += t_floor * t_floor;
    result.covariance(k + 3, k + 3) += rot_floor * rot_floor;
  }
  result.rotation_sd = symmetricRotationStdDevDeg(best_t, query, match, inliers);
  {
    const InlierGeometry gq = inlierGeometry(query, inliers, config_.near_range);
    const InlierGeometry gm = inlierGeometry(match, inliers, config_.near_range);
    result.geometry.near_fraction = std::max(gq.near_fraction, gm.near_fraction);
    result.geometry.azimuth_span_deg = std::min(gq.azimuth_span_deg, gm.azimuth_span_deg);
    result.geometry.line_spread = std::min(gq.line_spread, gm.line_spread);
    result.geometry.height_spread = std::min(gq.height_spread, gm.height_spread);
  }
  result.inlier_indices.clear();
  for (int i : inliers) result.inlier_indices.push_back(order[static_cast<std::size_t>(i)]);
  std::sort(result.inlier_indices.begin(), result.inlier_indices.end());
  const InlierGeometry& g = result.geometry;
  const auto text = [](double v) {
    std::ostringstream out;
    out.precision(3);
    out << v;
    return out.str();
  };
  if (result.inliers < config_.min_inliers) {
    result.reason = "too few inliers (" + std::to_string(result.inliers) + " < " +
                    std::to_string(config_.min_inliers) + ")";
  } else if (result.inlier_ratio < config_.min_inlier_ratio) {
    result.reason = "inlier ratio too low (" + std::to_string(result.inlier_ratio) + ")";
  } else if (config_.max_rotation_sd > 0.0 && !(result.rotation_sd <= config_.max_rotation_sd)) {
    result.reason = "rotation not determined (standard deviation " + text(result.rotation_sd) +
                    " deg > " + text(config_.max_rotation_sd) + ")";
  } else if (config_.max_near_fraction > 0.0 && g.near_fraction > config_.max_near_fraction) {
    result.reason = "inliers near the sensor (" + text(100.0 * g.near_fraction) + " % within " +
                    text(config_.near_range) + " m)";
  } else if (config_.min_azimuth_span > 0.0 && g.azimuth_span_deg < config_.min_azimuth_span) {
    result.reason = "inliers in one azimuth sector (" + text(g.azimuth_span_deg) + " deg)";
  } else if (config_.min_line_spread > 0.0 && g.line_spread < config_.min_line_spread) {
    result.reason = "inliers on a line (spread " + text(g.line_spread) + " m)";
  } else if (config_.min_height_spread > 0.0 && g.height_spread < config_.min_height_spread) {
    result.reason = "inliers on one height, e.g. only the ground (" + text(g.height_spread) + " m)";
  } else {
    result.accepted = true;
  }
  return result;
}

}  // namespace ilc
