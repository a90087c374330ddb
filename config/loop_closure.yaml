# Loop detector configuration (every key is optional; these are the defaults).
# Read by `ilc match --config`, `ilc evaluate --config` and the nodelet (as its private
# parameters). Unknown keys are errors. Relative paths are relative to this file's folder.

# Sensor preset (config/sensors/<name>.yaml, dashes for underscores) or a preset file; sets the
# projection, how cloud fields are read and whether keyframes come from a local map of the last
# scans (on for vlp16). `projection:`, `cloud:` and `local_map:` maps override its keys.
sensor: os1-64

features:
  extractor: orb          # orb | brisk | surf | learned (the paper's Table I settings)
  vertical_upsample: 2    # rows x2 before extraction: ORB's 8 levels fit a 64-row panorama
  # detector: fast        # brisk/surf keypoints: fast (paper) | native (scale space)
  # model: ../models/alike_t.onnx   # learned: ONNX file (default $ILC_MODELS_DIR/alike_t/alike_t.onnx)
  # orb:                 # Table I: features 300, scale_factor 1.2, levels 8, edge_threshold 15
  #   pyramid: circular  # circular (levels keep every column: a yaw rotation by whole columns
  #                      # gives the same features) | opencv (cv::ORB's resized levels)
  # brisk:               # Table I: threshold 30, octaves 3, pattern_scale 1
  #   implementation: ilc  # ilc (cv::BRISK's descriptor computed here, about 2x faster; 99.6 %
  #                        # of the bits equal) | opencv (cv::BRISK::compute)
  # learned:             # min_probability 0.05, max_features 300 (Table I)
  #   align_columns: true  # roll the panorama to a canonical column before the network (which
  #                        # is not shift-equivariant) and the keypoints back
  #   sparse_head: true    # ALIKE-style heads: scores from each branch at its own resolution,
  #                        # descriptors at the keypoints only (same results, 3x faster)

index: hbst               # hbst (binary descriptors) | bow (needs `vocabulary`)
hbst:
  max_leaf_size: 50       # N_max, descriptors
  max_imbalance: 0.1      # delta_max
  match_distance: 25      # tau, bits
# vocabulary: vocabulary.bin   # bow: made with `ilc train-vocabulary`
bow_normalise: false      # bow: divide by the score against the previous scan

exclusion_window: 120     # candidates among the most recent N scans are ignored (paper: 120)
exclusion_seconds: 0.0    # ...and those of the last N seconds (0 = off)
exclusion_distance: 0.0   # ...and those less than N metres of travel back, by the scans' poses
                          # (0 = off)
keyframe:                 # which scans are kept for later scans to find (0 = criterion off)
  min_distance: 3.0       # metres moved from the last keyframe, by the scan's pose (tf/odometry).
                          # Seed 1, `ilc evaluate --odometry`: 23 % of the scans kept (every scan:
                          # max F1 0.934, 39 MB of features; 3 m: 0.919, 8.8 MB, no wrong pose,
                          # trajectory error 0.152 -> 0.147 m; 2 m: 0.913, 0.176 m)
  min_rotation_deg: 0.0   # or degrees turned (a 360-degree scan turned in place sees the same
                          # place: off)
  max_interval: 0.0       # seconds, for scans without a pose (0 = every such scan is a keyframe)
  query_all: true         # every scan is queried; a closure of a scan that is not a keyframe is
                          # handed on to the last keyframe (by the motion between the two poses)
  max_closures: 1         # closures per keyframe, its own and those handed on to it (0 = no
                          # limit; without it the trajectory error above is 0.191 m)
top_k: 5                  # candidates verified per scan (and bev.top_k more from the bird's-eye view)
max_closures_per_scan: 1  # accepted closures returned per scan, the first by closure_order (0 =
                          # all): more closures of one scan to neighbouring keyframes count one
                          # measurement several times in a backend (seed 1, 3 m keyframes:
                          # trajectory error 0.171 m with all, 0.147 m with 1)
closure_order: inliers    # which accepted closure comes first: inliers (most) | nearest (shortest
                          # verified translation). Seed 1, 3 m keyframes: nearest has max F1 0.961
                          # (0.919), closure error p50 0.078 m (0.104), but trajectory error
                          # 0.185 m (0.147): its closures have fewer inliers and hold the map less
nearest_min_inlier_ratio: 0.0  # nearest: of the closures with at least this fraction of the most
                          # inliers (0.5: max F1 0.946, trajectory error 0.159 m on seed 1;
                          # 0.895 and 0.190 m on seed 5, where inliers gives 0.867 and 0.168 m)
place:                    # closures to one place: match keyframes of one session near each other
  radius: 5.0             # metres between their poses: one closure per place and scan (0 = off;
                          # with all closures per scan, seed 1: 109 closures instead of 191,
                          # trajectory error 0.154 m instead of 0.171)
  keyframes: 0            # ...or at most N keyframe ids apart, for keyframes without poses
  min_interval: 0.0       # seconds between two closures to one place (0 = off; seed 1 with 2 s:
                          # 46 closures, trajectory error 0.192 m)
retarget_radius: 10.0     # metres: a closure goes to the keyframe nearest the scan among its
                          # match's neighbours (same session, poses this close to the match's), by
                          # the motion between their poses (0 = off). Seed 1, 3 m keyframes: max F1
                          # 0.963 (off: 0.919), trajectory error 0.150 m (0.147); seed 3: 0.969
                          # (0.862), 0.146 m (0.151)
max_closure_distance: 6.0 # metres: closures longer than this (after retargeting) are not returned
                          # (0 = off). Chosen on seed 1 by the trajectory error (off, 10, 8, 7, 6,
                          # 5 m: 0.150, 0.155, 0.132, 0.130, 0.128, 0.145 m); seeds 3 and 5 at 6 m:
                          # 0.138 (off: 0.146) and 0.167 m (0.169)
odometry_check:           # a verified closure the poses contradict is refused: within a session,
                          # its translation more than min_error + max_drift x the path between the
                          # two keyframes from their relative pose by the poses (odometry, tf)
  max_drift: 0.1          # fraction of the path (0 = off; the simulated odometry: at most 0.013)
  min_error: 2.0          # metres always allowed
min_score: 0.0            # retrieval score a candidate needs, 0..1
verification: true        # false: the paper's pure retrieval (best candidate, unverified)

matcher:                  # query-candidate descriptor pairs for verification
  ratio: 0.95             # Lowe's ratio test (1 = off)
  max_hamming: 64         # bits per 256 bits of a binary descriptor (BRISK's 512: twice)
  max_l2: 0.7             # float descriptors
  mutual: false           # keep only mutual nearest neighbours
  directions: both        # both: mutual, ratio test both ways | either | query (one direction);
                          # both/either give the same pairs for (A, B) and (B, A)

verifier:                 # RANSAC on 3D-3D pairs (the keypoints' 3D points)
  max_iterations: 500
  inlier_distance: 0.5    # metres
  min_inliers: 20         # unrelated real scans reach 14-16 (KITTI, Ouster); a near-identity pose
                          # between two streets of one width reached 18 on another town
  min_inlier_ratio: 0.25
  max_rotation_sd: 0.5    # degrees, sd of the rotation about its least determined axis (0 = off)
  # Degenerate inlier sets (0 = off); each measured in both scans, the worse decides:
  max_near_fraction: 0.5  # at most this fraction of the inliers within near_range of a sensor
  near_range: 2.0         # metres
  min_line_spread: 0.3    # metres, second principal spread (not on one line)
  min_height_spread: 0.1  # metres, z from 10th to 90th percentile (not only the ground)
  min_azimuth_span: 0.0   # degrees of azimuth the inliers cover (off by default)
  min_keypoint_overlap: 0.5  # fraction of all keypoints (not only the pairs) that the fit puts
  overlap_distance: 1.0      # within this many metres of the other scan's keypoints, both ways
  min_panorama_overlap: 0.58 # the same for a fit of the panorama's own pairs (a near-identity
                             # fit of two places 190 m apart had 0.54; correct ones 0.595 and up)
  # Covariance of an accepted closure: covariance_scale x the fit's, plus these floors (the fit
  # alone is about 35x too confident); a consistent covariance gives NEES 6 (`ilc evaluate`).
  covariance_scale: 1.0
  min_translation_sd: 0.025  # metres, on x, y and z
  min_rotation_sd: 0.14      # degrees, on roll, pitch and yaw
  translation_sd_per_m: 0.01  # the floors grow per metre between the two sensors (the error of a
  rotation_sd_per_m: 0.02     # fit grows with the change of viewpoint: median 0.04 m at < 1 m,
                              # 0.13 m at 4 m on the simulated drive)
  min_sample_spread: 0.5  # metres, sides of a minimal sample's triangle
  refine_iterations: 3
  seed: 42

bev:                      # the bird's-eye view: a second image, index and verification path, for
                          # revisits from the other lane or in the opposite direction
  enabled: true           # (off in code: LoopDetectorConfig alone is the paper's pipeline)
  cell_size: 0.4          # metres per pixel
  range: 40.0             # metres: the image covers +-range around the sensor
  min_height: 0.3         # metres above the scan's ground: cells where the scene rises show its
  max_height: 3.0         # height (saturated here), in the upper half of the grey levels
  ground_intensity: true  # ground cells within ground_range show the road's intensity (paint,
  ground_range: 20.0      # patches) in the lower half
  max_features: 500       # ORB on the image
  fast_threshold: 20
  levels: 3               # ORB pyramid levels
  top_k: 5                # candidates from the bird's-eye index, after the panorama's
  inlier_distance: 1.0    # metres, RANSAC of the planar motion between the two images
  min_inliers: 20         # planar inliers before the panorama keypoints are paired near where the
  guided_radius: 1.5      # planar motion puts them (metres) and verified as above
  min_accept_inliers: 40  # a planar fit this strong, its inliers spread over min_spread metres, is
  min_spread: 3.0         # a closure on its own when the panorama's pairs do not verify (0 = never)
  planar_translation_sd: 0.035      # covariance floors of such a closure (metres; degrees), growing
  planar_rotation_sd: 0.2           # per metre apart like the verifier's: a planar fit on a 0.4 m
  planar_translation_sd_per_m: 0.015  # grid is less precise than a 3D fit of panorama pairs
  planar_rotation_sd_per_m: 0.03

deskew:                   # motion within a sweep: each point moved to the start of its sweep,
                          # the time of a keyframe's stamp and pose (doc/pipeline.md#deskewing)
  enabled: true           # whenever the motion is known: tf (nodelet), --odometry (ilc evaluate,
                          # ilc detect), --velocity-a/-b (ilc match); else scans are used as measured
  sweep_period: 0.1       # seconds per revolution (0.05 for 20 Hz modes): the motion's span
  azimuth_times: true     # clouds without per-point times (KITTI): times from the azimuth, with
  clockwise: true         # the rotation seen from above, where the sweep starts and ends, and the
  start_azimuth_deg: 180.0  # azimuth faced at the cloud's stamp (degrees, x forward, y left;
  stamp_azimuth_deg: 0.0    # KITTI's: starts at the rear, stamped facing forward)
  max_speed: 60.0         # m/s and deg/s: a faster motion is taken for a bad pose and the scan is
  max_turn_rate_deg: 180.0  # used as measured

icp:                      # optional GICP refinement (PCL) of accepted candidates
  enabled: false          # true: keyframes also keep a voxel-downsampled cloud
  voxel_size: 0.5         # metres
  max_correspondence_distance: 1.0  # metres
  max_iterations: 30
  max_fitness: 0.15       # m^2, mean squared correspondence distance to trust the result
  max_correction: 1.0     # metres the refinement may move the RANSAC transform
  reject_on_failure: false  # untrusted refinement: reject the candidate (else keep RANSAC's)

database_dir: ""          # "" = in memory; a folder = persistent, crash-safe database
read_only: false          # true: localise against a saved database without inserting
snapshot_interval: 500    # keyframes between index snapshots (0 = only on shutdown)
# When a keyframe cannot be written (disk full, read-only, I/O error) it is still queried and
# indexed, and held in memory until the database takes writes again (retried after 1, 2, 4, ...
# s of scan time, up to database_retry_max_interval); beyond memory_fallback_keyframes held,
# scans are queried only. About 22 kB each with ORB (300 keypoints), more with ICP clouds.
memory_fallback_keyframes: 12000
database_retry_max_interval: 60.0  # s
