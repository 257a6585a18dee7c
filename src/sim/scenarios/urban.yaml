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
