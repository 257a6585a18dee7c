//! The estimator core: factors, the sliding window with marginalization, GNSS outlier handling and the
//! GNSS-aided initialization, driven by the INS-centric `Navigator`. No ROS, OpenCV or file types here.
pub mod factors;
