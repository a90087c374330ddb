<!-- Loop closures on a recorded bag: rosbag play with clock, sim time, the nodelet processing
     every scan, and rviz.
     roslaunch intensity_loop_closure bag_playback.launch bag:=$PWD/out/sim/sequence.bag sensor:=os1-64 fixed_frame:=odom -->
<launch>
  <arg name="bag" doc="Bag file to play (absolute path)"/>
  <arg name="points" default="/os_cloud_node/points"
       doc="PointCloud2 topic in the bag (/os_cloud_node/points, /velodyne_points, /kitti/velo/pointcloud, ...)"/>
  <arg name="sensor" default="" doc="Sensor preset or YAML file; empty: the one in `config`"/>
  <arg name="config" default="$(find intensity_loop_closure)/config/loop_closure.yaml"
       doc="Detector configuration (keys of config/loop_closure.yaml)"/>
  <arg name="database_dir" default="" doc="Database folder; empty: the one in `config`"/>
  <arg name="fixed_frame" default="odom"
       doc="tf2 frame of the bag's /tf for poses and loop_markers (the simulator writes odom); empty: the one in config/nodelet.yaml"/>
  <arg name="rate" default="1.0" doc="Playback rate (rosbag play -r)"/>
  <arg name="start" default="0.0" doc="Seconds into the bag to start at (rosbag play -s)"/>
  <arg name="delay" default="2.0" doc="Seconds to wait after advertising, so that the nodelet is subscribed (rosbag play -d)"/>
  <arg name="keep_alive" default="false" doc="Keep everything running after the bag ends (rosbag play -k), e.g. to look at the result"/>
  <arg name="standalone" default="false" doc="Run the standalone node instead of a nodelet"/>
  <arg name="rviz" default="true" doc="Start rviz with `rviz_config`"/>
  <arg name="rviz_config" default="$(find intensity_loop_closure)/config/loop_closure.rviz"
       doc="rviz configuration file"/>
  <arg name="backend" default="true"
       doc="Start the reference pose-graph backend (pose_graph_node: path and map -> odom from the closures and the bag's tf in fixed_frame)"/>
  <arg name="odometry_topic" default=""
       doc="The backend's keyframe poses from this nav_msgs/Odometry topic (e.g. /odometry/noisy of the simulated bags) instead of tf"/>

  <param name="/use_sim_time" value="true"/>

  <include file="$(find intensity_loop_closure)/launch/loop_closure.launch">
    <arg name="points" value="$(arg points)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="database_dir" value="$(arg database_dir)"/>
    <arg name="fixed_frame" value="$(arg fixed_frame)"/>
    <arg name="queue_policy" value="process_all"/>
    <arg name="standalone" value="$(arg standalone)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="rviz_config" value="$(arg rviz_config)"/>
  </include>

  <node if="$(arg backend)" pkg="intensity_loop_closure" type="pose_graph_node" name="pose_graph"
        output="screen">
    <param name="odom_frame" value="$(arg fixed_frame)"/>
    <param name="odometry_topic" value="$(arg odometry_topic)"/>
  </node>

  <node unless="$(arg keep_alive)" pkg="rosbag" type="play" name="player" output="screen"
        required="true" args="--clock -r $(arg rate) -s $(arg start) -d $(arg delay) $(arg bag)"/>
  <node if="$(arg keep_alive)" pkg="rosbag" type="play" name="player" output="screen"
        required="true" args="--clock -k -r $(arg rate) -s $(arg start) -d $(arg delay) $(arg bag)"/>
</launch>
