//! Camera models, the grey image type and the OpenCV adapter.
pub mod bayer;
pub mod camera;
pub mod image;
pub mod opencv_ops;

pub use camera::{Camera, Distortion, Vec2};
pub use image::{GrayImage, ImageError};
pub use opencv_ops::{decode_compressed, OpenCvOps};
