# EuRoC MAV (V1 sequences): the VI-Sensor's ADIS16448 IMU, set up from mav0/imu0/sensor.yaml.
# Body frame = IMU frame (T_BS is identity; its x axis points up on the MAV).
# GNSS: a position receiver with its antenna at the IMU (the simulated fixes of ../shared/data).

imudatarate: 200
iswithearth: true
antlever: [0.0, 0.0, 0.0]
imu_to_body: [1, 0, 0,  0, 1, 0,  0, 0, 1]

# Noise densities (Kalibr, continuous time). sensor.yaml gives the ADIS16448's static noise,
# gyro 1.6968e-4 rad/s/sqrt(Hz) and accel 2.0e-3 m/s^2/sqrt(Hz); with the rotors running the IMU of
# V1_01 reads 0.01-0.08 rad/s and 0.2-1.1 m/s^2 std per 200 Hz sample even at rest (its first 5 s),
# i.e. 7e-4..6e-3 rad/s/sqrt(Hz) and 0.014..0.08 m/s^2/sqrt(Hz). The white-noise densities below are
# tuned within that measured range by GNSS/INS batch runs, as the paper tunes its IMU noise (IV.A).
# The bias random walks are tuned the same way: sensor.yaml's 1.9393e-5 / 3.0e-3 let the gyro bias sit
# too still and the accelerometer bias wander; 1e-4 / 1e-3 gave the smallest drift in GNSS outages.
imu_noise_kalibr:
  gyroscope_noise_density: 1.0e-3         # rad/s/sqrt(Hz)
  gyroscope_random_walk: 1.0e-4           # rad/s^2/sqrt(Hz)
  accelerometer_noise_density: 2.0e-2     # m/s^2/sqrt(Hz)
  accelerometer_random_walk: 1.0e-3       # m/s^3/sqrt(Hz)
  gyroscope_bias_std: 0.01                # rad/s, prior when nothing better is known
  accelerometer_bias_std: 0.1             # m/s^2 (ADIS16448 turn-on bias is of this order)

gnssthreshold: 5.0
optimize_windows_size: 20
optimize_num_iterations: 10

init:
  # A MAV moves sideways: align INS and GNSS positions instead of trusting a forward axis.
  heading: alignment
  # Spinning rotors shake a hovering MAV well above IC-GVINS's ground-vehicle thresholds.
  zupt_gyro_std: 0.1
  zupt_accel_std: 1.5
  zupt_window: 1.0
  # Seed 002's criterion (1 deg); on this slow take-off it is met after ~29 s without vision. A
  # looser one is met sooner but was seen 14-36 deg off (3-4 deg: ARE 14-36 deg).
  yaw_std_deg: 1.0
  min_distance: 0.5

# cam0 of mav0/cam0/sensor.yaml: T_BS as q_b_c [x y z w] and t_b_c (P_b = R_bc P_c + t_bc).
# Or, in place of this section, the dataset's own files (paths from this config's directory), the
# stereo pair with them:  camera_calibration: [mav0/cam0/sensor.yaml, mav0/cam1/sensor.yaml]
track_max_features: 150
cam0:
  intrinsic: [458.654, 457.296, 367.215, 248.375]
  distortion: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  resolution: [752, 480]
  q_b_c: [-0.00770718, 0.01049932, 0.7017528, 0.71230146]
  t_b_c: [-0.0216401454975, -0.064676986768, 0.00981073058949]
  td_b_c: 0.0
