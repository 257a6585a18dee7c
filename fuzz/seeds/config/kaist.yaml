# KAIST Complex Urban (urban38 Pankyo, urban39 Pankyo; the paper's Table I) after `icgvins kaist`:
# the bag carries /imu0 (the Xsens MTi-300 rotated into our front-right-down body frame at the IMU),
# /gnss0 (the VRS-RTK receiver as NavSatFix with its reported std) and /cam0 (the left camera of the
# stereo pair, Bayer debayered to mono8). The converter also writes a config.yaml with the sequence's
# own calibration files and its origin; this file is the same set-up from the published calibration:
#   Vehicle2IMU    R = I, T = [-0.07, 0, 1.7]            (vehicle frame forward-left-up)
#   Vehicle2Stereo R = [-0.00680499 -0.0153215 0.99985; -0.999977 0.000334627 -0.00680066;
#                       -0.000230383 -0.999883 -0.0153234], T = [1.64239, 0.247401, 1.58411]
#   VRS antenna    0.07 m ahead of and 0.23 m above the IMU
#   left.yaml      fx 816.90378992770002, fy 811.56803828490001, cx 608.50726281690004,
#                  cy 263.47599764440002 (skew 0.505 px ignored), plumb_bob k1 k2 p1 p2 k3 below.
# Calibrations differ between the dataset's sequence groups: for another sequence use the config.yaml
# the converter writes from that sequence's calibration/ folder.
imudatarate: 100
iswithearth: true
antlever: [0.07, 0.0, -0.23]
imumodel:             # Xsens MTi-300 datasheet
  arw: 0.6            # deg/sqrt(h)   (0.01 deg/s/sqrt(Hz))
  vrw: 0.035          # m/s/sqrt(h)   (60 ug/sqrt(Hz))
  gbstd: 10.0         # deg/h         (in-run bias stability)
  abstd: 15.0         # mGal          (15 ug)
  corrtime: 1.0       # h
gnssthreshold: 20
imu_topic: /imu0
gnss_topic: /gnss0
image_topic: /cam0
track_max_features: 200
track_min_parallax: 20
track_max_interval: 0.5
reprojection_error_std: 1.5
optimize_windows_size: 10
optimize_num_iterations: 20
optimize_estimate_extrinsic: true
optimize_estimate_td: true
cam0:
  intrinsic: [816.90378992770002, 811.56803828490001, 608.50726281690004, 263.47599764440002]
  distortion: [-0.056143027800000002, 0.13952563200000001, -0.0012155906999999999, -0.00097281389999999998, -0.080878168799999997]
  resolution: [1280, 560]
  q_b_c: [0.49452152, 0.49778181, 0.50558459, 0.50204179]
  t_b_c: [1.71239, -0.247401, 0.11589]
  td_b_c: 0.0
