# `robot` under the conditions the C++ IC-GVINS was seen to diverge in: a 13 mg accelerometer
# turn-on bias on x (0.75 deg of tilt after levelling, beyond its 0.5 deg tilt prior), a slow start
# (30 s to walking speed: little parallax, no vibration to end the zero-velocity state, GNSS speed
# above 0.5 m/s only after 10 s of motion) and GNSS fixes on the receiver's own phase, 0.37 s after the
# camera's frames, so that no fix falls on a keyframe. Otherwise the `robot` scenario.
# ADIS16465 figures of the `adis16465` profile, with the turn-on bias given.
imu: {arw: 0.1, vrw: 0.1, gb_std: 25.0, ab_std: 200.0, corr_time_h: 1.0, gb_turn_on: 100.0, ab_turn_on: 2000.0, scale_ppm: 500.0, accel_turn_on_mg: [13.0, 1.5, -2.5]}
imu_rate_hz: 200
origin: [30.5287, 114.3557, 25.0]
heading_deg: 60
lever_arm: [-0.073, 0.302, 0.087]
duration: 300
gnss:
  rate_hz: 1
  phase_s: 0.37
  outlier_rate: 0.1
  zones:
    - {time: [100, 140], kind: outage}
    - {time: [200, 230], kind: degraded}
# The i2Nav robot's Mako-G131 (IC-GVINS's gvins.yaml): 1280x1024 at 20 Hz looking forward.
camera:
  rate_hz: 20
  resolution: [1280, 1024]
  intrinsic: [787.16, 787.39, 640.0, 512.0]
  distortion: [-0.0917, 0.0813, 0.00018, 0.00017]
  q_b_c: [0.5, 0.5, 0.5, 0.5]
  t_b_c: [0.074, -0.030, 0.128]
  td_b_c: 0.005
  textures: euroc_v101/mav0/cam0/data
  max_features: 120
world:
  imu_height: 0.5
  facade_offset: [5.0, 14.0]
  facade_height: [3.0, 18.0]
  poles: 8
  movers: 3
  mover_speed: 2.0
segments:
  - stop: 10
  - speed: {to: 1.5, time: 30}
  - straight: 40
  - bumps: {count: 3, height: 0.05, spacing: 4}
  - turn: {angle: 90, radius: 5}
  - straight: 60
  - bumps: {count: 2, height: -0.04, spacing: 3}
  - turn: {angle: -60, radius: 8}
  - straight: 50
  - turn: {angle: -120, radius: 6}
  - straight: 40
  - speed: {to: 0, time: 2}
  - stop: 5
  - speed: {to: 1.5, time: 3}
