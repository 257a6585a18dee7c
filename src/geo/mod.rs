//! The Earth model: WGS84, geodetic/ECEF/local-NED conversions, normal gravity and the Earth rate.
pub mod gravity;
pub mod local_frame;
pub mod utm;
pub mod wgs84;

pub use gravity::normal_gravity;
pub use local_frame::LocalFrame;
pub use wgs84::Geodetic;
