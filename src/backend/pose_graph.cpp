#include "intensity_loop_closure/backend/pose_graph.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/version.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <utility>

#include <Eigen/Cholesky>

#include "intensity_loop_closure/common/config_problems.h"
#include "intensity_loop_closure/common/enum_names.h"

// Ceres 2.1 replaced LocalParameterization by Manifold (and 2.2 removed the former); Ubuntu
// 20.04's Ceres 1.14 has only LocalParameterization.
#if CERES_VERSION_MAJOR > 2 || (CERES_VERSION_MAJOR == 2 && CERES_VERSION_MINOR >= 1)
#define ILC_CERES_HAS_MANIFOLD 1
#else
#define ILC_CERES_HAS_MANIFOLD 0
#endif

namespace ilc {
namespace {

constexpr EnumName<RobustLoss> kLossNames[] = {
    {"none", RobustLoss::kNone}, {"huber", RobustLoss::kHuber}, {"cauchy", RobustLoss::kCauchy}};

/// Below this robust weight a loop edge counts as rejected by the backend.
constexpr double kDownweighted = 0.5;

/// The error of an edge a -> b (see pose_graph.h): the estimate T_ab = T_a^-1 T_b against the
/// measurement, e = (t_est - t_meas, Log(R_est R_meas^T)), whitened by the square root of the
/// information: r = L^T e with Sigma^-1 = L L^T, so |r|^2 = e^T Sigma^-1 e.
class RelativePoseError {
 public:
  RelativePoseError(const Eigen::Isometry3d& measured, const Eigen::Matrix<double, 6, 6>& sqrt_info)
      : t_meas_(measured.translation()),
        q_meas_inv_(Eigen::Quaterniond(measured.linear()).conjugate()),
        sqrt_info_(sqrt_info) {}

  /// Positions in metres, quaternions in Eigen's (x, y, z, w) order.
  template <typename T>
  bool operator()(const T* p_a_ptr, const T* q_a_ptr, const T* p_b_ptr, const T* q_b_ptr,
                  T* residual_ptr) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_a(p_a_ptr), p_b(p_b_ptr);
    const Eigen::Map<const Eigen::Quaternion<T>> q_a(q_a_ptr), q_b(q_b_ptr);
    const Eigen::Quaternion<T> q_a_inv = q_a.conjugate();
    const Eigen::Matrix<T, 3, 1> t_est = q_a_inv * (p_b - p_a);
    const Eigen::Quaternion<T> q_err = (q_a_inv * q_b) * q_meas_inv_.template cast<T>();
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = t_est - t_meas_.template cast<T>();
    // Log via the angle-axis of the quaternion; Ceres' conversion takes (w, x, y, z) and picks
    // the shorter rotation for either sign of w.
    const T wxyz[4] = {q_err.w(), q_err.x(), q_err.y(), q_err.z()};
    T log[3];
    ceres::QuaternionToAngleAxis(wxyz, log);
    e(3) = log[0];
    e(4) = log[1];
    e(5) = log[2];
    Eigen::Map<Eigen::Matrix<T, 6, 1>> residual(residual_ptr);
    residual = sqrt_info_.template cast<T>() * e;
    return true;
  }

 private:
  Eigen::Vector3d t_meas_;
  Eigen::Quaterniond q_meas_inv_;
  Eigen::Matrix<double, 6, 6> sqrt_info_;
};

/// L^T for Sigma^-1 = L L^T; throws std::invalid_argument unless @p covariance is finite,
/// symmetric and positive definite.
Eigen::Matrix<double, 6, 6> sqrtInformation(const Covariance6& covariance, const char* what) {
  if (!covariance.allFinite()) {
    throw std::invalid_argument(std::string(what) + ": the covariance is not finite");
  }
  const double scale = covariance.cwiseAbs().maxCoeff();
  if (!((covariance - covariance.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale)) {
    throw std::invalid_argument(std::string(what) + ": the covariance is not symmetric");
  }
  const Eigen::LLT<Covariance6> llt_cov(covariance);
  if (llt_cov.info() != Eigen::Success) {
    throw std::invalid_argument(std::string(what) + ": the covariance is not positive definite");
  }
  const Covariance6 information = llt_cov.solve(Covariance6::Identity());
  const Eigen::LLT<Covariance6> llt_info(0.5 * (information + information.transpose()));
  if (llt_info.info() != Eigen::Success) {
    throw std::invalid_argument(std::string(what) +
                                ": the covariance is too ill-conditioned to invert");
  }
  return llt_info.matrixL().transpose();
}

std::unique_ptr<ceres::LossFunction> makeLoss(RobustLoss kind, double scale) {
  switch (kind) {
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    case RobustLoss::kNone:
      break;
  }
  return nullptr;
}

}  // namespace

RobustLoss parseRobustLoss(const std::string& text) {
  return parseEnum(text, "robust loss", kLossNames);
}
std::string toString(RobustLoss loss) { return enumName(loss, kLossNames); }

std::vector<std::string> PoseGraphConfig::validate() const {
  std::vector<std::string> problems;
  if (loop_loss != RobustLoss::kNone && !(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    problems.push_back(
        describeProblem("loss_scale", loss_scale, "more than 0 (whitened units) with a loss"));
  }
  if (max_iterations < 1 || max_iterations > 10000) {
    problems.push_back(describeProblem("max_iterations", max_iterations, "1 to 10000"));
  }
  if (!(function_tolerance > 0.0 && function_tolerance < 1.0)) {
    problems.push_back(
        describeProblem("function_tolerance", function_tolerance, "between 0 and 1"));
  }
  if (num_threads < 1 || num_threads > 256) {
    problems.push_back(describeProblem("num_threads", num_threads, "1 to 256"));
  }
  if (local_margin < 0) {
    problems.push_back(describeProblem("local_margin", local_margin, "0 or more nodes"));
  }
  return problems;
}

std::vector<std::string> OdometryNoise::validate() const {
  std::vector<std::string> problems;
  if (!(translation_std > 0.0 && std::isfinite(translation_std))) {
    problems.push_back(
        describeProblem("translation_std", translation_std, "more than 0 metres per sqrt(metre)"));
  }
  if (!(rotation_std > 0.0 && std::isfinite(rotation_std))) {
    problems.push_back(
        describeProblem("rotation_std", rotation_std, "more than 0 radians per sqrt(metre)"));
  }
  if (!(min_distance > 0.0 && std::isfinite(min_distance))) {
    problems.push_back(describeProblem("min_distance", min_distance, "more than 0 metres"));
  }
  return problems;
}

Covariance6 odometryCovariance(const Eigen::Isometry3d& motion, const OdometryNoise& noise) {
  return odometryCovariance(motion, noise, 0.0);
}

Covariance6 odometryCovariance(const Eigen::Isometry3d& motion, const OdometryNoise& noise,
                               double travelled) {
  throwIfProblems(noise.validate(), "odometry noise");
  const double d = std::max({motion.translation().norm(), noise.min_distance,
                             std::isfinite(travelled) ? travelled : 0.0});
  Covariance6 c = Covariance6::Zero();
  c.diagonal().head<3>().setConstant(noise.translation_std * noise.translation_std * d);
  c.diagonal().tail<3>().setConstant(noise.rotation_std * noise.rotation_std * d);
  return c;
}

struct PoseGraph::Impl {
  /// One node: the Ceres parameter blocks (a std::deque keeps their addresses when it grows).
  struct Node {
    double position[3];
    double rotation[4];  // Eigen's (x, y, z, w)
    Eigen::Isometry3d odometry;
  };
  struct Edge {
    std::size_t from = 0, to = 0;
    RelativePoseError error;
  };

  PoseGraphConfig config;
  std::deque<Node> nodes;
  std::vector<Edge> odometry_edges;
  std::vector<Edge> loop_edges;
  // Owned here (shared by many blocks), declared before the problem that refers to them.
  std::unique_ptr<ceres::LossFunction> loop_loss;
  std::unique_ptr<ceres::LossFunction> odometry_loss;
  ceres::Problem problem{problemOptions()};
  /// Nodes 1 .. held - 1 are constant in the problem (held back by the last local update).
  std::size_t held = 1;
  /// The oldest node touched since the last solve (nodes.size() when nothing was).
  std::size_t oldest_touched = 0;
  bool solved_once = false;

  static ceres::Problem::Options problemOptions() {
    ceres::Problem::Options o;
    o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return o;
  }

  explicit Impl(const PoseGraphConfig& c) : config(c) {
    loop_loss = makeLoss(config.loop_loss, config.loss_scale);
    if (config.robust_odometry) odometry_loss = makeLoss(config.loop_loss, config.loss_scale);
  }

  Eigen::Isometry3d estimate(std::size_t i) const {
    const Node& n = nodes[i];
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::Quaterniond(n.rotation).normalized().toRotationMatrix();
    t.translation() = Eigen::Vector3d(n.position);
    return t;
  }

  void checkIndex(std::size_t i, const char* what) const {
    if (i >= nodes.size()) {
      throw std::out_of_range(std::string(what) + ": node " + std::to_string(i) +
                              " does not exist (the graph has " + std::to_string(nodes.size()) +
                              " nodes)");
    }
  }

  Edge makeEdge(std::size_t from, std::size_t to, const Eigen::Isometry3d& measured,
                const Covariance6& covariance, ceres::LossFunction* loss, const char* what) {
    checkIndex(from, what);
    checkIndex(to, what);
    if (from == to) {
      throw std::invalid_argument(std::string(what) + ": an edge from node " +
                                  std::to_string(from) + " to itself");
    }
    if (!measured.matrix().allFinite()) {
      throw std::invalid_argument(std::string(what) + ": the measured transform is not finite");
    }
    Edge e{from, to, RelativePoseError(measured, sqrtInformation(covariance, what))};
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(
        new RelativePoseError(e.error));
    Node& a = nodes[from];
    Node& b = nodes[to];
    problem.AddResidualBlock(cost, loss, a.position, a.rotation, b.position, b.rotation);
    oldest_touched = std::min(oldest_touched, std::min(from, to));
    return e;
  }

  /// Makes nodes 1 .. first_free - 1 constant and the rest variable, changing only the nodes
  /// whose state differs from the previous solve's.
  void holdBefore(std::size_t first_free) {
    first_free = std::max<std::size_t>(first_free, 1);
    for (std::size_t i = first_free; i < held; ++i) {
      problem.SetParameterBlockVariable(nodes[i].position);
      problem.SetParameterBlockVariable(nodes[i].rotation);
    }
    for (std::size_t i = held; i < first_free; ++i) {
      problem.SetParameterBlockConstant(nodes[i].position);
      problem.SetParameterBlockConstant(nodes[i].rotation);
    }
    held = first_free;
  }

  LoopEdgeState state(const Edge& e) const {
    const Node& a = nodes[e.from];
    const Node& b = nodes[e.to];
    Eigen::Matrix<double, 6, 1> r;
    e.error(a.position, a.rotation, b.position, b.rotation, r.data());
    LoopEdgeState s;
    s.match = e.from;
    s.query = e.to;
    const double sq = r.squaredNorm();
    s.whitened_residual = std::sqrt(sq);
    if (loop_loss) {
      double rho[3];
      loop_loss->Evaluate(sq, rho);
      s.weight = rho[1];
    }
    s.downweighted = s.weight < kDownweighted;
    return s;
  }
};

PoseGraph::PoseGraph(const PoseGraphConfig& config) {
  throwIfProblems(config.validate(), "pose graph");
  impl_ = std::make_unique<Impl>(config);
}

PoseGraph::~PoseGraph() = default;
PoseGraph::PoseGraph(PoseGraph&&) noexcept = default;
PoseGraph& PoseGraph::operator=(PoseGraph&&) noexcept = default;

std::size_t PoseGraph::addPose(const Eigen::Isometry3d& odometry_pose) {
  if (!odometry_pose.matrix().allFinite()) {
    throw std::invalid_argument("addPose: the odometry pose is not finite");
  }
  Impl& m = *impl_;
  Eigen::Isometry3d start = odometry_pose;
  if (!m.nodes.empty()) {
    const std::size_t last = m.nodes.size() - 1;
    start = m.estimate(last) * (m.nodes[last].odometry.inverse() * odometry_pose);
  }
  m.oldest_touched = std::min(m.oldest_touched, m.nodes.size());
  m.nodes.push_back(Impl::Node{});
  Impl::Node& n = m.nodes.back();
  n.odometry = odometry_pose;
  Eigen::Map<Eigen::Vector3d>(n.position) = start.translation();
  Eigen::Quaterniond q(start.linear());
  q.normalize();
  Eigen::Map<Eigen::Quaterniond>(n.rotation) = q;
  m.problem.AddParameterBlock(n.position, 3);
#if ILC_CERES_HAS_MANIFOLD
  m.problem.AddParameterBlock(n.rotation, 4, new ceres::EigenQuaternionManifold);
#else
  m.problem.AddParameterBlock(n.rotation, 4, new ceres::EigenQuaternionParameterization);
#endif
  if (m.nodes.size() == 1) {
    // The gauge: the first node stays where odometry put it.
    m.problem.SetParameterBlockConstant(n.position);
    m.problem.SetParameterBlockConstant(n.rotation);
  }
  return m.nodes.size() - 1;
}

void PoseGraph::addOdometryEdge(std::size_t from, std::size_t to,
                                const Eigen::Isometry3d& from_T_to, const Covariance6& covariance) {
  Impl& m = *impl_;
  m.odometry_edges.push_back(
      m.makeEdge(from, to, from_T_to, covariance, m.odometry_loss.get(), "addOdometryEdge"));
}

void PoseGraph::addOdometryEdge(std::size_t from, std::size_t to, const Covariance6& covariance) {
  impl_->checkIndex(from, "addOdometryEdge");
  impl_->checkIndex(to, "addOdometryEdge");
  addOdometryEdge(from, to, impl_->nodes[from].odometry.inverse() * impl_->nodes[to].odometry,
                  covariance);
}

std::size_t PoseGraph::addLoopEdge(std::size_t match, std::size_t query,
                                   const Eigen::Isometry3d& match_T_query,
                                   const Covariance6& covariance) {
  Impl& m = *impl_;
  m.loop_edges.push_back(
      m.makeEdge(match, query, match_T_query, covariance, m.loop_loss.get(), "addLoopEdge"));
  return m.loop_edges.size() - 1;
}

PoseGraphSummary PoseGraph::optimise() { return solve(!impl_->config.local_update); }
PoseGraphSummary PoseGraph::optimiseAll() { return solve(true); }

PoseGraphSummary PoseGraph::solve(bool all) {
  Impl& m = *impl_;
  PoseGraphSummary out;
  out.loop_edges = m.loop_edges.size();
  if (m.nodes.size() >= 2 && m.problem.NumResidualBlocks() > 0) {
    std::size_t first_free = 1;
    if (!all && m.solved_once) {
      const std::size_t margin = static_cast<std::size_t>(m.config.local_margin);
      // Nothing new: re-solve the newest margin nodes (a cheap no-op at a minimum).
      const std::size_t oldest = std::min(m.oldest_touched, m.nodes.size() - 1);
      first_free = oldest > margin ? oldest - margin : 1;
    }
    m.holdBefore(first_free);
    out.free_nodes = m.nodes.size() - std::max<std::size_t>(first_free, 1);
    ceres::Solver::Options options;
    options.minimizer_type = ceres::TRUST_REGION;
    options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    options.sparse_linear_algebra_library_type =
        ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE
                                                                              : ceres::EIGEN_SPARSE;
    options.max_num_iterations = m.config.max_iterations;
    options.function_tolerance = m.config.function_tolerance;
    options.num_threads = m.config.num_threads;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &m.problem, &summary);
    out.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    out.initial_cost = summary.initial_cost;
    out.final_cost = summary.final_cost;
    out.solve_ms = summary.total_time_in_seconds * 1000.0;
    out.converged = summary.termination_type == ceres::CONVERGENCE;
    out.report = summary.BriefReport();
    m.solved_once = true;
    m.oldest_touched = m.nodes.size();
  } else {
    out.converged = true;
    out.report = "nothing to solve";
  }
  for (const Impl::Edge& e : m.loop_edges) {
    if (m.state(e).downweighted) ++out.loop_edges_downweighted;
  }
  return out;
}

Eigen::Isometry3d PoseGraph::pose(std::size_t index) const {
  impl_->checkIndex(index, "pose");
  return impl_->estimate(index);
}

std::vector<Eigen::Isometry3d> PoseGraph::poses() const {
  std::vector<Eigen::Isometry3d> out;
  out.reserve(impl_->nodes.size());
  for (std::size_t i = 0; i < impl_->nodes.size(); ++i) out.push_back(impl_->estimate(i));
  return out;
}

const Eigen::Isometry3d& PoseGraph::odometryPose(std::size_t index) const {
  impl_->checkIndex(index, "odometryPose");
  return impl_->nodes[index].odometry;
}

LoopEdgeState PoseGraph::loopEdge(std::size_t id) const {
  if (id >= impl_->loop_edges.size()) {
    throw std::out_of_range("loopEdge: loop edge " + std::to_string(id) +
                            " does not exist (the graph has " +
                            std::to_string(impl_->loop_edges.size()) + " loop edges)");
  }
  return impl_->state(impl_->loop_edges[id]);
}

std::vector<LoopEdgeState> PoseGraph::loopEdges() const {
  std::vector<LoopEdgeState> out;
  out.reserve(impl_->loop_edges.size());
  for (const Impl::Edge& e : impl_->loop_edges) out.push_back(impl_->state(e));
  return out;
}

std::size_t PoseGraph::size() const { return impl_->nodes.size(); }
std::size_t PoseGraph::odometryEdgeCount() const { return impl_->odometry_edges.size(); }
std::size_t PoseGraph::loopEdgeCount() const { return impl_->loop_edges.size(); }
const PoseGraphConfig& PoseGraph::config() const { return impl_->config; }

}  // namespace ilc
