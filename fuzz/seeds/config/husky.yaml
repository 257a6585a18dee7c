# Clearpath Husky of the robot_localization test bag (../shared/data/bags): a consumer-grade IMU on
# /imu/data at 30 Hz and a standalone GPS (about 0.9 m std) on /fix at 2.5 Hz.
imu_topic: /imu/data
gnss_topic: /fix
imudatarate: 30
iswithearth: true
antlever: [0.0, 0.0, 0.0]
# The IMU frame imu_link has +y up (it reads gravity on +y): body FRD = (x_s, z_s, -y_s).
imu_to_body: [1, 0, 0,  0, 0, 1,  0, -1, 0]
# Consumer MEMS: tuned by GNSS/INS runs on this bag, as the paper tunes its IMU noise.
imumodel:
  arw: 2.0        # deg/sqrt(h)
  vrw: 0.5        # m/s/sqrt(h)
  gbstd: 200.0    # deg/h
  abstd: 5000.0   # mGal
  corrtime: 1.0   # h
gnssthreshold: 10.0
optimize_windows_size: 10
init:
  heading: velocity
  zupt_gyro_std: 0.02
  zupt_accel_std: 0.3
