<!-- Loop closures next to an Ouster driver (ouster_ros), or on an Ouster bag.
     roslaunch intensity_loop_closure ouster.launch sensor:=os1-64 fixed_frame:=odom
     ouster_ros publishes organised clouds in os_sensor, on /ouster/points (legacy:=true: the
     ouster_ros before 0.9, /os_cloud_node/points). With `manager` set to the driver's nodelet
     manager (/ouster/os_nodelet_mgr; legacy: /os_nodelet_mgr) and start_manager:=false the
     clouds are not copied. -->
<launch>
  <arg name="sensor" default="os1-64"
       doc="Ouster preset: os0-32, os0-64, os0-128, os1-32, os1-64, os1-128, os2-32, os2-64, os2-128"/>
  <arg name="legacy" default="false"
       doc="true: the legacy ouster_ros (before 0.9), whose clouds are on /os_cloud_node/points"/>
  <arg name="points" default="$(eval '/os_cloud_node/points' if legacy else '/ouster/points')"
       doc="The driver's cloud topic (default /ouster/points; legacy:=true: /os_cloud_node/points)"/>
  <arg name="intensity_field" default="intensity"
       doc="Field read as intensity: intensity (signal photons) or reflectivity"/>
  <arg name="config" default="$(find intensity_loop_closure)/config/loop_closure.yaml"
       doc="Detector configuration (keys of config/loop_closure.yaml)"/>
  <arg name="database_dir" default="" doc="Database folder; empty: the one in `config`"/>
  <arg name="fixed_frame" default="" doc="tf2 frame for poses and loop_markers (e.g. odom); empty: none"/>
  <arg name="queue_policy" default="" doc="drop_oldest (live) or process_all (bags); empty: drop_oldest"/>
  <arg name="standalone" default="false" doc="Run the standalone node instead of a nodelet"/>
  <arg name="manager" default="loop_closure_manager"
       doc="Nodelet manager (the driver's, /ouster/os_nodelet_mgr, with start_manager:=false)"/>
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
  <!-- The cloud field used as intensity (the presets read `intensity`). -->
  <param name="loop_closure/cloud/intensity_field" value="$(arg intensity_field)"/>
</launch>
