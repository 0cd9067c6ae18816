# Main comparison (paper Table "Localization errors"): every method on the 16 trajectories of
# the benchmark (2 lots x 8 maneuvers), 3 simulation seeds. Table: vipsodom table RESULTS
# --layout main (the paper's A-LOAM column is a lidar method we do not have).
name: main
methods: [ekf, visslam, vins, vips]
lots: [lot1, lot2]
trajectories: all
seeds: {from: 1, to: 3}
alignment: posyaw
