#include "intensity_loop_closure/backend/closure_graph.h"

#include <stdexcept>
#include <string>

#include "intensity_loop_closure/common/config_problems.h"

namespace ilc {

ClosureGraph::ClosureGraph(const PoseGraphConfig& config, const OdometryNoise& noise)
    : graph_(config), noise_(noise) {
  throwIfProblems(noise_.validate(), "odometry noise");
}

bool ClosureGraph::addKeyframe(uint64_t id, double stamp, const Eigen::Isometry3d& odometry_pose,
                               double travelled) {
  if (has(id)) return false;
  const std::size_t node = graph_.addPose(odometry_pose);
  if (node > 0) {
    const Eigen::Isometry3d motion = graph_.odometryPose(node - 1).inverse() * odometry_pose;
    graph_.addOdometryEdge(node - 1, node, odometryCovariance(motion, noise_, travelled));
  }
  nodes_[id] = node;
  stamps_.push_back(stamp);
  ++counts_.keyframes;
  return true;
}

bool ClosureGraph::addClosure(uint64_t query_id, uint64_t match_id,
                              const Eigen::Isometry3d& match_T_query,
                              const Eigen::Matrix<double, 6, 6>& covariance) {
  const auto q = nodes_.find(query_id);
  const auto m = nodes_.find(match_id);
  if (q == nodes_.end() || m == nodes_.end()) {
    ++counts_.unknown_keyframes;
    return false;
  }
  graph_.addLoopEdge(m->second, q->second, match_T_query, covariance);
  ++counts_.loop_edges;
  return true;
}

PoseGraphSummary ClosureGraph::optimise() {
  ++counts_.solves;
  return graph_.optimise();
}

Eigen::Isometry3d ClosureGraph::pose(uint64_t id) const {
  const auto it = nodes_.find(id);
  if (it == nodes_.end())
    throw std::out_of_range("keyframe " + std::to_string(id) + " is not in the pose graph");
  return graph_.pose(it->second);
}

Eigen::Isometry3d ClosureGraph::mapToOdom() const {
  if (graph_.size() == 0) return Eigen::Isometry3d::Identity();
  const std::size_t last = graph_.size() - 1;
  return graph_.pose(last) * graph_.odometryPose(last).inverse();
}

std::vector<std::pair<double, Eigen::Isometry3d>> ClosureGraph::path() const {
  std::vector<std::pair<double, Eigen::Isometry3d>> out;
  out.reserve(stamps_.size());
  for (std::size_t i = 0; i < stamps_.size(); ++i) out.emplace_back(stamps_[i], graph_.pose(i));
  return out;
}

std::vector<std::pair<double, Eigen::Isometry3d>> ClosureGraph::odometryPath() const {
  std::vector<std::pair<double, Eigen::Isometry3d>> out;
  out.reserve(stamps_.size());
  for (std::size_t i = 0; i < stamps_.size(); ++i) {
    out.emplace_back(stamps_[i], graph_.odometryPose(i));
  }
  return out;
}

}  // namespace ilc
