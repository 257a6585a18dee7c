//! Camera models, the grey image type, what the front end needs from an image library (`ops`) and
//! the OpenCV adapter that provides it.
pub mod bayer;
pub mod camera;
pub mod compressed;
pub mod helpers;
pub mod image;
pub mod opencv_ops;
pub mod ops;

pub use camera::{Camera, Distortion, Vec2};
pub use image::{GrayImage, ImageError};
pub use opencv_ops::{bare_opencv_frame, decode_compressed, BareTiming, OpenCvOps};
