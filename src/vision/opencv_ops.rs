//! The OpenCV adapter: Shi-Tomasi corners per grid cell (`goodFeaturesToTrack`), pyramidal
//! Lucas-Kanade (`calcOpticalFlowPyrLK` on pyramids built once per frame with their derivatives
//! and reused for the forward and the backward pass), RANSAC on the fundamental matrix, CLAHE and
//! compressed-image decoding. No OpenCV type leaves this file.
use super::helpers;
use super::ops::{CellRequest, ImageOps};
use super::{GrayImage, ImageError, Vec2};
use opencv::core::{self, Mat, Point2f, Rect, Scalar, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgcodecs, imgproc, video};

#[derive(Clone, Debug)]
pub struct OpenCvOps {
    /// LK window (px) and pyramid levels above the base (IC-GVINS: 3 levels).
    pub window: i32,
    pub levels: i32,
    /// Pyramid levels above the base of `track_back`.
    pub back_levels: i32,
    /// Shi-Tomasi quality level relative to the cell's best corner.
    pub quality: f64,
    /// CLAHE before tracking (dark or low-contrast cameras).
    pub clahe: bool,
}

impl Default for OpenCvOps {
    /// IC-GVINS's: a 21 px window, 3 levels (`frontend::FrontendConfig` has the same defaults).
    fn default() -> Self {
        Self { window: 21, levels: 3, back_levels: 3, quality: 0.05, clahe: false }
    }
}

/// The pyramid of a frame; its level 0 (a copy of the image inside a reflected border) is also
/// what corners are detected in, so the image itself is not kept.
pub struct Prepared {
    pyramid: Vector<Mat>,
}

impl Prepared {
    fn base(&self) -> opencv::Result<Mat> {
        self.pyramid.get(0)
    }
}

fn points(v: &[Vec2]) -> Vector<Point2f> {
    v.iter().map(|p| Point2f::new(p.x as f32, p.y as f32)).collect()
}

impl OpenCvOps {
    fn prepare_cv(&self, img: &GrayImage) -> opencv::Result<Prepared> {
        let borrowed = Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data)?;
        if self.clahe {
            let mut c = imgproc::create_clahe(3.0, Size::new(8, 8))?;
            let mut out = Mat::default();
            c.apply(&borrowed, &mut out)?;
            return self.pyramid_of(&out);
        }
        self.pyramid_of(&borrowed)
    }

    fn pyramid_of(&self, image: &impl core::ToInputArray) -> opencv::Result<Prepared> {
        let mut pyramid = Vector::<Mat>::new();
        // Input not reused: level 0 is a bordered copy, so the pyramid outlives the borrowed image.
        // With its derivatives: every frame is the previous image of two passes (its own backward
        // one, the next frame's forward one), which would each compute them again.
        video::build_optical_flow_pyramid(
            image,
            &mut pyramid,
            Size::new(self.window, self.window),
            self.levels,
            true,
            core::BORDER_REFLECT_101,
            core::BORDER_CONSTANT,
            false,
        )?;
        Ok(Prepared { pyramid })
    }

    fn detect_cell(&self, image: &Mat, mask: &Mat, c: &CellRequest, min_distance: f64) -> opencv::Result<Vec<Vec2>> {
        if c.count == 0 || c.w < 8 || c.h < 8 {
            return Ok(Vec::new());
        }
        let rect = Rect::new(c.x as i32, c.y as i32, c.w as i32, c.h as i32);
        let roi = Mat::roi(image, rect)?;
        let mroi = Mat::roi(mask, rect)?;
        let mut corners = Vector::<Point2f>::new();
        imgproc::good_features_to_track(&roi, &mut corners, c.count as i32, self.quality, min_distance, &mroi, 3, false, 0.04)?;
        Ok(corners.iter().map(|p| Vec2::new(p.x as f64 + c.x as f64, p.y as f64 + c.y as f64)).collect())
    }

    fn mask(&self, image: &Mat, occupied: &[Vec2], min_distance: f64) -> opencv::Result<Mat> {
        // Corners closer to the edge than half the LK window cannot be tracked there.
        let m = self.window / 2 + 1;
        let mut mask = Mat::new_rows_cols_with_default(image.rows(), image.cols(), core::CV_8UC1, Scalar::all(0.0))?;
        if image.rows() > 2 * m && image.cols() > 2 * m {
            let mut inner = Mat::roi_mut(&mut mask, Rect::new(m, m, image.cols() - 2 * m, image.rows() - 2 * m))?;
            inner.set_to(&Scalar::all(255.0), &core::no_array())?;
        }
        let r = min_distance.round().max(1.0) as i32;
        for p in occupied {
            imgproc::circle(
                &mut mask,
                core::Point::new(p.x.round() as i32, p.y.round() as i32),
                r,
                Scalar::all(0.0),
                -1,
                imgproc::LINE_8,
                0,
            )?;
        }
        Ok(mask)
    }

    fn track_cv(&self, prev: &Prepared, cur: &Prepared, from: &[Vec2], guess: &[Vec2], levels: i32) -> opencv::Result<Vec<Option<Vec2>>> {
        let prev_pts = points(from);
        let mut next = points(guess);
        let mut status = Vector::<u8>::new();
        let mut err = Vector::<f32>::new();
        let criteria = TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 30, 0.01)?;
        video::calc_optical_flow_pyr_lk(
            &prev.pyramid,
            &cur.pyramid,
            &prev_pts,
            &mut next,
            &mut status,
            &mut err,
            Size::new(self.window, self.window),
            levels,
            criteria,
            video::OPTFLOW_USE_INITIAL_FLOW,
            1e-4,
        )?;
        Ok(next
            .iter()
            .zip(status.iter())
            .map(|(p, s)| (s == 1 && p.x.is_finite() && p.y.is_finite()).then(|| Vec2::new(p.x as f64, p.y as f64)))
            .collect())
    }

    fn fundamental_cv(&self, a: &[Vec2], b: &[Vec2], threshold: f64) -> opencv::Result<Option<Vec<bool>>> {
        if a.len() < 8 {
            return Ok(None);
        }
        let mut mask = Vector::<u8>::new();
        let f = calib3d::find_fundamental_mat(&points(a), &points(b), calib3d::FM_RANSAC, threshold, 0.99, 1000, &mut mask)?;
        if f.empty() || mask.len() != a.len() {
            return Ok(None);
        }
        Ok(Some(mask.iter().map(|m| m != 0).collect()))
    }
}

impl ImageOps for OpenCvOps {
    type Prepared = Prepared;

    fn prepare(&self, img: &GrayImage) -> Result<Prepared, ImageError> {
        self.prepare_cv(img).map_err(|e| ImageError::Corrupt(e.to_string()))
    }

    fn detect(&self, img: &Prepared, cells: &[CellRequest], occupied: &[Vec2], min_distance: f64) -> Vec<Vec<Vec2>> {
        let Ok(image) = img.base() else { return vec![Vec::new(); cells.len()] };
        let Ok(mask) = self.mask(&image, occupied, min_distance) else { return vec![Vec::new(); cells.len()] };
        // The cells split over the caller and the persistent helpers (`helpers`: a thread per
        // frame would leak OpenCV's per-thread state); the same split as one thread per share.
        let workers = helpers::parallelism().min(cells.len().max(1));
        let per = cells.len().div_ceil(workers.max(1)).max(1);
        let (image, mask) = (std::sync::Arc::new(image), std::sync::Arc::new(mask));
        let jobs: Vec<Box<dyn FnOnce() -> Vec<Vec<Vec2>> + Send>> = cells
            .chunks(per)
            .map(|chunk| {
                let (ops, image, mask, chunk) = (self.clone(), image.clone(), mask.clone(), chunk.to_vec());
                Box::new(move || chunk.iter().map(|c| ops.detect_cell(&image, &mask, c, min_distance).unwrap_or_default()).collect())
                    as Box<dyn FnOnce() -> Vec<Vec<Vec2>> + Send>
            })
            .collect();
        let sizes: Vec<usize> = cells.chunks(per).map(|c| c.len()).collect();
        // A share whose job panicked comes back empty: its cells get no corners this frame.
        helpers::run_all(jobs)
            .into_iter()
            .zip(sizes)
            .flat_map(|(found, n)| {
                let mut found = found;
                found.resize(n, Vec::new());
                found
            })
            .collect()
    }

    fn track(&self, prev: &Prepared, cur: &Prepared, from: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>> {
        if from.is_empty() {
            return Vec::new();
        }
        self.track_cv(prev, cur, from, guess, self.levels).unwrap_or_else(|_| vec![None; from.len()])
    }

    fn track_back(&self, prev: &Prepared, cur: &Prepared, from: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>> {
        if from.is_empty() {
            return Vec::new();
        }
        self.track_cv(prev, cur, from, guess, self.back_levels.min(self.levels).max(0)).unwrap_or_else(|_| vec![None; from.len()])
    }

    fn fundamental_inliers(&self, a: &[Vec2], b: &[Vec2], threshold: f64) -> Option<Vec<bool>> {
        self.fundamental_cv(a, b, threshold).ok().flatten()
    }
}

/// What OpenCV alone takes for one frame, the yardstick of the front end's timings (machines of
/// one class differ several-fold in speed, so a front-end time means something only beside this):
/// Shi-Tomasi over the whole previous image (`n` corners, quality 0.01, `min_distance`), then
/// pyramidal LK forward to the current image and back (21x21 window, 3 levels, 30 iterations or
/// 0.01 px, pyramids built inside each call), as a tracker without an INS prior would.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct BareTiming {
    pub detect_ms: f64,
    pub lk_ms: f64,
    pub corners: usize,
}

pub fn bare_opencv_frame(prev: &GrayImage, cur: &GrayImage, n: usize, min_distance: f64) -> Result<BareTiming, ImageError> {
    let e = |e: opencv::Error| ImageError::Corrupt(e.to_string());
    let a = Mat::new_rows_cols_with_data(prev.height as i32, prev.width as i32, &prev.data).map_err(e)?;
    let b = Mat::new_rows_cols_with_data(cur.height as i32, cur.width as i32, &cur.data).map_err(e)?;
    let t0 = std::time::Instant::now();
    let mut corners = Vector::<Point2f>::new();
    imgproc::good_features_to_track(&a, &mut corners, n as i32, 0.01, min_distance, &core::no_array(), 3, false, 0.04).map_err(e)?;
    let t1 = std::time::Instant::now();
    let criteria = TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 30, 0.01).map_err(e)?;
    let (mut fwd, mut back) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
    let (mut status, mut err) = (Vector::<u8>::new(), Vector::<f32>::new());
    let window = Size::new(21, 21);
    video::calc_optical_flow_pyr_lk(&a, &b, &corners, &mut fwd, &mut status, &mut err, window, 3, criteria, 0, 1e-4).map_err(e)?;
    video::calc_optical_flow_pyr_lk(&b, &a, &fwd, &mut back, &mut status, &mut err, window, 3, criteria, 0, 1e-4).map_err(e)?;
    let t2 = std::time::Instant::now();
    Ok(BareTiming { detect_ms: (t1 - t0).as_secs_f64() * 1e3, lk_ms: (t2 - t1).as_secs_f64() * 1e3, corners: corners.len() })
}

/// Decodes a `sensor_msgs/CompressedImage` payload (JPEG, PNG) to grey.
pub fn decode_compressed(data: &[u8]) -> Result<GrayImage, ImageError> {
    if data.is_empty() {
        return Err(ImageError::Empty);
    }
    // OpenCV allocates what the header claims (up to 2^30 pixels) before it finds the data short, and
    // tries every codec it has (JPEG 2000, TIFF, ...): only PNG and JPEG, as ROS's compressed image
    // transport sends, within a camera's size, reach it.
    let (w, h) = super::compressed::dimensions(data)?;
    if w == 0 || h == 0 || w.saturating_mul(h) > super::compressed::MAX_PIXELS {
        return Err(ImageError::Corrupt(format!("a {w}x{h} image (at most {} pixels)", super::compressed::MAX_PIXELS)));
    }
    let buf = Vector::<u8>::from_slice(data);
    let m = imgcodecs::imdecode(&buf, imgcodecs::IMREAD_GRAYSCALE).map_err(|e| ImageError::Corrupt(e.to_string()))?;
    if m.empty() {
        return Err(ImageError::Corrupt("not a decodable JPEG/PNG".into()));
    }
    let (w, h) = (m.cols() as usize, m.rows() as usize);
    let bytes = m.data_bytes().map_err(|e| ImageError::Corrupt(e.to_string()))?;
    GrayImage::new(w, h, bytes.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG whose header claims 30000 x 30000 pixels is refused from its header: OpenCV would take
    /// 900 MB for it before finding the data missing.
    #[test]
    fn a_compressed_image_claiming_a_huge_size_is_refused_before_decoding() {
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
        png.extend_from_slice(&30_000u32.to_be_bytes());
        png.extend_from_slice(&30_000u32.to_be_bytes());
        png.extend_from_slice(&[8, 0, 0, 0, 0, 0, 0, 0, 0]);
        match decode_compressed(&png) {
            Err(ImageError::Corrupt(m)) => assert!(m.contains("30000x30000"), "{m}"),
            other => panic!("{other:?}"),
        }
        // A JPEG 2000 stream OpenCV would try to decode is not a camera transport.
        assert!(matches!(decode_compressed(b"\0\0\0\x0cjP  \r\n\x87\n\0\0\0\x14ftypjp2 "), Err(ImageError::Unsupported(_))));
    }

    /// The yardstick finds the corners asked for in a textured frame and tracks them both ways.
    #[test]
    fn the_bare_opencv_yardstick_detects_and_tracks_a_textured_frame() {
        let (w, h) = (320usize, 240usize);
        // Blobs on a grid: each a corner for Shi-Tomasi, and a 2 px shift between the frames.
        let frame = |dx: usize| {
            let mut px = vec![40u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    let (gx, gy) = ((x + w - dx) % w / 20, y / 20);
                    if (gx + gy) % 2 == 0 && (x + w - dx) % 20 < 12 && y % 20 < 12 {
                        px[y * w + x] = 200;
                    }
                }
            }
            GrayImage::new(w, h, px).expect("a valid image")
        };
        let b = bare_opencv_frame(&frame(0), &frame(2), 50, 10.0).expect("OpenCV runs");
        assert_eq!(b.corners, 50, "{b:?}");
        assert!(b.detect_ms > 0.0 && b.lk_ms > 0.0, "{b:?}");
    }
}

#[cfg(test)]
mod back_check_tests {
    use super::*;

    /// A smooth, aperiodic texture (a sum of blobs at pseudo-random places) shifted by (dx, dy).
    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> GrayImage {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            // xorshift64: a fixed, evenly spread sequence.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let blobs: Vec<(f64, f64, f64, f64)> =
            (0..600).map(|_| (uniform() * w as f64, uniform() * h as f64, 2.0 + 4.0 * uniform(), 2.0 * uniform() - 1.0)).collect();
        let mut px = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let (xf, yf) = (x as f64 - dx, y as f64 - dy);
                let v: f64 = blobs
                    .iter()
                    .filter(|b| (b.0 - xf).abs() < 4.0 * b.2 && (b.1 - yf).abs() < 4.0 * b.2)
                    .map(|b| b.3 * (-((b.0 - xf).powi(2) + (b.1 - yf).powi(2)) / (2.0 * b.2 * b.2)).exp())
                    .sum();
                px[y * w + x] = (128.0 + 90.0 * v).clamp(0.0, 255.0) as u8;
            }
        }
        GrayImage::new(w, h, px).expect("a valid image")
    }

    /// The backward check on the image alone (`back_levels: 0`) brings a right track back to its
    /// start and sends a wrong one away: the coarse levels are not what rejects it.
    #[test]
    fn the_backward_check_at_the_base_level_tells_right_from_wrong_tracks() {
        let (w, h) = (320usize, 240usize);
        let (sx, sy) = (3.3, -2.1);
        let ops = OpenCvOps { back_levels: 0, ..OpenCvOps::default() };
        let (a, b) = (ops.prepare(&texture(w, h, 0.0, 0.0)).expect("prepared"), ops.prepare(&texture(w, h, sx, sy)).expect("prepared"));
        let starts: Vec<Vec2> = (0..20).map(|i| Vec2::new(60.0 + 40.0 * (i % 5) as f64, 60.0 + 30.0 * (i / 5) as f64)).collect();
        let fwd = ops.track(&a, &b, &starts, &starts);
        for (s, f) in starts.iter().zip(&fwd) {
            let Some(f) = *f else { panic!("{s} not tracked: {fwd:?}") };
            assert!((f - s - Vec2::new(sx, sy)).norm() < 0.1, "{s} -> {f}");
        }
        let right: Vec<Vec2> = fwd.iter().flatten().copied().collect();
        let back = ops.track_back(&b, &a, &right, &starts);
        for (s, r) in starts.iter().zip(&back) {
            assert!(r.map(|r| (r - s).norm() < 0.1).unwrap_or(false), "{s} came back at {r:?}");
        }
        let mut rejected = 0;
        let mut n = 0;
        for off in [Vec2::new(6.0, 0.0), Vec2::new(0.0, -9.0), Vec2::new(15.0, 12.0), Vec2::new(-30.0, 20.0)] {
            let wrong: Vec<Vec2> = right.iter().map(|p| p + off).collect();
            let back = ops.track_back(&b, &a, &wrong, &starts);
            for (s, r) in starts.iter().zip(&back) {
                n += 1;
                rejected += usize::from(r.map(|r| (r - s).norm() >= 0.5).unwrap_or(true));
            }
        }
        assert_eq!(rejected, n, "wrong tracks accepted: {} of {n}", n - rejected);
        // The levels are the check's own: started 25 px from a right track's start, the forward
        // pass's four levels bring every one home, the base level alone 7 of 20 (measured).
        let far: Vec<Vec2> = starts.iter().map(|p| p + Vec2::new(25.0, 0.0)).collect();
        let home = |ops: &OpenCvOps| {
            let back = ops.track_back(&b, &a, &right, &far);
            starts.iter().zip(&back).filter(|(s, r)| r.map(|r| (r - *s).norm() < 0.5).unwrap_or(false)).count()
        };
        let (deep, base) = (home(&OpenCvOps { back_levels: 3, ..OpenCvOps::default() }), home(&ops));
        assert!(deep == starts.len() && base <= starts.len() / 2, "four levels {deep}, the base level {base} of {}", starts.len());
    }
}
