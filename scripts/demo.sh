#!/usr/bin/env bash
# The main job: installs what is missing and builds; simulates the default drive (OS1-64, route
# "town": 1558 scans, 156 s of driving with revisits in the same and the opposite direction and
# in the other lane) and a separate training drive in another town; runs the paper's evaluation
# of its five configurations with and without verification (`ilc evaluate --sweep paper`, the
# bag-of-words vocabularies trained on the training drive); prints the table and writes the
# plots; evaluates the same route seen by a simulated VLP-16 (keyframes from local maps) and an
# OS1-32 with the default configuration. Also builds the intensity panorama of every real scan in ../shared/data, and with the
# GUI packages (scripts/setup.sh --gui) takes an rviz screenshot of the drive (scripts/screenshot.sh).
# Usage: scripts/demo.sh [OUTPUT_DIR]   (default: out/demo)
#   ILC_DEMO_RESIMULATE=1 simulates again even when OUTPUT_DIR already holds the drives.
set -euo pipefail
source "$(dirname "$0")/env.sh"
out=${1:-$ILC_ROOT/out/demo}
start=$(date +%s)
elapsed() { echo "$(($(date +%s) - start)) s"; }

echo "demo: installing what is missing and building (log: $ILC_BUILD_DIR.demo-build.log)"
# Only the `ilc` program (and the libraries it needs): tests and benchmarks are test.sh's.
"$ILC_ROOT/scripts/build.sh" ilc >"$ILC_BUILD_DIR.demo-build.log" 2>&1 ||
  { tail -50 "$ILC_BUILD_DIR.demo-build.log"; exit 1; }
ilc="$ILC_BUILD_DIR/devel/lib/intensity_loop_closure/ilc"
mkdir -p "$out/panoramas"
echo "demo: built ($(elapsed))"

# 1. Panoramas of the real recordings (or of the built-in synthetic scan).
: >"$out/panoramas/panoramas.jsonl"
run() {  # run NAME INPUT [ilc options...]
  local name=$1 input=$2
  shift 2
  "$ilc" panorama "$input" --out "$out/panoramas/$name.png" --json "$@" |
    tee -a "$out/panoramas/panoramas.jsonl" >/dev/null
}
if [[ -n "${ILC_DATA_DIR:-}" && -d "$ILC_DATA_DIR" ]]; then
  echo "demo: panoramas of the real scans in $ILC_DATA_DIR"
  run os2_128_street "$ILC_DATA_DIR/ouster/os2_128_street.bag" --sensor os2-128
  run os1_64_legacy_indoor "$ILC_DATA_DIR/ouster/os1_64_legacy_indoor.bag" --sensor os1-64 --row-scale 2
  run os1_32 "$ILC_DATA_DIR/ouster/os1_32.bag" --sensor os1-32 --row-scale 4
  run os2_32 "$ILC_DATA_DIR/ouster/os2_32.bag" --sensor os2-32 --row-scale 4
  run os0_32 "$ILC_DATA_DIR/ouster/os0_32.bag" --sensor os0-32 --row-scale 4
  for i in 0 1 2; do
    run "os1_128_lb_$i" "$ILC_DATA_DIR/ouster/os1_128_lb_3frames.bag" --index "$i" --sensor os1-128
  done
  run vlp16 "$ILC_DATA_DIR/velodyne/vlp16.bag" --sensor vlp16 --row-scale 8
  run vlp32c "$ILC_DATA_DIR/velodyne/vlp32c.bag" --sensor vlp32c --row-scale 4
  run vls128 "$ILC_DATA_DIR/velodyne/vls128.bag" --sensor vls128
  for f in "$ILC_DATA_DIR"/kitti00/sequences/00/velodyne/*.bin; do
    run "kitti00_$(basename "$f" .bin)" "$f" --sensor hdl64e --row-scale 2
  done
else
  echo "demo: no shared data found (set ILC_DATA_DIR); panorama of the built-in synthetic scan"
  run synthetic_street synthetic --row-scale 2
fi
python3 - "$out/panoramas/panoramas.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
print(f"{'input':46s} {'sensor':8s} {'mode':10s} {'size':>9s} {'valid':>6s} {'rows filled':>11s} {'ms':>6s}")
for r in rows:
    print(f"{r['input'][:46]:46s} {r['sensor']:8s} {r['mode']:10s} {r['rows']:>4d}x{r['cols']:<4d} "
          f"{100*r['valid_fraction']:5.1f}% {r['empty_rows_filled']:>11d} {r['time_ms']:6.2f}")
PY
echo "demo: panoramas written to $out/panoramas ($(elapsed))"

# 2. The simulated drives: the evaluated one, and a training drive in another town (seed 2)
# for the vocabularies, which must not be trained on evaluated scans (paper Sec. IV-C).
simulate() {  # simulate DIR ilc-simulate-options...
  local dir=$1
  shift
  if [[ -f "$dir/summary.json" && -f "$dir/sequence.bag" && -z "${ILC_DEMO_RESIMULATE:-}" ]]; then
    echo "demo: reusing the drive in $dir"
    return
  fi
  rm -rf "$dir"
  "$ilc" simulate "$@" --out "$dir" -q
}
echo "demo: simulating the default drive (OS1-64, route town, seed 1) and a training drive"
simulate "$out/drive" --sensor os1-64 --route town --seed 1
simulate "$out/training_drive" --sensor os1-64 --route loop --seed 2 --scans 300
echo "demo: drives simulated ($(elapsed))"

# 3. The evaluation.
if [[ -z "${ILC_MODELS_DIR:-}" || ! -f "$ILC_MODELS_DIR/alike_t/alike_t.onnx" ]]; then
  echo "demo: the learned extractor's model is missing (set ILC_MODELS_DIR to ../shared/models)" >&2
  exit 1
fi
echo "demo: ilc evaluate --sweep paper (5 configurations, verification off and on)"
rm -rf "$out/evaluation"
# The odometry deskews every scan to the start of its sweep (the time of its stamp and of the
# simulator's ground truth) and feeds the reference pose-graph backend, which shows what each
# configuration's closures do to a map. Every scan is a keyframe, as in the paper (the package's
# keyframe policy follows in 3c).
"$ilc" evaluate "$out/drive/sequence.bag" --ground-truth "$out/drive/ground_truth_tum.txt" \
  --odometry "$out/drive/odometry_tum.txt" --stamp-tolerance 0.1 --every-scan \
  --sweep paper --train-input "$out/training_drive/sequence.bag" --out "$out/evaluation" \
  >"$out/evaluation.log"
python3 - "$out/evaluation/summary.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"\n{j['scans_evaluated']} scans, {j['configurations'][0]['queries_with_loop']} with a true "
      f"loop (within {j['gt_distance_m']:g} m of a scan more than "
      f"{j['configurations'][0]['exclusion_window']} scans earlier)")
print(f"{'configuration':17s} {'verification':12s} {'max F1':>7s} {'R@100P':>7s} {'ms/scan':>8s} "
      f"{'closures':>8s} {'wrong':>6s} {'t p50':>6s} {'NEES':>6s} {'ATE odo':>8s} {'ATE opt':>8s}")
for c in j["configurations"]:
    line = (f"{c['name']:17s} {'on' if c['verification'] else 'off':12s} {c['max_f1']:7.3f} "
            f"{c['recall_at_100_precision']:7.3f} {c['median_ms_per_scan']:8.1f}")
    if "closure_pose_error" in c:
        pe, t = c["closure_pose_error"], c.get("trajectory", {})
        nees = "-" if pe["nees_mean"] is None else f"{pe['nees_mean']:.1f}"
        line += (f" {pe['accepted']:8d} {pe['wrong_2m_10deg']:6d} {pe['translation_m']['p50']:6.2f}"
                 f" {nees:>6s} {t.get('ate_odometry_m', float('nan')):8.3f}"
                 f" {t.get('ate_optimised_m', float('nan')):8.3f}")
    print(line)
print("wrong: closures off by more than 2 m or 10 deg; ATE: trajectory error (m) of the odometry "
      "and after the reference backend")
PY
python3 "$ILC_ROOT/scripts/plot_evaluation.py" "$out/evaluation" "$out/plots" >/dev/null

# 3b. Sparse sensors on the same route: a VLP-16, whose keyframes come from local maps of its
# last scans (the vlp16 preset), and an OS1-32, whose single scans are enough; the default
# configuration, its sensor guessed from the clouds.
echo
echo "demo: the same route with a VLP-16 and an OS1-32 (ilc evaluate, default configuration)"
simulate "$out/drive_vlp16" --sensor vlp16 --route town --seed 1
simulate "$out/drive_os1_32" --sensor os1-32 --route town --seed 1
for d in vlp16 os1_32; do
  rm -rf "$out/evaluation_$d"
  "$ilc" evaluate "$out/drive_$d/sequence.bag" --ground-truth "$out/drive_$d/ground_truth_tum.txt" \
    --odometry "$out/drive_$d/odometry_tum.txt" --stamp-tolerance 0.1 --every-scan \
    --out "$out/evaluation_$d" >"$out/evaluation_$d.log"
done
python3 - "$out/evaluation_vlp16/summary.json" "$out/evaluation_os1_32/summary.json" <<'PY'
import json, sys
print(f"{'sensor':8s} {'keyframes from':14s} {'keypoints':>9s} {'max F1':>7s} {'R@100P':>7s} "
      f"{'ms/scan':>8s} {'closures':>8s} {'wrong':>6s} {'ATE opt':>8s}")
for path in sys.argv[1:]:
    j = json.load(open(path))
    c = next(c for c in j["configurations"] if c["verification"])
    m = j["local_map"]
    source = f"{m['config']['scans']}-scan map" if m["enabled"] else "one scan"
    pe, t = c["closure_pose_error"], c.get("trajectory", {})
    print(f"{j['sensor']:8s} {source:14s} {c['keypoints_median']:9.0f} {c['max_f1']:7.3f} "
          f"{c['recall_at_100_precision']:7.3f} {c['median_ms_per_scan']:8.1f} {pe['accepted']:8d} "
          f"{pe['wrong_2m_10deg']:6d} {t.get('ate_optimised_m', float('nan')):8.3f}")
PY

# 3c. The package's keyframe policy on the default drive: a keyframe when the odometry says the
# sensor moved 3 m, every scan still queried, one closure per keyframe.
echo
echo "demo: the keyframe policy (ilc evaluate, default configuration: a keyframe every 3 m)"
rm -rf "$out/evaluation_keyframes"
"$ilc" evaluate "$out/drive/sequence.bag" --ground-truth "$out/drive/ground_truth_tum.txt" \
  --odometry "$out/drive/odometry_tum.txt" --stamp-tolerance 0.1 \
  --out "$out/evaluation_keyframes" >"$out/evaluation_keyframes.log"
python3 - "$out/evaluation/summary.json" "$out/evaluation_keyframes/summary.json" <<'PY'
import json, sys
print(f"{'keyframes':18s} {'kept':>11s} {'features':>9s} {'max F1':>7s} {'R@100P':>7s} "
      f"{'ms/scan':>8s} {'closures':>8s} {'wrong':>6s} {'ATE opt':>8s}")
policy = json.load(open(sys.argv[2]))
name = next(c["name"] for c in policy["configurations"] if c["verification"])
for label, j in (("every scan", json.load(open(sys.argv[1]))), ("every 3 m", policy)):
    c = next(c for c in j["configurations"] if c["verification"] and c["name"] == name)
    k, pe, t = c["keyframes"], c["closure_pose_error"], c.get("trajectory", {})
    print(f"{label:18s} {k['keyframes']:5d} / {k['scans']:4d} {k['feature_bytes'] / 1e6:6.1f} MB "
          f"{c['max_f1']:7.3f} {c['recall_at_100_precision']:7.3f} {c['median_ms_per_scan']:8.1f} "
          f"{pe['accepted']:8d} {pe['wrong_2m_10deg']:6d} {t.get('ate_optimised_m', float('nan')):8.3f}")
PY
echo
echo "demo: evaluation in $out/evaluation (summary.json, queries.csv, pr_curves.csv); the sparse"
echo "demo: sensors' in $out/evaluation_vlp16 and $out/evaluation_os1_32, the keyframe policy's"
echo "demo: in $out/evaluation_keyframes"
echo "demo: plots in $out/plots (pr_curves.png, max_f1.png, timing.png, trajectory.png, optimised.png)"

# 4. rviz on the drive: bag_playback.launch plays it into the nodelet and the reference backend
# under Xvfb; the screenshot is README's picture (doc/images/rviz_loop_closure.png).
if command -v rviz >/dev/null && command -v xvfb-run >/dev/null && command -v import >/dev/null; then
  "$ILC_ROOT/scripts/build.sh" ilc_nodelet pose_graph_node >>"$ILC_BUILD_DIR.demo-build.log" 2>&1 ||
    { tail -50 "$ILC_BUILD_DIR.demo-build.log"; exit 1; }
  "$ILC_ROOT/scripts/screenshot.sh" "$out/drive/sequence.bag" "$out/rviz.png"
  echo "demo: rviz screenshot of the drive in $out/rviz.png ($(elapsed))"
else
  echo "demo: no rviz screenshot (scripts/setup.sh --gui installs rviz, xvfb and imagemagick)"
fi
echo "demo: finished in $(elapsed)"
