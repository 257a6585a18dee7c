//! IMU data, its error model, INS mechanization (eq. 1) and preintegration (eq. 4).
pub mod error_model;
pub mod ins;
pub mod preintegration;
pub mod sample;
pub mod sanitize;
pub mod strapdown;

pub use error_model::ImuErrorModel;
pub use ins::{Ins, NavState};
pub use preintegration::Preintegration;
pub use sample::ImuSample;
