//! What the front end needs from an image library: corner detection, pyramidal Lucas-Kanade and a
//! RANSAC fundamental-matrix test. `vision::opencv_ops` implements it with OpenCV; the front-end logic
//! sees only this trait, pixels as `Vec2` and `GrayImage`.
use super::{GrayImage, ImageError, Vec2};

/// A rectangle of the image in which up to `count` corners are wanted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellRequest {
    pub x: usize,
    pub y: usize,
    pub w: usize,
    pub h: usize,
    pub count: usize,
}

pub trait ImageOps {
    /// An image ready for tracking (its pyramid), kept from one frame to the next.
    type Prepared;
    fn prepare(&self, img: &GrayImage) -> Result<Self::Prepared, ImageError>;
    /// Corners per cell, strongest first, each at least `min_distance` from `occupied` and from each
    /// other; the cells are processed in parallel.
    fn detect(&self, img: &Self::Prepared, cells: &[CellRequest], occupied: &[Vec2], min_distance: f64) -> Vec<Vec<Vec2>>;
    /// Tracks `from` (in `prev`) into `cur`, starting at `guess`; None where tracking failed.
    fn track(&self, prev: &Self::Prepared, cur: &Self::Prepared, from: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>>;
    /// `track` for a check of a track back to where it came from (`guess`: that point), where a
    /// right track ends near its start: the adapter may search a narrower neighbourhood.
    fn track_back(&self, prev: &Self::Prepared, cur: &Self::Prepared, from: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>> {
        self.track(prev, cur, from, guess)
    }
    /// Inliers of a fundamental matrix fitted by RANSAC (`threshold` in pixels); None with too few
    /// points to fit one.
    fn fundamental_inliers(&self, a: &[Vec2], b: &[Vec2], threshold: f64) -> Option<Vec<bool>>;
}
