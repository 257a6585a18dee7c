//! The front end's image type: 8-bit grey, row-major, no padding. Adapters convert ROS encodings to it
//! here (raw `sensor_msgs/Image`) and in `opencv_ops` (compressed); an unusable image is an error the
//! caller counts and skips, never a panic.
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct GrayImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<u8>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ImageError {
    Empty,
    WrongSize {
        got: (usize, usize),
        expected: (usize, usize),
    },
    /// Nearly uniform (lens cap, dark tunnel, over-exposed): nothing can be tracked.
    Blank {
        mean: f64,
        std: f64,
    },
    Unsupported(String),
    Corrupt(String),
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImageError::Empty => write!(f, "empty image"),
            ImageError::WrongSize { got, expected } => {
                write!(f, "image is {}x{}, the camera is {}x{}", got.0, got.1, expected.0, expected.1)
            }
            ImageError::Blank { mean, std } => write!(f, "image is blank (mean {mean:.1}, std {std:.2} grey levels)"),
            ImageError::Unsupported(e) => {
                write!(f, "unsupported image encoding `{e}` (mono8, mono16, bgr8, rgb8, bgra8, rgba8, bayer_*8 and JPEG/PNG are)")
            }
            ImageError::Corrupt(e) => write!(f, "corrupt image: {e}"),
        }
    }
}

/// Below this grey-level std an image has no texture to track.
const BLANK_STD: f64 = 2.0;

impl GrayImage {
    pub fn new(width: usize, height: usize, data: Vec<u8>) -> Result<Self, ImageError> {
        if width == 0 || height == 0 || data.is_empty() {
            return Err(ImageError::Empty);
        }
        if width.checked_mul(height) != Some(data.len()) {
            return Err(ImageError::Corrupt(format!("{} bytes for {width}x{height}", data.len())));
        }
        Ok(Self { width, height, data })
    }

    /// From a raw `sensor_msgs/Image` payload: `step` bytes per row, colour converted to grey with the
    /// ITU-R 601 weights OpenCV uses.
    pub fn from_raw(width: usize, height: usize, step: usize, encoding: &str, big_endian: bool, data: &[u8]) -> Result<Self, ImageError> {
        if width == 0 || height == 0 || data.is_empty() {
            return Err(ImageError::Empty);
        }
        let bpp = match encoding {
            "mono8" | "8UC1" => 1,
            "mono16" | "16UC1" => 2,
            "bgr8" | "rgb8" | "8UC3" => 3,
            "bgra8" | "rgba8" | "8UC4" => 4,
            "bayer_bggr8" | "bayer_rggb8" | "bayer_gbrg8" | "bayer_grbg8" => 1,
            other => return Err(ImageError::Unsupported(other.to_string())),
        };
        // Sizes come from the message: checked, so a corrupt header is an error, not an overflow.
        let row = width.checked_mul(bpp);
        let need = step.checked_mul(height - 1).zip(row).and_then(|(a, r)| a.checked_add(r));
        match (row, need) {
            (Some(r), Some(n)) if step >= r && data.len() >= n => {}
            _ => return Err(ImageError::Corrupt(format!("{} bytes with step {step} for {width}x{height} {encoding}", data.len()))),
        }
        if encoding.starts_with("bayer_") {
            return Self::new(width, height, super::bayer::bayer_to_gray(width, height, step, data));
        }
        let mut out = Vec::with_capacity(width * height);
        for row in 0..height {
            let r = &data[row * step..row * step + width * bpp];
            match (encoding, bpp) {
                (_, 1) => out.extend_from_slice(r),
                (_, 2) => out.extend(r.chunks_exact(2).map(|c| if big_endian { c[0] } else { c[1] })),
                ("rgb8" | "rgba8", _) => out.extend(r.chunks_exact(bpp).map(|c| grey(c[2], c[1], c[0]))),
                _ => out.extend(r.chunks_exact(bpp).map(|c| grey(c[0], c[1], c[2]))),
            }
        }
        Self::new(width, height, out)
    }

    /// Checks an image against the camera's size and for content.
    pub fn check_usable(&self, expected: (usize, usize)) -> Result<(), ImageError> {
        if (self.width, self.height) != expected {
            return Err(ImageError::WrongSize { got: (self.width, self.height), expected });
        }
        // Subsampled statistics: a blank frame is blank everywhere.
        let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
        for &v in self.data.iter().step_by(97) {
            let v = v as f64;
            s += v;
            s2 += v * v;
            n += 1.0;
        }
        let mean = s / n;
        let std = (s2 / n - mean * mean).max(0.0).sqrt();
        if std < BLANK_STD {
            return Err(ImageError::Blank { mean, std });
        }
        Ok(())
    }
}

fn grey(b: u8, g: u8, r: u8) -> u8 {
    (0.114 * b as f64 + 0.587 * g as f64 + 0.299 * r as f64).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings_convert_and_bad_images_are_errors() {
        let bgr = [10u8, 20, 30, 0, 0, 0, 255, 255, 255];
        let g = GrayImage::from_raw(3, 1, 9, "bgr8", false, &bgr).unwrap();
        assert_eq!(g.data, vec![grey(10, 20, 30), 0, 255]);
        let rgb = [30u8, 20, 10];
        assert_eq!(GrayImage::from_raw(1, 1, 3, "rgb8", false, &rgb).unwrap().data, vec![grey(10, 20, 30)]);
        // Padded rows are cut to the width.
        let padded = [1u8, 2, 99, 3, 4, 99];
        assert_eq!(GrayImage::from_raw(2, 2, 3, "mono8", false, &padded).unwrap().data, vec![1, 2, 3, 4]);
        assert_eq!(GrayImage::from_raw(0, 0, 0, "mono8", false, &[]), Err(ImageError::Empty));
        assert!(matches!(GrayImage::from_raw(2, 2, 2, "yuv422", false, &[0; 8]), Err(ImageError::Unsupported(_))));
        assert!(matches!(GrayImage::from_raw(4, 4, 4, "mono8", false, &[0; 10]), Err(ImageError::Corrupt(_))));
        // A header claiming an absurd size is an error, not an overflow.
        assert!(matches!(GrayImage::from_raw(usize::MAX / 2, 3, usize::MAX / 2, "bgr8", false, &[0; 10]), Err(ImageError::Corrupt(_))));
        let black = GrayImage::new(64, 64, vec![0; 4096]).unwrap();
        assert!(matches!(black.check_usable((64, 64)), Err(ImageError::Blank { .. })));
        assert!(matches!(black.check_usable((32, 64)), Err(ImageError::WrongSize { .. })));
    }
}
