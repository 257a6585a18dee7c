# The EuRoC V1_01 truth track (a MAV in a Vicon room, read from the shared data), its ADIS16448 at
# 200 Hz, and 20 cm / 10 Hz GNSS as the dropout-tolerant GPS fusion paper simulates it.
imu: adis16448
imu_rate_hz: 200
origin: [47.376887, 8.548024, 450.0]
lever_arm: [0.0, 0.0, 0.0]
track: {file: euroc_v101/groundtruth.tum, format: poses}
gnss:
  rate_hz: 10
  std_h: 0.2
  std_v: 0.2
