#!/usr/bin/env bash
# Installs the Debian packages the package needs (ROS 1 from Debian, OpenCV, PCL, test and
# benchmark libraries), only those that are missing, so repeated runs take a second.
# Usage: scripts/setup.sh [--gui]   (--gui adds rviz, Xvfb and ImageMagick)
# On a machine with a ROS from packages.ros.org (/opt/ros/<distro>) it installs nothing and says
# how to build in a catkin workspace instead: Debian's ROS packages conflict with that ROS.
# ILC_FORCE_DEBIAN_ROS=1 installs them anyway; ILC_OPT_ROS (default /opt/ros) is for testing.
set -euo pipefail

opt_ros=${ILC_OPT_ROS:-/opt/ros}
shopt -s nullglob
ros_distros=("$opt_ros"/*/)
shopt -u nullglob
if ((${#ros_distros[@]})) && [[ -z "${ILC_FORCE_DEBIAN_ROS:-}" ]]; then
  distro=$(basename "${ros_distros[0]}")
  cat >&2 <<EOF
setup: found ROS in $opt_ros ($distro); Debian's ROS packages would conflict with it, so nothing
is installed. Build in a catkin workspace with that ROS instead (doc/install.md):
  source $opt_ros/$distro/setup.bash
  cd ~/catkin_ws          # with this package in src/
  rosdep install --from-paths src --ignore-src -y
  catkin build intensity_loop_closure      # or: catkin_make
  source devel/setup.bash
To install Debian's ROS packages here anyway: ILC_FORCE_DEBIAN_ROS=1 bash scripts/setup.sh
EOF
  exit 1
fi

packages=(
  build-essential cmake catkin googletest libgtest-dev
  libroscpp-dev libnodeletlib-dev pluginlib-dev libpcl-ros-dev libpcl-conversions-dev
  libcv-bridge-dev libtf2-dev libtf2-ros-dev libtf2-msgs-dev libimage-transport-dev librosbag-dev librostest-dev
  libstd-msgs-dev libsensor-msgs-dev libgeometry-msgs-dev libvisualization-msgs-dev libnav-msgs-dev
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure python3-roslib
  ros-std-msgs ros-geometry-msgs ros-sensor-msgs ros-visualization-msgs ros-nav-msgs
  ros-message-generation
  ros-message-runtime
  libopencv-dev libpcl-dev libeigen3-dev
  libnodeletlib-tools rosbash rosout python3-roslaunch python3-rostest python3-rosbag
  python3-rostopic python3-rosnode python3-rosservice python3-nodelet
  python3-std-msgs python3-sensor-msgs python3-geometry-msgs
  zlib1g-dev libsqlite3-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libbenchmark-dev
  libceres-dev
  python3-matplotlib python3-numpy
  clang libclang-rt-14-dev
)
if [[ "${1:-}" == "--gui" ]]; then
  packages+=(rviz xvfb xauth imagemagick)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "setup: installing ${#missing[@]} missing Debian packages: ${missing[*]}"
  if [[ $(id -u) -ne 0 ]]; then
    echo "setup: not root; run as root or install them with apt-get" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all Debian packages present"
fi
