# ROS-only parameters of the loop-closure nodelet (launch/loop_closure.launch loads this file
# after config/loop_closure.yaml into the nodelet's private namespace; the detector's keys are
# in that file). The nodelet rejects unknown keys and bad values at start-up, naming them.

# drop_oldest: live sensors, a scan arriving while the queue is full pushes out the oldest
# (counted as skipped in get_status). process_all: offline bags, every scan is processed.
queue_policy: drop_oldest
# Scans waiting for the worker at most; unset: 2 for drop_oldest, 1000 for process_all.
# queue_size: 2
# Frame of the keyframe poses and of loop_markers, looked up with tf2 at each scan's stamp
# (e.g. odom or map). "" = no lookups: keyframes carry no pose, loop_markers is not published.
fixed_frame: ""
# Seconds to wait for the transform at a scan's stamp.
tf_timeout: 0.1
# Images and markers are only drawn while someone subscribes.
publish_panorama: true
publish_matches: true
publish_markers: true
# The local map a keyframe was rendered from (the vlp16 preset; local_map: in the sensor
# preset) as a PointCloud2 on local_map, in fixed_frame when tf has it.
publish_local_map: false
# Megabytes of PNG-compressed keyframe panoramas kept for the matches image (oldest dropped
# first; a match whose panorama is gone is drawn with its keypoints only). 0 = none.
match_image_cache_mb: 128.0
# Processed scans the get_status timings (median, p95, max) are taken over.
status_window: 200
# Seconds between two loop_markers messages at most (a loop closure publishes at once).
marker_period: 0.5
