#pragma once
/// @file closure_graph.h
/// @brief The reference backend as a robot feeds it: keyframes by the detector's keyframe id
/// with their stamp and odometry pose, loop closures by keyframe ids (LoopClosure's convention),
/// and what a map needs back: the optimised trajectory in the map frame and the map -> odom
/// correction. The map frame is the odometry frame as it was at the first keyframe (that node
/// is held fixed). ROS-free; the pose_graph_node wraps it. Library ilc_backend.

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "intensity_loop_closure/backend/pose_graph.h"

namespace ilc {

/// @brief What a ClosureGraph has taken and set aside.
struct ClosureGraphCounts {
  std::size_t keyframes = 0;
  std::size_t loop_edges = 0;
  std::size_t unknown_keyframes = 0;  ///< closures naming a keyframe the graph was never given
  std::size_t solves = 0;
};

/// @brief Keyframes and closures by id, over a PoseGraph.
class ClosureGraph {
 public:
  /// @brief Throws std::invalid_argument for an invalid @p config or @p noise.
  explicit ClosureGraph(const PoseGraphConfig& config = {}, const OdometryNoise& noise = {});

  /// @brief Adds keyframe @p id (any order of ids; stamps in seconds) at @p odometry_pose
  /// (metres, odometry frame), with an odometry edge from the previous keyframe whose
  /// covariance grows with the distance between them (odometryCovariance()), or with
  /// @p travelled (metres the odometry integrated since the previous keyframe) when that is
  /// longer. Returns false and changes nothing when @p id is already in the graph.
  bool addKeyframe(uint64_t id, double stamp, const Eigen::Isometry3d& odometry_pose,
                   double travelled = 0.0);
  /// @brief Adds the loop closure @p match_T_query (pose of the query in the match frame) with
  /// its @p covariance over (x, y, z, roll, pitch, yaw). Returns false (counted) when either
  /// keyframe is not in the graph, e.g. a match from a previous session. Throws
  /// std::invalid_argument for a covariance that is not positive definite.
  bool addClosure(uint64_t query_id, uint64_t match_id, const Eigen::Isometry3d& match_T_query,
                  const Eigen::Matrix<double, 6, 6>& covariance);
  /// @brief Solves (PoseGraph::optimise(): warm start, local update by default).
  PoseGraphSummary optimise();

  bool has(uint64_t id) const { return nodes_.count(id) != 0; }
  /// @brief The optimised pose of keyframe @p id in the map frame. Throws std::out_of_range.
  Eigen::Isometry3d pose(uint64_t id) const;
  /// @brief T_map_odom: the latest keyframe's optimised pose times its odometry pose inverse
  /// (identity before the first keyframe); a point in the odom frame maps to T * p.
  Eigen::Isometry3d mapToOdom() const;
  /// @brief (stamp, optimised pose) of every keyframe in the order they were added.
  std::vector<std::pair<double, Eigen::Isometry3d>> path() const;
  /// @brief (stamp, odometry pose as given to addKeyframe()) of every keyframe, in that order:
  /// the trajectory before correction, in the odometry frame.
  std::vector<std::pair<double, Eigen::Isometry3d>> odometryPath() const;
  const ClosureGraphCounts& counts() const { return counts_; }
  const PoseGraph& graph() const { return graph_; }

 private:
  PoseGraph graph_;
  OdometryNoise noise_;
  std::unordered_map<uint64_t, std::size_t> nodes_;
  std::vector<double> stamps_;
  ClosureGraphCounts counts_;
};

}  // namespace ilc
