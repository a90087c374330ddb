<library path="lib/libilc_nodelet">
  <class name="intensity_loop_closure/LoopClosureNodelet" type="ilc::LoopClosureNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      Loop closures from LiDAR intensity panoramas: subscribes to points (sensor_msgs/PointCloud2),
      publishes loop_closures (intensity_loop_closure/LoopClosureArray), panorama and matches
      (sensor_msgs/Image), loop_markers (visualization_msgs/MarkerArray); services save_database,
      reset_session, get_status.
    </description>
  </class>
</library>
