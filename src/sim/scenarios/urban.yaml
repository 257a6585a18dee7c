# KAIST urban38-like: an MTi-300 car at up to 15 m/s through city blocks, traffic-light stops, GNSS
# degraded between tall buildings (float solutions and multipath outliers). 1 Hz RTK.
imu: mti300
imu_rate_hz: 100
origin: [37.5665, 126.9780, 40.0]
heading_deg: 20
lever_arm: [-0.3, 0.0, -1.6]
duration: 300
gnss:
  rate_hz: 1
  outlier_rate: 0.15
  zones:
    - {time: [70, 95], kind: degraded}
    - {time: [180, 200], kind: degraded}
    - {time: [240, 250], kind: outage}
# KAIST's left camera (1280x560 at 10 Hz) looking forward.
camera:
  rate_hz: 10
  resolution: [1280, 560]
  intrinsic: [816.9, 811.6, 640.0, 280.0]
  distortion: [-0.056, 0.114, -0.0012, 0.0005]
  q_b_c: [0.5, 0.5, 0.5, 0.5]
  t_b_c: [1.6, 0.3, -0.3]
  td_b_c: 0.0
  textures: euroc_v101/mav0/cam0/data
  max_features: 200
world:
  imu_height: 1.6
  facade_offset: [9.0, 20.0]
  facade_height: [8.0, 40.0]
  poles: 10
  movers: 8
  mover_speed: 10.0
segments:
  - stop: 8
  - speed: {to: 12, time: 6}
  - straight: 250
  - speed: {to: 0, time: 5}
  - stop: 15
  - speed: {to: 15, time: 8}
  - straight: 300
  - turn: {angle: 90, radius: 25}
  - straight: 200
  - slope: {grade: 4, length: 150}
  - speed: {to: 8, time: 3}
  - turn: {angle: -90, radius: 15}
  - speed: {to: 14, time: 5}
  - straight: 400
  - speed: {to: 0, time: 6}
  - stop: 20
