//! Left-to-right matching of a stereo pair (issue 20): each cam0 feature tracked into cam1 by KLT
//! (as VINS-Fusion and OpenVINS do), kept when the backward track returns to it and it lies on its
//! epipolar line from the calibration, with its depth in cam0 from the baseline at first sight.
use crate::geometry::{skew, Extrinsic, Mat3, Vec3};
use crate::vision::ops::ImageOps;
use crate::vision::{Camera, Vec2};

/// The pair's calibration: both cameras and cam0 in cam1 (`x_c1 = r_10 x_c0 + t_10`).
#[derive(Clone, Debug)]
pub struct StereoRig {
    pub cam0: Camera,
    pub cam1: Camera,
    pub r_10: Mat3,
    pub t_10: Vec3,
}

/// One cam0 feature found in cam1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StereoMatch {
    /// Index into the cam0 points given.
    pub index: usize,
    pub px1: Vec2,
    /// Distance (cam1 px) of the match from the epipolar line of its cam0 point.
    pub epipolar_px: f64,
    /// Depth along cam0's z (m), None when the rays do not meet in front of both cameras.
    pub depth0: Option<f64>,
}

/// Where the cam0 points of one pair went (the front end's statistics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StereoCounts {
    pub points: usize,
    /// KLT found no match (out of cam1's view, or lost).
    pub not_tracked: usize,
    /// The backward track did not return within `fb_px`.
    pub backward_failed: usize,
    /// Off the epipolar line (or a pixel that does not undistort).
    pub off_epipolar: usize,
    pub matched: usize,
}

/// Thresholds of the matching.
#[derive(Clone, Copy, Debug)]
pub struct StereoOptions {
    /// Forward-backward error (px) beyond which a track is rejected.
    pub fb_px: f64,
    /// Epipolar distance (px) beyond which a match is rejected.
    pub epipolar_px: f64,
    /// Depth (m) the cam1 search starts at: the disparity a point there has.
    pub guess_depth_m: f64,
}

impl Default for StereoOptions {
    /// The front end's 0.5 px forward-backward threshold; 1 px from the line (the calibration's
    /// own error is a fraction of it); the search from 5 m.
    fn default() -> Self {
        Self { fb_px: 0.5, epipolar_px: 1.0, guess_depth_m: 5.0 }
    }
}

impl StereoRig {
    /// From both cameras' body extrinsics (`P_b = R_bc P_c + t_bc`).
    pub fn new(cam0: Camera, ex0: &Extrinsic, cam1: Camera, ex1: &Extrinsic) -> Self {
        let (r_10, t_10) = ex0.in_camera(ex1);
        Self { cam0, cam1, r_10, t_10 }
    }

    pub fn baseline_m(&self) -> f64 {
        self.t_10.norm()
    }

    /// Distance (cam1 px) of `px1` from the epipolar line of `px0`, and the depth of the point in
    /// cam0 from the two rays (least squares `d0 R x0 + t = d1 x1`); None where a pixel does not
    /// undistort.
    pub fn check(&self, px0: &Vec2, px1: &Vec2) -> Option<(f64, Option<f64>)> {
        let x0 = normalized(&self.cam0, px0)?;
        let x1 = normalized(&self.cam1, px1)?;
        let e = skew(&self.t_10) * self.r_10;
        let line = e * x0;
        let dist = x1.dot(&line).abs() / line.xy().norm().max(1e-12) * self.cam1.fx;
        let a = nalgebra::Matrix3x2::from_columns(&[self.r_10 * x0, -x1]);
        let d = (a.transpose() * a).try_inverse().map(|m| m * a.transpose() * (-self.t_10));
        let depth = d.filter(|d| d[0] > 0.0 && d[1] > 0.0 && d.iter().all(|v| v.is_finite())).map(|d| d[0]);
        Some((dist, depth))
    }

    /// Where a cam0 pixel at `depth` lands in cam1 (the search's start).
    fn guess(&self, px0: &Vec2, depth: f64) -> Option<Vec2> {
        let x0 = normalized(&self.cam0, px0)?;
        self.cam1.project(&(self.r_10 * (x0 * depth) + self.t_10))
    }
}

fn normalized(cam: &Camera, px: &Vec2) -> Option<Vec3> {
    let xd = Vec2::new((px.x - cam.cx) / cam.fx, (px.y - cam.cy) / cam.fy);
    cam.undistort(&xd).map(|x| Vec3::new(x.x, x.y, 1.0))
}

/// Matches the cam0 points `pts0` (in `img0`) into `img1`: KLT from their disparity at
/// `guess_depth_m`, the backward track within `fb_px`, the epipolar distance within `epipolar_px`.
pub fn match_pair<O: ImageOps>(
    ops: &O,
    img0: &O::Prepared,
    img1: &O::Prepared,
    pts0: &[Vec2],
    rig: &StereoRig,
    opts: &StereoOptions,
) -> (Vec<StereoMatch>, StereoCounts) {
    match_pair_guided(ops, img0, img1, pts0, &vec![opts.guess_depth_m; pts0.len()], rig, opts)
}

/// `match_pair` with each point's KLT started from the disparity of its own depth guess (the map's
/// depth where it knows one: a wide bar's disparities span more than LK's reach from one guess).
pub fn match_pair_guided<O: ImageOps>(
    ops: &O,
    img0: &O::Prepared,
    img1: &O::Prepared,
    pts0: &[Vec2],
    depths: &[f64],
    rig: &StereoRig,
    opts: &StereoOptions,
) -> (Vec<StereoMatch>, StereoCounts) {
    let guess: Vec<Vec2> =
        pts0.iter().enumerate().map(|(i, p)| rig.guess(p, depths.get(i).copied().unwrap_or(opts.guess_depth_m)).unwrap_or(*p)).collect();
    let fwd = ops.track(img0, img1, pts0, &guess);
    let (idx, found): (Vec<usize>, Vec<Vec2>) = fwd.iter().enumerate().filter_map(|(i, p)| p.map(|p| (i, p))).unzip();
    let starts: Vec<Vec2> = idx.iter().map(|&i| pts0[i]).collect();
    // Back on the check's own levels (`frontend.fb_levels`), as the tracks between frames are.
    let back = ops.track_back(img1, img0, &found, &starts);
    let mut counts = StereoCounts { points: pts0.len(), not_tracked: pts0.len() - found.len(), ..Default::default() };
    let mut out = Vec::new();
    for ((&i, px1), b) in idx.iter().zip(&found).zip(&back) {
        if !b.map(|b| (b - pts0[i]).norm() <= opts.fb_px).unwrap_or(false) {
            counts.backward_failed += 1;
            continue;
        }
        match rig.check(&pts0[i], px1) {
            Some((epipolar_px, depth0)) if epipolar_px <= opts.epipolar_px => {
                out.push(StereoMatch { index: i, px1: *px1, epipolar_px, depth0 })
            }
            _ => counts.off_epipolar += 1,
        }
    }
    counts.matched = out.len();
    (out, counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Quat;
    use crate::vision::ops::CellRequest;
    use std::cell::Cell;

    /// Tracks every point to its guess, and counts the passes that come through `track_back`.
    #[derive(Default)]
    struct ToGuess {
        back_calls: Cell<usize>,
        plain_calls: Cell<usize>,
    }

    impl ImageOps for ToGuess {
        type Prepared = ();
        fn prepare(&self, _: &crate::vision::GrayImage) -> Result<(), crate::vision::ImageError> {
            Ok(())
        }
        fn detect(&self, _: &(), cells: &[CellRequest], _: &[Vec2], _: f64) -> Vec<Vec<Vec2>> {
            vec![Vec::new(); cells.len()]
        }
        fn track(&self, _: &(), _: &(), _: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>> {
            self.plain_calls.set(self.plain_calls.get() + 1);
            guess.iter().map(|g| Some(*g)).collect()
        }
        fn track_back(&self, _: &(), _: &(), _: &[Vec2], guess: &[Vec2]) -> Vec<Option<Vec2>> {
            self.back_calls.set(self.back_calls.get() + 1);
            guess.iter().map(|g| Some(*g)).collect()
        }
        fn fundamental_inliers(&self, _: &[Vec2], _: &[Vec2], _: f64) -> Option<Vec<bool>> {
            None
        }
    }

    /// The left-to-right match checks back with `track_back` (the check's levels), forward with
    /// `track`; points whose cam1 guess is their true match all pass both checks.
    #[test]
    fn the_stereo_backward_check_is_a_track_back() {
        let r = rig();
        let pts: Vec<Vec3> = vec![Vec3::new(0.3, -0.2, 2.0), Vec3::new(-1.0, 0.5, 6.0), Vec3::new(0.1, 0.1, 15.0)];
        let px0: Vec<Vec2> = pts.iter().map(|p| r.cam0.project(p).unwrap()).collect();
        let depths: Vec<f64> = pts.iter().map(|p| p.z).collect();
        let ops = ToGuess::default();
        let (matches, counts) = match_pair_guided(&ops, &(), &(), &px0, &depths, &r, &StereoOptions::default());
        assert_eq!((ops.plain_calls.get(), ops.back_calls.get()), (1, 1));
        assert_eq!((counts.matched, counts.backward_failed, counts.off_epipolar), (3, 0, 0), "{counts:?}");
        for (m, p) in matches.iter().zip(&pts) {
            assert!((m.depth0.unwrap() - p.z).abs() < 1e-3 * p.z, "{:?} vs {}", m.depth0, p.z);
        }
    }

    fn rig() -> StereoRig {
        let cam = |cx: f64| Camera::pinhole_radtan([752, 480], &[458.0, 457.0, cx, 250.0], &[-0.28, 0.07, 0.0002, 0.00002]).unwrap();
        let ex0 = Extrinsic { q_bc: Quat::from_axis_angle(&Vec3::z_axis(), 1.5), t_bc: Vec3::new(-0.02, -0.065, 0.01) };
        let ex1 = Extrinsic {
            q_bc: Quat::from_axis_angle(&Vec3::z_axis(), 1.5) * Quat::from_axis_angle(&Vec3::y_axis(), 0.01),
            t_bc: Vec3::new(-0.02, 0.045, 0.008),
        };
        StereoRig::new(cam(367.0), &ex0, cam(380.0), &ex1)
    }

    /// A point seen by both cameras lies on its epipolar line and gets its depth back; a pixel a
    /// few px off the line is measured that far off it.
    #[test]
    fn the_epipolar_distance_and_the_depth_come_from_the_calibration() {
        let r = rig();
        assert!((r.baseline_m() - 0.11).abs() < 0.002, "{}", r.baseline_m());
        for p0 in [Vec3::new(0.3, -0.2, 2.0), Vec3::new(-1.0, 0.5, 6.0), Vec3::new(0.1, 0.1, 15.0)] {
            let (px0, px1) = (r.cam0.project(&p0).unwrap(), r.cam1.project(&(r.r_10 * p0 + r.t_10)).unwrap());
            let (dist, depth) = r.check(&px0, &px1).unwrap();
            assert!(dist < 1e-6, "{dist}");
            assert!((depth.unwrap() - p0.z).abs() < 1e-6 * p0.z, "{depth:?} vs {}", p0.z);
            // Along the line's normal in the image (the baseline is along x: the line runs along x).
            let (off, _) = r.check(&px0, &(px1 + Vec2::new(0.0, 3.0))).unwrap();
            assert!((off - 3.0).abs() < 0.3, "{off}");
        }
    }
}
