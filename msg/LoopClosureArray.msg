# The result of one processed scan: the loop closures accepted for it, best first (empty when
# the scan closes no loop). Published for every processed scan, so that a subscriber also
# learns which scans were processed and under which keyframe id.

# stamp: the query keyframe's time, the start of its sweep (as LoopClosure.header.stamp: the
# PointCloud2's header.stamp for ouster_ros, velodyne_pointcloud and ilc simulate); frame_id:
# the sensor frame of the query scan.
std_msgs/Header header
# Keyframe id given to the scan (0-based, unique across sessions) and its session id (1-based);
# for a scan that is not kept (read-only mode, or left out by the keyframe policy) the id it
# would have had, which the next keyframe gets.
uint64 query_id
uint32 query_session
# True when the scan was kept as a keyframe, indexed for later scans (false in read-only mode,
# for a scan the keyframe policy leaves out (keyframe.min_distance: its closures are handed on
# to the last keyframe), and when the database does not take writes and
# memory_fallback_keyframes are held already).
bool inserted
# True when the keyframe was written to the database; false without a database (database_dir
# ""), in read-only mode, and while it is held in memory because the database does not take
# writes (disk full, read-only file system, I/O error). Held keyframes are written, in order,
# when it does again; until then the closures of every scan are published as usual.
bool persisted
# Keyframes held in memory now because the database does not take writes (count; 0 normally).
uint32 unpersisted_keyframes
# Keypoints extracted from the scan's panorama (count).
uint32 keypoints
# Candidates retrieved from the index (count, before verification).
uint32 candidates
# Time from the PointCloud2 arriving at the nodelet to this message, milliseconds (queueing,
# conversion, tf lookup and detection).
float64 latency_ms
# The accepted loop closures, first by closure_order (most inliers, or the nearest match
# keyframe; best score without verification), at most one per place (place.radius).
LoopClosure[] closures
