<!-- The loop-closure nodelet (or the standalone node) on a PointCloud2 topic.
     roslaunch intensity_loop_closure loop_closure.launch points:=/os_cloud_node/points sensor:=os1-64
     Parameters: config/loop_closure.yaml (detector) and config/nodelet.yaml (ROS-only), then the
     overrides given as args. Topics and services are relative to the launch namespace. -->
<launch>
  <arg name="points" default="points"
       doc="PointCloud2 topic of the LiDAR, remapped to the nodelet's `points` (e.g. /os_cloud_node/points, /velodyne_points)"/>
  <arg name="config" default="$(find intensity_loop_closure)/config/loop_closure.yaml"
       doc="Detector configuration: a YAML file with the keys of config/loop_closure.yaml"/>
  <arg name="nodelet_config" default="$(find intensity_loop_closure)/config/nodelet.yaml"
       doc="ROS-only parameters (queue, fixed frame, what to publish): a YAML file with the keys of config/nodelet.yaml"/>
  <arg name="sensor" default=""
       doc="Sensor preset (os0-32 ... os2-128, vlp16, vlp32c, vls128, hdl64e) or a sensor YAML file; empty: the one in `config`"/>
  <arg name="database_dir" default=""
       doc="Database folder (created when missing; a second run continues it as a new session); empty: the one in `config` (in memory when that is empty too)"/>
  <arg name="fixed_frame" default=""
       doc="tf2 frame for keyframe poses and loop_markers (e.g. odom); empty: the one in `nodelet_config`"/>
  <arg name="queue_policy" default=""
       doc="drop_oldest (live sensors) or process_all (offline bags); empty: the one in `nodelet_config`"/>
  <arg name="standalone" default="false"
       doc="true: run the standalone node (loop_closure_node) instead of loading the nodelet into a manager"/>
  <arg name="manager" default="loop_closure_manager"
       doc="Nodelet manager to load the nodelet into (not used with standalone:=true)"/>
  <arg name="start_manager" default="true"
       doc="Start the manager named by `manager`; false: load into a running one (e.g. the LiDAR driver's, for zero-copy clouds)"/>
  <arg name="name" default="loop_closure"
       doc="Name of the nodelet or node; its private namespace holds the parameters"/>
  <arg name="rviz" default="false" doc="Start rviz with `rviz_config`"/>
  <arg name="rviz_config" default="$(find intensity_loop_closure)/config/loop_closure.rviz"
       doc="rviz configuration (panorama, matches and loop markers)"/>

  <node if="$(eval not standalone and start_manager)" pkg="nodelet" type="nodelet"
        name="$(arg manager)" args="manager" output="screen"/>

  <!-- -no-bond: without it the manager aborted at teardown on these systems (see docs);
       roslaunch stops the manager and the loader together anyway. -->
  <node pkg="nodelet" type="nodelet" name="$(arg name)" output="screen" unless="$(arg standalone)"
        args="load intensity_loop_closure/LoopClosureNodelet $(arg manager) --no-bond">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(arg nodelet_config)"/>
    <param if="$(eval sensor != '')" name="sensor" value="$(arg sensor)"/>
    <param if="$(eval database_dir != '')" name="database_dir" value="$(arg database_dir)"/>
    <param if="$(eval fixed_frame != '')" name="fixed_frame" value="$(arg fixed_frame)"/>
    <param if="$(eval queue_policy != '')" name="queue_policy" value="$(arg queue_policy)"/>
    <remap from="points" to="$(arg points)"/>
  </node>

  <node pkg="intensity_loop_closure" type="loop_closure_node" name="$(arg name)" output="screen"
        if="$(arg standalone)">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam command="load" file="$(arg nodelet_config)"/>
    <param if="$(eval sensor != '')" name="sensor" value="$(arg sensor)"/>
    <param if="$(eval database_dir != '')" name="database_dir" value="$(arg database_dir)"/>
    <param if="$(eval fixed_frame != '')" name="fixed_frame" value="$(arg fixed_frame)"/>
    <param if="$(eval queue_policy != '')" name="queue_policy" value="$(arg queue_policy)"/>
    <remap from="points" to="$(arg points)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="$(anon rviz)" args="-d $(arg rviz_config)"/>
</launch>
