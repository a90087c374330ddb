<?xml version="1.0"?>
<package format="3">
  <name>intensity_loop_closure</name>
  <version>0.1.0</version>
  <description>
    Loop closure detection for LiDAR SLAM from the intensity channel of 3D LiDAR scans: intensity
    panoramas, FAST+ORB/BRISK/SURF and learned features, HBST and bag-of-words retrieval, geometric
    verification with the 3D points, a persistent database, and a nodelet that publishes loop
    closures for a pose-graph backend (after Di Giammarino et al., IROS 2021).
  </description>
  <maintainer email="dev@intensity-loop-closure.local">intensity_loop_closure developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>rosbag</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>image_transport</depend>
  <depend>cv_bridge</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>nav_msgs</depend>
  <!-- The nodelet's thresholds at run time (cfg/Thresholds.cfg); CMake builds without it. -->
  <depend>dynamic_reconfigure</depend>
  <!-- System libraries under their rosdep keys (rosdistro rosdep/base.yaml). OpenCV includes
       cv::dnn, which reads the learned detector's ONNX model: no other ONNX runtime. -->
  <depend>libopencv-dev</depend>
  <depend>eigen</depend>
  <depend>libsqlite3-dev</depend>
  <depend>zlib</depend>
  <depend>yaml-cpp</depend>
  <!-- The optional GICP refinement (ilc_refine) uses PCL 1.10 or newer. -->
  <depend>libpcl-all-dev</depend>
  <!-- For the ROS side (the design's pcl_ros::transformPointCloud); the code uses neither yet. -->
  <depend>pcl_ros</depend>
  <depend>pcl_conversions</depend>
  <!-- The reference pose-graph backend (ilc_backend) solves with Ceres. -->
  <depend>libceres-dev</depend>
  <!-- Header-only, for the `ilc` program and its tests. The cli11 key has no rule for Ubuntu
       20.04 (focal, ROS Noetic): there, let rosdep skip it (its skip-keys option) and pass
       -DCLI11_INCLUDE_DIR=<CLI11 source>/include (doc/install.md). -->
  <build_depend>nlohmann-json-dev</build_depend>
  <build_depend>cli11</build_depend>

  <!-- The launch files start rviz on request (rviz:=true); the package runs without it. -->
  <exec_depend>rviz</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>roslaunch</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>gtest</test_depend>
  <!-- Optional: without it CMake skips the programs in benchmark/. -->
  <test_depend>benchmark</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
