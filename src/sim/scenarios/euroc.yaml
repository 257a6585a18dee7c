# The EuRoC V1_01 truth track (a MAV in a Vicon room, read from the shared data), its ADIS16448 at
# 200 Hz, and 20 cm / 10 Hz GNSS as the dropout-tolerant GPS fusion paper simulates it.
imu: adis16448
imu_rate_hz: 200
origin: [47.376887, 8.548024, 450.0]
lever_arm: [0.0, 0.0, 0.0]
# The paper simulates its GPS at the body from the truth: that lever arm is known exactly. The camera
# extrinsic keeps its calibration error.
calibration_error: {extrinsic_m: 0.005, extrinsic_deg: 0.1, lever_arm_m: 0.0}
track: {file: euroc_v101/groundtruth.tum, format: poses}
gnss:
  rate_hz: 10
  std_h: 0.2
  std_v: 0.2
  # White, as the paper simulates it from truth (and as ../shared/data's fixes are).
  multipath_share: 0.0
# cam0 of the VI-Sensor (mav0/cam0/sensor.yaml), T_BS as q_b_c / t_b_c.
camera:
  rate_hz: 20
  resolution: [752, 480]
  intrinsic: [458.654, 457.296, 367.215, 248.375]
  distortion: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  q_b_c: [-0.0077, 0.0105, 0.7018, 0.7123]
  t_b_c: [-0.0216, -0.0647, 0.0098]
  textures: euroc_v101/mav0/cam0/data
