# Sourced by the scripts: the environment ROS-from-Debian needs (see doc/development.md, "Building by hand").
# Debian's python3 with catkin_pkg and rospy must come first on PATH.
export PATH=/usr/bin:$PATH
export ROS_HOSTNAME=${ROS_HOSTNAME:-localhost}
ILC_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ILC_ROOT
export ILC_BUILD_DIR=${ILC_BUILD_DIR:-$ILC_ROOT/build}
# The shared real recordings and models, when they are beside the project.
if [[ -z "${ILC_DATA_DIR:-}" && -d "$ILC_ROOT/../shared/data" ]]; then
  ILC_DATA_DIR="$(cd "$ILC_ROOT/../shared/data" && pwd)"
  export ILC_DATA_DIR
fi
if [[ -z "${ILC_MODELS_DIR:-}" && -d "$ILC_ROOT/../shared/models" ]]; then
  ILC_MODELS_DIR="$(cd "$ILC_ROOT/../shared/models" && pwd)"
  export ILC_MODELS_DIR
fi
ilc_jobs() { echo "${ILC_JOBS:-$(nproc)}"; }
