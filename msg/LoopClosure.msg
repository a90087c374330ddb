# One verified loop closure: the query scan (the one just processed) closes a loop with an
# earlier keyframe (the match). Everything a pose-graph backend needs to add the edge.

# stamp: the start of the query scan's sweep: its earliest point time (the PointCloud2's
# header.stamp for ouster_ros, velodyne_pointcloud and ilc simulate; for clouds without
# per-point times, the cloud's stamp, or where the azimuth says the sweep starts when they were
# deskewed: deskew.start_azimuth_deg and stamp_azimuth_deg, KITTI's by default, half a sweep
# before the stamp). The points were
# deskewed to that time when a pose source gave the motion over the sweep, and `transform` is
# between the two sensor frames at the starts of their sweeps. frame_id: the sensor frame of the
# query scan (header.frame_id of its PointCloud2).
std_msgs/Header header

# Keyframe ids in the database (0-based, unique across sessions; in read-only mode the query's
# id is the one it would have had, and it is not stored). A closure found by a scan that the
# keyframe policy did not keep (keyframe.min_distance) is handed on to the last keyframe before
# it: query_id, query_session, header.stamp and transform are then that keyframe's, by the
# motion between the two poses.
uint64 query_id
uint64 match_id
# The keyframe verification paired the scan with. When `retargeted`, match_id is a neighbour of
# it in the same session nearer the scan (the retarget_radius parameter), and transform and
# covariance are to match_id, by the motion between the two keyframes' poses.
uint64 verified_match_id
bool retargeted
# Ids of the sessions (runs of the detector on the same database, 1-based) the two keyframes
# were recorded in; they differ for a loop against a previous run.
uint32 query_session
uint32 match_session
# The start of the matched keyframe's sweep (seconds since the epoch, as stored).
time match_stamp
# The matched keyframe's sensor frame (the header.frame_id of its PointCloud2, as stored; ""
# for keyframes of databases written before this field). `transform` is between
# header.frame_id and this frame, at the two keyframes' stamps.
string match_frame_id

# Poses of the two keyframes' sensor frames in the fixed frame `pose_frame_id` (the nodelet's
# fixed_frame, by tf at each keyframe's stamp when it was recorded), valid only when the flag
# is true (no fixed_frame, or no tf at that time: false). For a handed-on closure the query
# pose is the keyframe's it was handed to. A match of an earlier session has its pose in that
# session's fixed frame: same name, but an odometry frame restarts at each run, so compare it
# with the query pose only within one session (query_session == match_session). A keyframe's
# pose is also available later: the get_keyframe service, `ilc db export DIR --tum FILE`.
string pose_frame_id
bool query_pose_valid
geometry_msgs/Pose query_pose
bool match_pose_valid
geometry_msgs/Pose match_pose

# Retrieval score of the match (unitless, in [0, 1]; HBST: fraction of query descriptors with a
# match in the keyframe; bag of words: L1 score).
float64 score
# Number of descriptor correspondences between the two scans offered to verification, and how
# many of them agree with the estimated transform (inliers, within the verifier's inlier
# distance). Both 0 when verification is off.
uint32 matches
uint32 inliers
# True when the transform was estimated and checked by geometric verification; false when
# verification is off (the transform is then identity and the covariance a large diagonal).
bool verified
# Root-mean-square distance of the inlier 3D point pairs after alignment, metres (0 when not
# verified).
float64 rmse
# True when the transform was refined by GICP on the two scans' downsampled clouds (the
# verifier's `icp` option); false: the RANSAC fit of the keypoints' 3D points. icp_fitness: mean
# squared distance of GICP's correspondences, metres^2 (-1 when GICP did not run).
bool icp_refined
float64 icp_fitness
# How the transform was found (before any GICP): the panorama's descriptor pairs; panorama pairs
# sought near where the bird's-eye view's planar fit puts them (a revisit from the other lane or
# the opposite direction); or that planar fit alone, with height, roll and pitch from the two
# scans' ground planes (matches and inliers are then the bird's-eye view's).
uint8 SOURCE_PANORAMA=0
uint8 SOURCE_BEV_GUIDED=1
uint8 SOURCE_BEV_PLANAR=2
uint8 source

# Pose of the query sensor frame in the match sensor frame (translation in metres, rotation as a
# unit quaternion): a point p_q in the query frame is p_m = transform * p_q in the match frame.
geometry_msgs/Transform transform
# Covariance of that transform, 6x6 row-major over (x, y, z, roll, pitch, yaw), in metres^2,
# metres*radians and radians^2. Convention: a perturbation applied on the LEFT, in the match
# frame: the true transform is (R_true = Exp(d_theta) R, t_true = t + d_t), so the error of an
# estimate against this measurement is e = (t_est - t, Log(R_est R^T)) and its cost
# e^T covariance^-1 e (what the reference backend, ilc_backend's PoseGraph, uses). Estimated
# from the inlier fit, scaled by verifier.covariance_scale and floored by
# verifier.min_translation_sd / min_rotation_sd, floors that grow with the distance between the
# two sensors (verifier.translation_sd_per_m / rotation_sd_per_m); a bird's-eye planar closure
# (source 2) has floors of its own (bev.planar_*). Consistent or a little cautious: mean NEES
# 3.3-4.7 on the simulated town drives, 9.8 on the hand-held walk (`ilc evaluate`; 6 would be
# exact).
float64[36] covariance

# How the loop was found: extractor ("orb", "brisk", "surf", "learned") and index ("hbst", "bow").
string extractor
string index
