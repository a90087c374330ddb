# Ouster OS2-128: 128 beams uniform over 22.5 deg (+11.25/-11.25), ouster_ros organised cloud (row 0 = top beam)
sensor: os2-128
description: "Ouster OS2-128: 128 beams uniform over 22.5 deg (+11.25/-11.25), ouster_ros organised cloud (row 0 = top beam)"
projection:
  mode: auto            # organised cloud -> layout; ring field -> ring; xyz only -> spherical (Eq. 2)
  width: 1024           # columns per revolution (ring and spherical paths; organised clouds keep their width)
  height: 128          # rows = beams
  fov_up_deg: 11.25    # elevation of the top beam (spherical path)
  fov_down_deg: 11.25  # depression of the bottom beam, positive down (spherical path)
  ring_order: top_to_bottom
  azimuth_offset_deg: 0.0  # degrees added to azimuths (ring/spherical paths); see doc/configuration.md
  beam_origin_z: 0.078296   # metres from os_sensor up to the lidar origin (spherical path)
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
