#pragma once
/// @file pose_graph.h
/// @brief A reference pose-graph backend for the loop closures the detector publishes: one SE(3)
/// node per keyframe, odometry edges between consecutive keyframes, loop edges with a robust
/// loss, solved by Ceres (Levenberg-Marquardt, sparse Cholesky). ROS-free; Ceres stays inside
/// pose_graph.cpp (library ilc_backend).
///
/// Edge convention (the LoopClosure's): an edge a -> b measures T_ab = T_a^-1 * T_b, the pose
/// of b in the frame of a (p_a = T_ab * p_b). Its covariance is 6x6 over (x, y, z, roll, pitch,
/// yaw), metres and radians, for a perturbation on the left in frame a: T_true = (Exp(dtheta)
/// R, t + dt). The error of the estimate against the measurement is therefore
/// e = (t_est - t_meas, Log(R_est * R_meas^T)) and its cost e^T Sigma^-1 e.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ilc {

/// @brief 6x6 covariance over (x, y, z, roll, pitch, yaw): metres^2, radians^2 (and products).
using Covariance6 = Eigen::Matrix<double, 6, 6>;

/// @brief The robust loss of the loop edges, applied to the squared whitened residual s.
enum class RobustLoss {
  kNone,    ///< least squares: rho(s) = s
  kHuber,   ///< rho(s) = s for s <= c^2, else 2 c sqrt(s) - c^2; weight c / sqrt(s)
  kCauchy,  ///< rho(s) = c^2 log(1 + s / c^2); weight 1 / (1 + s / c^2)
};
/// @brief "none", "huber", "cauchy"; throws std::invalid_argument otherwise.
RobustLoss parseRobustLoss(const std::string& text);
std::string toString(RobustLoss loss);

/// @brief Solver parameters (validated at construction of the PoseGraph).
struct PoseGraphConfig {
  /// Loss of the loop edges: Cauchy keeps a wrong closure's pull bounded (its influence falls
  /// as 1 / residual), which a few confident wrong closures need; Huber only caps it.
  RobustLoss loop_loss = RobustLoss::kCauchy;
  /// c, in whitened units (sqrt of chi^2, i.e. "standard deviations"). 3.5 ~ sqrt(12.6), the
  /// 95 % quantile of chi^2 with 6 degrees of freedom: a closure that agrees with the graph as
  /// its covariance predicts keeps a weight above 0.5 in 95 % of cases, and the weight halves
  /// (Cauchy) where the residual leaves that range. Huber's weight halves at 2 c.
  double loss_scale = 3.5;
  /// Whether the odometry edges get the same loss. Off: odometry is the backbone that tells a
  /// wrong closure from a right one; robustifying it lets wrong closures fold the map.
  bool robust_odometry = false;
  /// Levenberg-Marquardt iterations per optimise() at most.
  int max_iterations = 100;
  /// Stop when the relative cost decrease of an iteration falls below this (Ceres'
  /// function_tolerance).
  double function_tolerance = 1e-6;
  /// Threads for Jacobian evaluation and the linear solver.
  int num_threads = 1;
  /// Local updates: optimise() moves only the nodes from local_margin before the oldest node
  /// that a node or edge added since the previous solve touches, up to the newest; the older
  /// nodes stay where the previous solves put them. A closure k -> m then costs in proportion
  /// to k - m rather than to the graph. It is an approximation (older nodes never see later
  /// closures): call optimiseAll() now and then (e.g. when idle, or before saving the map).
  /// Measured (bench_pose_graph, 100-keyframe laps, closure every 5th keyframe, 2000 nodes,
  /// median of 3): update after a closure 2.8 ms local vs 112 ms full (goal: 50 ms), and a
  /// full solve afterwards moves no node more than 2.3 cm; on test_pose_graph's square drive
  /// (heading 0.8 rad off before the closures) the ATE is 4.0 cm local vs 3.9 cm full, but
  /// single nodes end up to 15 cm from the full solution. A closure to the first node still
  /// frees the whole graph.
  bool local_update = true;
  /// Nodes (keyframes) before the oldest touched node that a local update frees as well, so
  /// that the correction can spread past the closure's match.
  int local_margin = 20;

  /// @brief Problems naming the parameter, its value and the allowed range; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief Odometry noise that grows with the distance travelled (a random walk per metre).
struct OdometryNoise {
  double translation_std = 0.02;  ///< metres per sqrt(metre) travelled (2 cm after 1 m)
  double rotation_std = 0.002;    ///< radians per sqrt(metre) travelled (0.11 deg after 1 m)
  /// Metres: a shorter motion counts as this long, so that standing still keeps a finite
  /// information (a stationary robot's odometry is not exact either).
  double min_distance = 0.1;

  /// @brief Problems naming the parameter, its value and the allowed range; empty when valid.
  std::vector<std::string> validate() const;
};

/// @brief The diagonal covariance of an odometry measurement @p motion (T_i^-1 T_j): each
/// translation variance translation_std^2 * d and each rotation variance rotation_std^2 * d,
/// with d = max(|translation of motion|, min_distance) in metres. Throws std::invalid_argument
/// for an invalid @p noise.
Covariance6 odometryCovariance(const Eigen::Isometry3d& motion, const OdometryNoise& noise = {});
/// @brief The same with d = max(@p travelled, |translation of motion|, min_distance): the
/// distance the odometry integrated over (a path longer than the straight line between the two
/// poses, e.g. around a block back to the same street, drifts by its length).
Covariance6 odometryCovariance(const Eigen::Isometry3d& motion, const OdometryNoise& noise,
                               double travelled);

/// @brief What one optimise() did.
struct PoseGraphSummary {
  int iterations = 0;          ///< Levenberg-Marquardt iterations (successful and not)
  double initial_cost = 0.0;   ///< 1/2 sum of rho(|whitened residual|^2) before the solve
  double final_cost = 0.0;     ///< ... after it
  double solve_ms = 0.0;       ///< milliseconds, wall clock of the Ceres solve
  bool converged = false;      ///< a tolerance was met (false: iteration limit or failure)
  std::size_t free_nodes = 0;  ///< nodes the solve could move (all but node 0 unless local)
  std::size_t loop_edges = 0;  ///< loop edges in the graph
  /// Loop edges whose robust weight rho'(s) at the solution is below 0.5 (see LoopEdgeState):
  /// for Cauchy a whitened residual above loss_scale, for Huber above 2 loss_scale; always 0
  /// without a loss.
  std::size_t loop_edges_downweighted = 0;
  std::string report;  ///< Ceres' one-line report
};

/// @brief A loop edge against the current estimate.
struct LoopEdgeState {
  std::size_t match = 0;  ///< node index of the match (edge source)
  std::size_t query = 0;  ///< node index of the query (edge target)
  /// sqrt(e^T Sigma^-1 e) of the current estimate, whitened units ("standard deviations").
  double whitened_residual = 0.0;
  /// rho'(s) at s = whitened_residual^2: the factor the loss scales this edge's information by
  /// (1 without a loss).
  double weight = 1.0;
  bool downweighted = false;  ///< weight < 0.5: the backend treats the closure as rejected
};

/// @brief An SE(3) pose graph. Node 0 is held fixed (the gauge). Incremental use: add the poses
/// and odometry edges as keyframes arrive, a loop edge when a closure is accepted, then call
/// optimise(), which starts from the current estimate.
class PoseGraph {
 public:
  /// @brief Throws std::invalid_argument listing every problem of @p config.
  explicit PoseGraph(const PoseGraphConfig& config = {});
  ~PoseGraph();
  PoseGraph(PoseGraph&&) noexcept;
  PoseGraph& operator=(PoseGraph&&) noexcept;
  PoseGraph(const PoseGraph&) = delete;
  PoseGraph& operator=(const PoseGraph&) = delete;

  /// @brief Adds a node for a keyframe with its odometry pose @p odometry_pose (metres, in the
  /// odometry's world frame) and returns its index (0, 1, 2, ...). Its estimate starts from the
  /// previous node's estimate composed with the odometry motion between the two, so after an
  /// optimise() new nodes continue from the corrected trajectory (before one: odometry_pose).
  std::size_t addPose(const Eigen::Isometry3d& odometry_pose);

  /// @brief Adds an odometry edge @p from -> @p to measuring @p from_T_to (the pose of @p to in
  /// the frame of @p from) with @p covariance. Throws std::out_of_range for an index that is not
  /// a node, std::invalid_argument for from == to or a covariance that is not finite, symmetric
  /// and positive definite.
  void addOdometryEdge(std::size_t from, std::size_t to, const Eigen::Isometry3d& from_T_to,
                       const Covariance6& covariance);
  /// @brief The same with the measurement taken from the two nodes' odometry poses:
  /// odometry_pose(from)^-1 * odometry_pose(to).
  void addOdometryEdge(std::size_t from, std::size_t to, const Covariance6& covariance);

  /// @brief Adds a loop edge from a LoopClosure: @p match_T_query is its transform (the pose of
  /// the query sensor frame in the match sensor frame, p_match = T * p_query) and @p covariance
  /// its covariance. Returns the edge id (0, 1, 2, ... in order of addition). Throws as
  /// addOdometryEdge().
  std::size_t addLoopEdge(std::size_t match, std::size_t query,
                          const Eigen::Isometry3d& match_T_query, const Covariance6& covariance);

  /// @brief Solves from the current estimate (warm start) and keeps the result: a local update
  /// (see PoseGraphConfig::local_update) or, without local_update or the first time, a full
  /// solve. With fewer than two nodes or no edges there is nothing to solve (zero iterations,
  /// converged).
  PoseGraphSummary optimise();
  /// @brief A full solve from the current estimate: every node but node 0 is free.
  PoseGraphSummary optimiseAll();

  /// @brief The current estimate of node @p index (metres). Throws std::out_of_range.
  Eigen::Isometry3d pose(std::size_t index) const;
  /// @brief Every node's current estimate, in index order.
  std::vector<Eigen::Isometry3d> poses() const;
  /// @brief The odometry pose node @p index was added with. Throws std::out_of_range.
  const Eigen::Isometry3d& odometryPose(std::size_t index) const;

  /// @brief Loop edge @p id against the current estimate. Throws std::out_of_range.
  LoopEdgeState loopEdge(std::size_t id) const;
  /// @brief Every loop edge, in id order.
  std::vector<LoopEdgeState> loopEdges() const;

  std::size_t size() const;  ///< nodes
  std::size_t odometryEdgeCount() const;
  std::size_t loopEdgeCount() const;
  const PoseGraphConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  PoseGraphSummary solve(bool all);
};

}  // namespace ilc
