# Ouster OS1-32: 32 beams uniform over 45 deg (+22.5/-22.5), ouster_ros organised cloud (row 0 = top beam)
sensor: os1-32
description: "Ouster OS1-32: 32 beams uniform over 45 deg (+22.5/-22.5), ouster_ros organised cloud (row 0 = top beam)"
projection:
  mode: auto            # organised cloud -> layout; ring field -> ring; xyz only -> spherical (Eq. 2)
  width: 1024           # columns per revolution (ring and spherical paths; organised clouds keep their width)
  height: 32           # rows = beams
  fov_up_deg: 22.5     # elevation of the top beam (spherical path)
  fov_down_deg: 22.5   # depression of the bottom beam, positive down (spherical path)
  ring_order: top_to_bottom
  azimuth_offset_deg: 0.0  # degrees added to azimuths (ring/spherical paths); see doc/configuration.md
  beam_origin_z: 0.03618   # metres from os_sensor up to the lidar origin (spherical path)
  min_range: 0.3        # metres
  max_range: 0.0        # metres, 0 = no limit
  fill_empty_rows: true
  empty_row_ratio: 0.2
  fill_isolated_pixels: true
  fill_max_range_ratio: 0.1
  intensity:
    mapping: percentile # fixed | percentile | clahe; 1-99 % measured best for the signal channel (doc/pipeline.md)
    low_percentile: 1.0
    high_percentile: 99.0
    gamma: 1.0
cloud:
  intensity_field: intensity
  ring_field: ring
# Keyframe images from a local map of the last scans (image/local_map.h), needing the poses the
# scans come with (tf / odometry). Off for 32 beams: on the simulated OS1-32 town drive one scan
# already gives max F1 0.922 at 9 ms per scan and 0.165 m after the backend; the local map 0.936
# at 31 ms and 0.217 m (doc/pipeline.md#local-maps). Turn it on where one scan has too few
# keypoints (`ilc features` on a scan: the real VLP-32C and OS1-32 scans give 46 and 65).
local_map:
  enabled: false
  scans: 8              # at most this many scans (the newest included; 8 measured best, doc/pipeline.md)
  distance: 12.0        # metres from the newest scan beyond which older ones are dropped (0 = no limit)
  min_spacing: 0.3      # metres (and min_rotation_deg): a nearer scan replaces the previous one
  min_rotation_deg: 5.0
  rows: 64              # panorama rows over the projection's field of view
  range_ratio: 0.05     # points within this fraction of a pixel's nearest range are averaged
  fill_gap_rows: 3      # empty runs of at most this many pixels in a column are interpolated
  max_gap: 1.0          # seconds between scans above which the map restarts
  max_jump: 5.0         # metres between scans' poses above which the map restarts
  max_points: 2000000   # bound on the points kept
