//! Text formats at the edge of the system: EuRoC ASL, i2Nav (KF-GINS) IMU and GNSS files, TUM
//! trajectories and the IC-GVINS nav output. Readers skip and count malformed lines.
pub mod bag;
pub mod covariance;
pub mod error;
pub mod euroc;
pub mod i2nav;
pub mod imu_err;
pub mod kaist;
pub mod nav;
pub mod navsatfix;
pub mod png_image;
pub mod ros_convert;
pub mod ros_msgs;
pub mod text;
pub mod trajectory;
pub mod tum;

pub use error::IoError;
pub use trajectory::read_trajectory;
