# Velodyne HDL-64E as in KITTI: 64 beams over 26.9 deg (+2/-24.9, two blocks of different spacing); KITTI .bin has no ring, so the spherical path applies
sensor: hdl64e
description: "Velodyne HDL-64E as in KITTI: 64 beams over 26.9 deg (+2/-24.9, two blocks of different spacing); KITTI .bin has no ring, so the spherical path applies"
projection:
  mode: auto            # organised cloud -> layout; ring field -> ring; xyz only -> spherical (Eq. 2)
  width: 1024           # columns per revolution (ring and spherical paths; organised clouds keep their width)
  height: 64           # rows = beams
  fov_up_deg: 2        # elevation of the top beam (spherical path)
  fov_down_deg: 24.9   # depression of the bottom beam, positive down (spherical path)
  ring_order: bottom_to_top
  azimuth_offset_deg: 0.0  # degrees added to azimuths (ring/spherical paths)
  beam_origin_z: 0.0    # metres (spherical path)
  min_range: 0.3        # metres
  max_range: 0.0        # metres, 0 = no limit
  fill_empty_rows: true
  empty_row_ratio: 0.2
  fill_isolated_pixels: true
  fill_max_range_ratio: 0.1
  intensity:
    mapping: percentile # fixed | percentile | clahe; 0-99.9 % measured best for 8-bit / 0-1 intensities (doc/pipeline.md)
    low_percentile: 0.0
    high_percentile: 99.9
    gamma: 1.0
cloud:
  intensity_field: intensity
  ring_field: ring
# Beam elevations, degrees, row 0 = top (the simulator casts these; the projection's spherical
# path spreads rows uniformly over fov_up_deg..-fov_down_deg). Two blocks of 32 lasers: the upper
# 1/3 degree apart from +2 down to -8.33, the lower from -8.83 (half a degree below) to -24.9,
# ~0.52 degrees apart (HDL-64E S2 manual; KITTI's sensor).
beams:
  elevation_deg: [
    2.000000, 1.666667, 1.333333, 1.000000, 0.666667, 0.333333, 0.000000, -0.333333,
    -0.666667, -1.000000, -1.333333, -1.666667, -2.000000, -2.333333, -2.666667, -3.000000,
    -3.333333, -3.666667, -4.000000, -4.333333, -4.666667, -5.000000, -5.333333, -5.666667,
    -6.000000, -6.333333, -6.666667, -7.000000, -7.333333, -7.666667, -8.000000, -8.333333,
    -8.833333, -9.351613, -9.869892, -10.388172, -10.906452, -11.424731, -11.943011, -12.461290,
    -12.979570, -13.497849, -14.016129, -14.534409, -15.052688, -15.570968, -16.089247, -16.607527,
    -17.125806, -17.644086, -18.162366, -18.680645, -19.198925, -19.717204, -20.235484, -20.753763,
    -21.272043, -21.790323, -22.308602, -22.826882, -23.345161, -23.863441, -24.381720, -24.900000]
