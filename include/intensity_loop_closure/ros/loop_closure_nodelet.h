#pragma once
/// @file loop_closure_nodelet.h
/// @brief The loop-closure nodelet (intensity_loop_closure/LoopClosureNodelet): subscribes to
/// `points` (sensor_msgs/PointCloud2), runs the loop detector on a worker thread and publishes
/// `loop_closures` (LoopClosureArray), `panorama`, `matches` (sensor_msgs/Image) and
/// `loop_markers` (visualization_msgs/MarkerArray); services `save_database`, `reset_session`
/// and `get_status`. The standalone node (loop_closure_node) loads this same class.

#include <memory>

#include <nodelet/nodelet.h>

namespace ilc {

/// @brief See the file comment; doc/ros.md lists topics, services and
/// parameters. onInit() throws (after logging the problem) when the parameters are invalid or
/// the database cannot be opened, so that the nodelet fails to load.
class LoopClosureNodelet : public nodelet::Nodelet {
 public:
  LoopClosureNodelet();
  ~LoopClosureNodelet() override;

 private:
  void onInit() override;

  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ilc
