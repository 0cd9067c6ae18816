# A-LOAM (the paper's LiDAR baseline): LOAM (Zhang & Singh, RSS 2014) as re-implemented on Ceres
# by A-LOAM, LiDAR only — no IMU, wheel, camera or slots (odometry/aloam_estimator.h). It needs
# the dataset's LiDAR scans: the simulator provides them in memory on demand (sim config block
# `lidar`, a roof-mounted VLP-16); a dataset directory needs `simulate --lidar`. Every key is
# optional; the values below are the defaults, written out (in the order the resolved config
# lists them) so the resolved config shows them.
# Sources: "A-LOAM" = the A-LOAM code and its aloam_velodyne_VLP_16.launch; "LOAM" = the paper
# and the authors' loam_velodyne code.
method: aloam
estimator: aloam
aloam:
  features:
    edge_threshold: 0.1            # curvature above: edge candidate (A-LOAM)
    plane_threshold: 0.1           # curvature below: plane candidate (A-LOAM)
    neighbour_block_distance_sq: 0.05  # m²: a pick blocks neighbours closer than this (A-LOAM)
    less_flat_voxel: 0.2           # m: less-flat points downsampled (A-LOAM)
    minimum_range: 0.3             # m: nearer points dropped (A-LOAM VLP-16 launch)
    occlusion_gap_sq: 0.1          # m² (loam_velodyne)
    occlusion_angle: 0.1           # rad (loam_velodyne)
    parallel_beam_ratio_sq: 0.0002 # neighbour gap² / range² (loam_velodyne)
    curvature_neighbours: 5        # c over ±5 points of a ring (LOAM, A-LOAM)
    sectors: 6                     # per ring (A-LOAM)
    max_sharp: 2                   # per sector (A-LOAM)
    max_less_sharp: 20             # per sector, sharp included (A-LOAM)
    max_flat: 4                    # per sector (A-LOAM)
    reject_occluded: true          # LOAM §V-A (A-LOAM dropped it)
    reject_parallel_beams: true    # LOAM §V-A (A-LOAM dropped it)
  # Scan-to-scan odometry at the scan rate.
  match_distance_sq: 25            # m²: nearest neighbour farther is no match (A-LOAM)
  nearby_rings: 2.5                # line/plane partners within this many rings (A-LOAM)
  # Scan-to-map refinement on a local voxel map.
  map_edge_voxel: 0.2              # m (A-LOAM VLP-16 launch: mapping_line_resolution)
  map_plane_voxel: 0.4             # m (A-LOAM VLP-16 launch: mapping_plane_resolution)
  map_radius: 60                   # m: the local map around the sensor (A-LOAM keeps ±125 m of
                                   # 50 m cubes; a garage level fits in 60 m)
  map_max_neighbour_distance_sq: 1 # m² (A-LOAM)
  line_eigen_ratio: 3              # largest / middle eigenvalue of a line (A-LOAM)
  plane_max_distance: 0.2          # m: every neighbour this close to the fitted plane (A-LOAM)
  huber_scale: 0.1                 # m: Huber loss on unit-weight residuals (A-LOAM)
  odometry_iterations: 2           # scan-to-scan re-associations per scan (A-LOAM)
  odometry_solver_iterations: 4    # Ceres iterations each (A-LOAM)
  mapping_every_n_scans: 1         # scan-to-map on every scan (A-LOAM maps what it keeps up with)
  mapping_iterations: 2            # (A-LOAM)
  mapping_solver_iterations: 4     # (A-LOAM)
  map_neighbours: 5                # k of the kNN line/plane fits (A-LOAM)
  deskew: true                     # constant-velocity de-skewing of every point
  mapping: true                    # scan-to-map refinement on
