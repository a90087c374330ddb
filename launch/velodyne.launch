<!-- Loop closures next to a Velodyne driver (velodyne_pointcloud), or on a Velodyne bag.
     roslaunch intensity_loop_closure velodyne.launch sensor:=vlp16 fixed_frame:=odom
     velodyne_pointcloud publishes unorganised clouds with a `ring` field in the `velodyne` frame;
     with `manager` set to the driver's manager (velodyne_nodelet_manager) and
     start_manager:=false the clouds are not copied. -->
<launch>
  <arg name="sensor" default="vlp16" doc="Velodyne preset: vlp16, vlp32c, vls128 (or hdl64e for xyz-only clouds)"/>
  <arg name="points" default="/velodyne_points" doc="The driver's cloud topic"/>
  <arg name="config" default="$(find intensity_loop_closure)/config/loop_closure.yaml"
       doc="Detector configuration (keys of config/loop_closure.yaml)"/>
  <arg name="database_dir" default="" doc="Database folder; empty: the one in `config`"/>
  <arg name="fixed_frame" default="" doc="tf2 frame for poses and loop_markers (e.g. odom); empty: none"/>
  <arg name="queue_policy" default="" doc="drop_oldest (live) or process_all (bags); empty: drop_oldest"/>
  <arg name="standalone" default="false" doc="Run the standalone node instead of a nodelet"/>
  <arg name="manager" default="loop_closure_manager"
       doc="Nodelet manager (the driver's, e.g. velodyne_nodelet_manager, with start_manager:=false)"/>
  <arg name="start_manager" default="true" doc="Start the manager named by `manager`"/>
  <arg name="rviz" default="false" doc="Start rviz with config/loop_closure.rviz"/>

  <include file="$(find intensity_loop_closure)/launch/loop_closure.launch">
    <arg name="points" value="$(arg points)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="database_dir" value="$(arg database_dir)"/>
    <arg name="fixed_frame" value="$(arg fixed_frame)"/>
    <arg name="queue_policy" value="$(arg queue_policy)"/>
    <arg name="standalone" value="$(arg standalone)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="start_manager" value="$(arg start_manager)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
</launch>
