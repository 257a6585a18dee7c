# i2Nav building-like: an ADIS16465 wheeled robot at 1.5 m/s on a campus, speed bumps and potholes,
# a GNSS-denied corridor (40 s) and degraded GNSS near buildings. 1 Hz RTK.
imu: adis16465
imu_rate_hz: 200
origin: [30.5287, 114.3557, 25.0]
heading_deg: 60
lever_arm: [-0.073, 0.302, 0.087]
duration: 300
gnss:
  rate_hz: 1
  outlier_rate: 0.1
  zones:
    - {time: [100, 140], kind: outage}
    - {time: [200, 230], kind: degraded}
segments:
  - stop: 10
  - speed: {to: 1.5, time: 3}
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
