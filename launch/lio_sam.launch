<!-- The loop-closure nodelet next to LIO-SAM (or LVI-SAM, liorf), which takes external loop
     closures as [query_stamp, match_stamp] on lio_loop/loop_closure_detection and registers the
     two keyframes itself:
     roslaunch intensity_loop_closure lio_sam.launch points:=/points_raw sensor:=vlp16
     LIO-SAM publishes tf odom -> its lidar frame, which gives the keyframes their poses (and the
     vlp16 preset its local maps). -->
<launch>
  <arg name="points" default="/points_raw" doc="The cloud topic LIO-SAM reads (its pointCloudTopic)"/>
  <arg name="sensor" default="" doc="Sensor preset (vlp16, os1-64, ...); empty: the one in config/loop_closure.yaml"/>
  <arg name="fixed_frame" default="odom" doc="LIO-SAM's odometryFrame: keyframe poses from tf"/>
  <arg name="database_dir" default="" doc="Database folder; empty: in memory"/>
  <arg name="min_time_difference" default="30.0"
       doc="Seconds between the two keyframes of a pair at least (LIO-SAM's historyKeyframeSearchTimeDiff: it skips closer pairs)"/>
  <arg name="min_interval" default="1.0"
       doc="Seconds of scan time between two pairs sent at most once (LIO-SAM takes one per loop-closure cycle, loopClosureFrequency 1 Hz)"/>

  <include file="$(find intensity_loop_closure)/launch/loop_closure.launch">
    <arg name="points" value="$(arg points)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="fixed_frame" value="$(arg fixed_frame)"/>
    <arg name="database_dir" value="$(arg database_dir)"/>
  </include>
  <node pkg="intensity_loop_closure" type="lio_sam_bridge" name="lio_sam_bridge" output="screen">
    <param name="min_time_difference" value="$(arg min_time_difference)"/>
    <param name="min_interval" value="$(arg min_interval)"/>
  </node>
</launch>
