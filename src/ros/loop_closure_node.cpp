// The standalone loop-closure node: loads intensity_loop_closure/LoopClosureNodelet through
// nodelet::Loader (the same class as in a manager; no second copy of the logic), with this
// node's name, remappings and private parameters. Exits 1 when the nodelet cannot start (the
// nodelet has logged why: an invalid parameter, or a database that cannot be opened).
#include <string>
#include <vector>

#include <nodelet/loader.h>
#include <ros/ros.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "loop_closure");
  nodelet::Loader loader(false);  // no load/unload services: this process runs one nodelet
  const std::vector<std::string> my_argv(argv + 1, argv + argc);
  if (!loader.load(ros::this_node::getName(), "intensity_loop_closure/LoopClosureNodelet",
                   ros::names::getRemappings(), my_argv)) {
    ROS_FATAL("%s: the loop-closure nodelet failed to start (see the error above)",
              ros::this_node::getName().c_str());
    return 1;
  }
  ros::spin();
  return 0;
}
