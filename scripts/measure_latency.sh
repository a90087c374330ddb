#!/usr/bin/env bash
# Latency of the loop-closure nodelet at 10 Hz playback: from a PointCloud2's publication to the
# LoopClosureArray of the same scan, median and p95, with the nodelet in the publishing process
# (as in a driver's nodelet manager) and as the standalone node (another process). A figure,
# not a test. Needs a built tree (scripts/build.sh).
# Usage: scripts/measure_latency.sh [BAG...]
#   default: the rostests' simulated revisit bags (OS1-64, 60 scans), played twice, so that the
#   second pass closes loops with everything of the first.
set -euo pipefail
source "$(dirname "$0")/env.sh"
cmake --build "$ILC_BUILD_DIR" -j "$(ilc_jobs)" --target ilc_nodelet loop_closure_node \
  nodelet_latency make_revisit_bags >/dev/null
set +u  # catkin's setup scripts read unset variables
source "$ILC_BUILD_DIR/devel/setup.bash"
set -u
bin="$ILC_BUILD_DIR/devel/lib/intensity_loop_closure"
tmp=$(mktemp -d)
port=$((20000 + RANDOM % 20000))
export ROS_MASTER_URI=http://localhost:$port
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
roscore -p "$port" >"$tmp/roscore.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do rosparam get /rosdistro >/dev/null 2>&1 && break; sleep 0.2; done
bags=("$@")
if ((${#bags[@]} == 0)); then
  "$bin/make_revisit_bags" "$tmp" >/dev/null
  bags=("$tmp/first.bag" "$tmp/second.bag")
fi
rosparam load "$ILC_ROOT/config/loop_closure.yaml" /loop_closure
rosparam load "$ILC_ROOT/config/nodelet.yaml" /loop_closure
rosparam set /loop_closure/exclusion_window 20

echo "== nodelet in the publishing process (intra-process, no serialisation)"
"$bin/nodelet_latency" --load --repeat 2 "${bags[@]}"

echo "== standalone node (another process)"
"$bin/loop_closure_node" >"$tmp/node.log" 2>&1 &
node=$!
pids+=("$node")
"$bin/nodelet_latency" --repeat 2 "${bags[@]}"
kill -INT "$node"
wait "$node" || true

echo "== standalone node with a database on disk (one committed transaction per keyframe)"
"$bin/loop_closure_node" _database_dir:="$tmp/db" >"$tmp/node_db.log" 2>&1 &
node=$!
pids+=("$node")
"$bin/nodelet_latency" --repeat 2 "${bags[@]}"
kill -INT "$node"
wait "$node" || true
