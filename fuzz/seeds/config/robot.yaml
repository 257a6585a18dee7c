# i2Nav wheeled robot datasets (IC-GVINS's gvins.yaml for them): ADIS16465 IMU (front-right-down),
# NovAtel OEM-718D RTK, Allied Vision Mako-G131 camera at 1278x1022, hardware-synchronized.
# The bags already carry IC-GVINS's topics /imu0, /gnss0, /cam0.
imudatarate: 200
iswithearth: true
antlever: [-0.37, 0.008, 0.353]
imumodel:
  arw: 0.1       # deg/sqrt(h)
  vrw: 0.1       # m/s/sqrt(h)
  gbstd: 50.0    # deg/h
  abstd: 50.0    # mGal
  corrtime: 1.0  # h
gnssthreshold: 20
track_check_histogram: false
track_min_parallax: 20
track_max_interval: 0.5
track_max_features: 120
reprojection_error_std: 1.5
optimize_windows_size: 10
optimize_num_iterations: 20
optimize_estimate_extrinsic: true
optimize_estimate_td: true
cam0:
  intrinsic: [787.16, 787.39, 664.40, 519.51]
  distortion: [-0.0917, 0.0813, 0.00017, 0.00016]
  resolution: [1278, 1022]
  q_b_c: [0.497766, 0.502679, 0.501396, 0.498141]
  t_b_c: [0.074, -0.030, 0.128]
  td_b_c: 0.0
