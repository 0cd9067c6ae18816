# Default configuration of the parking-lot simulator (`vipsodom simulate --config FILE`).
# These are the built-in defaults (datasets/include/vipsodom/datasets/simulator.h); a test
# checks that both agree. Every key is optional; unknown keys are errors.
# Noise figures come from named sources, never tuned for a method:
#   IMU white noise:       Bosch BMI088 data sheet (BST-BMI088-DS001), typical output noise:
#                          gyro 0.014 deg/s/sqrt(Hz), accel 175 ug/sqrt(Hz).
#   IMU bias random walk:  not in the data sheet; EuRoC ADIS16448 calibration
#                          (gyro 1.9393e-5 rad/s^2/sqrt(Hz), accel 3.0e-3 m/s^3/sqrt(Hz)).
#   IMU turn-on bias:      sigma = 1/3 of the BMI088 limits (zero-rate offset +-1 deg/s,
#                          zero-g offset +-20 mg).
#   Wheel:                 rear track 1.69 m and vehicle outline from the real rig's
#                          hw.prototxt; tyre-radius scale error +-1 % (issue spec); 0.01 km/h
#                          CAN resolution; zero below 0.4 m/s (ABS sensors lose the signal at
#                          walking speed, spec 0.3-0.5 m/s); 0.01 m/s white noise (assumption).
#   Camera:                front fisheye of hw.prototxt (Kannala-Brandt, 1920x1080); pixel
#                          noise, track lengths, outlier share (spec 2-5 %) and loss bursts are
#                          modelling assumptions, not measured figures.
noise_free: false
lot:
  occupied_share: 0.5
  landmark_density: 1.0
  wear: 0.35
  ceiling_height: 2.9
  reflection_probability: 0.6
driving:
  wheelbase: 2.8
  max_accel: 2.0
  design_accel: 1.0
  min_ramp_time: 2.0
  min_turn_radius: 4.5
  transition_length: 1.0
imu:
  rate_hz: 100
  gyro_noise_density: 2.443460952792061e-04   # 0.014 deg/s/sqrt(Hz)
  accel_noise_density: 1.71616375e-03         # 175 ug/sqrt(Hz)
  gyro_random_walk: 1.9393e-05
  accel_random_walk: 3.0e-03
  gyro_turn_on_bias_sigma: 5.817764173314432e-03   # 1/3 deg/s
  accel_turn_on_bias_sigma: 6.537766666666667e-02  # 20/3 mg
  p_v_b: [1.45, 0.0, 0.45]   # IMU (body frame) in the vehicle frame (rear-axle origin)
wheel:
  rate_hz: 100
  track_width: 1.69
  scale_error_max: 0.01
  noise_sigma: 0.01
  resolution: 2.777777777777778e-03   # 0.01 km/h
  min_speed: 0.4
camera:
  rate_hz: 20
  pixel_noise_sigma: 0.7
  max_range: 25.0
  max_incidence_deg: 90.0
  max_features: 150
  mean_track_length: 30.0
  detection_probability: 0.7
  outlier_track_share: 0.03
  loss_burst_rate_hz: 0.04
  loss_burst_min_s: 0.3
  loss_burst_max_s: 1.2
  loss_burst_drop_share: 0.8
  image_scale: 1.0
bev:
  rate_hz: 10
  size_px: 576
  extent_m: 11.32
