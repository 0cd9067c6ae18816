# VIPS-Odom with the VISSLAM hard-match slot association (same slot when the averaged
# centre is within 0.5 m, new slot beyond 2 m, otherwise discarded) instead of SORT: the
# paper's association comparison.
method: vips_hardmatch
estimator: sliding_window
frontend:
  mode: measurements        # pre-tracked features (simulator, features.csv); images: KLT
  max_features: 110         # N of the paper's sensitivity study (50, 110, 200)
  min_distance_px: 30
  # F-RANSAC threshold in pixel-equivalents: 3 sigma of the epipolar distance of tracks with
  # 0.7 px noise per coordinate (the simulator's figure). VINS's 1 px rejects ~30 % of such
  # inlier tracks per frame, and a rejected track is gone for good.
  ransac_threshold_px: 3.0
  ps_features: true         # slot corners as extra features (paper §III-D, "front")
  keyframe_parallax_px: 10
  keyframe_min_tracked: 20
backend:
  mode: window              # window | batch (reference: all keyframes, no marginalization)
  window_size: 10           # K of the paper's sensitivity study (7, 10, 13)
  solver: {linear_solver: DENSE_SCHUR, max_iterations: 8}
factors:
  reprojection: {enabled: true, pixel_sigma: 1.5, loss: {type: cauchy, scale: 1.0}}
  imu_wss: {enabled: true, use_wss: true}
  marginalization_prior: {enabled: true}
  ps_registration:          # "back": slot centres registered in the window
    enabled: true
    reweight: true          # the paper's alpha; false = alpha 1 (vips_noreweight)
    sigma: 0.1              # m, horizontal, per slot-centre observation
    sigma_z: 0.1
    loss: {type: cauchy, scale: 1.0}
slots:
  enabled: true
  source: detections        # detections | slots (slots.csv) | detector (classical, BEV images)
  min_confidence: 0.5       # the paper's detection threshold
  tracking: {association: hard_match, same_slot_distance_m: 0.5, new_slot_distance_m: 2.0}
