//! The INS-aided visual front end (seed III.C): each image, with the INS prior pose at its time, is
//! tracked from the previous one by pyramidal LK started at the flow the INS predicts (the landmark
//! projected where its depth is known, the ray rotated otherwise), checked backwards and by RANSAC;
//! then a keyframe decision, triangulation from the INS poses at keyframes, and new corners in the grid
//! cells that lack them. With a stereo pair (`with_stereo`), the features of every keyframe and
//! observation frame are matched into cam1 (`stereo::match_pair`, each from the disparity of its
//! known depth): cam1's coordinates go with the observation, and a feature whose first keyframe gave
//! it a stereo depth inside `min_depth`..`max_depth` becomes a landmark at the next keyframe without
//! waiting for parallax.
use super::config::FrontendOptions;
use super::grid::{select, Grid};
use super::keyframe::{parallax_px, rotate_uv, KeyframePolicy};
use super::stereo::{match_pair_guided, StereoOptions, StereoRig};
use super::triangulation::{triangulate, Triangulated};
use crate::geometry::{CameraPose, Extrinsic};
use crate::geometry::{Quat, Vec3};
use crate::measurements::{FrameKind, NewLandmark, Observation};
use crate::vision::ops::ImageOps;
use crate::vision::{Camera, GrayImage, ImageError, Vec2};
use std::collections::HashSet;
use std::time::Instant;

/// Where and how a feature was seen in its first keyframe.
#[derive(Clone, Copy, Debug)]
struct FirstSight {
    keyframe: u64,
    uv: Vec2,
    pose: Option<CameraPose>,
    /// cam0 depth from the stereo pair in that keyframe.
    depth: Option<f64>,
}

#[derive(Clone, Debug)]
struct Feature {
    id: u64,
    px: Vec2,
    uv: Vec2,
    velocity: Vec2,
    /// Normalized coordinates at the last keyframe (for its parallax).
    kf_uv: Option<Vec2>,
    first: Option<FirstSight>,
    /// World point used to predict the flow (triangulated here or refined by the window).
    p_w: Option<Vec3>,
    /// Triangulated and handed to the window under this id.
    landmark: bool,
    frames: usize,
    /// cam1's normalized coordinates in the current frame and the stereo depth (matched frames only).
    stereo: Option<(Vec2, Option<f64>)>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FrameStats {
    pub features: usize,
    pub tracked: usize,
    pub lost: usize,
    pub new: usize,
    pub landmarks: usize,
    pub parallax: f64,
    pub track_ms: f64,
    pub detect_ms: f64,
    pub total_ms: f64,
    /// Features matched into cam1 (stereo; 0 mono or when the frame came without its pair).
    pub stereo: usize,
}

#[derive(Clone, Debug)]
pub struct FrameOutput {
    pub t: f64,
    pub kind: FrameKind,
    /// This frame's keyframe number, for keyframes.
    pub keyframe: Option<u64>,
    pub pose: Option<CameraPose>,
    /// Every feature, for keyframes and observation frames (empty otherwise).
    pub observations: Vec<Observation>,
    pub new_landmarks: Vec<NewLandmark>,
    pub stats: FrameStats,
}

/// A frame's corner detection, run after its result went out (`process_deferred`): the new
/// features, their observations in that frame, and the figures its statistics lacked.
#[derive(Clone, Debug, Default)]
pub struct LateDetection {
    /// The frame was a keyframe (its new features are first seen there).
    pub keyframe: bool,
    pub observations: Vec<Observation>,
    pub new: usize,
    pub features: usize,
    pub detect_ms: f64,
}

struct Previous<P> {
    image: P,
    t: f64,
    pose: Option<CameraPose>,
    mean: f64,
}

pub struct Frontend<O: ImageOps> {
    ops: O,
    pub camera: Camera,
    pub extrinsic: Extrinsic,
    params: FrontendOptions,
    grid: Grid,
    policy: KeyframePolicy,
    prev: Option<Previous<O::Prepared>>,
    features: Vec<Feature>,
    next_id: u64,
    next_keyframe: u64,
    last_keyframe: Option<(f64, Option<CameraPose>)>,
    last_inserted: Option<f64>,
    /// A detection `process_deferred` left for `detect_pending`: whether it is a keyframe's (its
    /// number and pose).
    pending: Option<Option<(u64, Option<CameraPose>)>>,
    stereo: Option<Stereo<O::Prepared>>,
}

/// The pair's calibration and the cam1 image of the last frame (for its late detection's corners).
struct Stereo<P> {
    rig: StereoRig,
    opts: StereoOptions,
    last: Option<P>,
}

impl<O: ImageOps> Frontend<O> {
    pub fn new(ops: O, camera: Camera, extrinsic: Extrinsic, params: FrontendOptions) -> Self {
        let grid = Grid::new(camera.width as usize, camera.height as usize, params.cfg.grid_px);
        let policy = KeyframePolicy {
            parallax: params.keyframe_parallax,
            max_interval: params.max_interval,
            min_interval: params.cfg.min_keyframe_interval,
        };
        Self {
            ops,
            camera,
            extrinsic,
            params,
            grid,
            policy,
            prev: None,
            features: Vec::new(),
            next_id: 0,
            next_keyframe: 0,
            last_keyframe: None,
            last_inserted: None,
            pending: None,
            stereo: None,
        }
    }

    /// A stereo pair: `process_pair`'s second images are matched with this calibration.
    pub fn with_stereo(mut self, rig: StereoRig, opts: StereoOptions) -> Self {
        self.stereo = Some(Stereo { rig, opts, last: None });
        self
    }

    /// Matches the features `idx` (current pixels) into cam1's `img1`; each starts from the disparity
    /// of its depth where the map knows it (else the frame's median known depth, else the option's).
    fn match_stereo(&mut self, img0: &O::Prepared, idx: &[usize], pose: Option<&CameraPose>) -> usize {
        let Some(st) = self.stereo.as_ref() else { return 0 };
        let Some(img1) = st.last.as_ref() else { return 0 };
        let depth_of = |f: &Feature| f.p_w.zip(pose).map(|(p, c)| c.to_camera(&p).z).filter(|z| *z > 0.0);
        let mut known: Vec<f64> = idx.iter().filter_map(|&i| depth_of(&self.features[i])).collect();
        known.sort_by(f64::total_cmp);
        let typical = known.get(known.len() / 2).copied().unwrap_or(st.opts.guess_depth_m);
        let pts: Vec<Vec2> = idx.iter().map(|&i| self.features[i].px).collect();
        let depths: Vec<f64> = idx.iter().map(|&i| depth_of(&self.features[i]).unwrap_or(typical)).collect();
        let (matches, counts) = match_pair_guided(&self.ops, img0, img1, &pts, &depths, &st.rig, &st.opts);
        for m in matches {
            let Some(r) = st.rig.cam1.ray(&m.px1) else { continue };
            self.features[idx[m.index]].stereo = Some((Vec2::new(r.x / r.z, r.y / r.z), m.depth0));
        }
        counts.matched
    }
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The features tracked now.
    pub fn features(&self) -> Vec<Observation> {
        self.features
            .iter()
            .map(|f| Observation { id: f.id, px: f.px, uv: f.uv, velocity: f.velocity, uv1: f.stereo.map(|s| s.0) })
            .collect()
    }

    fn uv_of(&self, px: &Vec2) -> Option<Vec2> {
        self.camera.ray(px).map(|r| Vec2::new(r.x / r.z, r.y / r.z))
    }

    fn px_of_uv(&self, uv: &Vec2) -> Vec2 {
        self.camera.project(&Vec3::new(uv.x, uv.y, 1.0)).unwrap_or(*uv)
    }

    /// Where each feature should be in the new image (seed III.C.1's INS aiding).
    fn predict(&self, pose: Option<&CameraPose>, prev_pose: Option<&CameraPose>) -> Vec<Vec2> {
        let (Some(pose), Some(prev_pose), true) = (pose, prev_pose, self.params.cfg.ins_aided) else {
            return self.features.iter().map(|f| f.px).collect();
        };
        let r = prev_pose.rotation_to(pose);
        let border = self.params.cfg.border;
        self.features
            .iter()
            .map(|f| {
                let by_point = f.p_w.and_then(|p| self.camera.project(&pose.to_camera(&p))).filter(|px| self.camera.contains(px, border));
                let by_rotation = || rotate_uv(&r, &f.uv).map(|uv| self.px_of_uv(&uv)).filter(|px| self.camera.contains(px, border));
                by_point.or_else(by_rotation).unwrap_or(f.px)
            })
            .collect()
    }

    /// Tracks the features into `cur`; returns how many were lost.
    fn track(&mut self, cur: &O::Prepared, t: f64, pose: Option<&CameraPose>) -> usize {
        let Some(prev) = self.prev.as_ref() else { return 0 };
        if self.features.is_empty() {
            return 0;
        }
        let from: Vec<Vec2> = self.features.iter().map(|f| f.px).collect();
        let guess = self.predict(pose, prev.pose.as_ref());
        let fwd = self.ops.track(&prev.image, cur, &from, &guess);
        let border = self.params.cfg.border;
        let cand: Vec<usize> = (0..from.len()).filter(|&i| fwd[i].map(|p| self.camera.contains(&p, border)).unwrap_or(false)).collect();
        let fwd_pts: Vec<Vec2> = cand.iter().filter_map(|&i| fwd[i]).collect();
        let back_from: Vec<Vec2> = cand.iter().map(|&i| from[i]).collect();
        let bwd = self.ops.track_back(cur, &prev.image, &fwd_pts, &back_from);
        let mut kept: Vec<(usize, Vec2, Vec2)> = Vec::new();
        for (k, &i) in cand.iter().enumerate() {
            let ok = bwd.get(k).copied().flatten().map(|b| (b - from[i]).norm() < self.params.cfg.fb_threshold).unwrap_or(false);
            if let (true, Some(uv)) = (ok, self.uv_of(&fwd_pts[k])) {
                kept.push((i, fwd_pts[k], uv));
            }
        }
        // RANSAC on undistorted points in pixel units, so the threshold keeps its meaning.
        let to_px = |uv: &Vec2| Vec2::new(uv.x * self.camera.fx + self.camera.cx, uv.y * self.camera.fy + self.camera.cy);
        let a: Vec<Vec2> = kept.iter().map(|(i, _, _)| to_px(&self.features[*i].uv)).collect();
        let b: Vec<Vec2> = kept.iter().map(|(_, _, uv)| to_px(uv)).collect();
        let inliers = self.ops.fundamental_inliers(&a, &b, self.params.cfg.ransac_px).unwrap_or_else(|| vec![true; kept.len()]);
        let dt = (t - prev.t).max(1e-6);
        let mut next = Vec::with_capacity(kept.len());
        for ((i, px, uv), inlier) in kept.into_iter().zip(inliers) {
            if !inlier {
                continue;
            }
            let mut f = self.features[i].clone();
            f.velocity = (uv - f.uv) / dt;
            f.px = px;
            f.uv = uv;
            f.frames += 1;
            next.push(f);
        }
        let lost = self.features.len() - next.len();
        self.features = next;
        lost
    }

    fn mean_parallax(&self, pose: Option<&CameraPose>) -> Option<f64> {
        let kf_pose = self.last_keyframe.and_then(|(_, p)| p);
        let poses = match (kf_pose.as_ref(), pose) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        };
        let v: Vec<f64> = self.features.iter().filter_map(|f| f.kf_uv.map(|kf| parallax_px(&kf, &f.uv, poses, self.camera.fx))).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Triangulates the features with enough parallax since their first keyframe.
    fn triangulate_at(&mut self, pose: &CameraPose) -> Vec<NewLandmark> {
        let cfg = &self.params.cfg;
        let (range, max_err) = ((cfg.min_depth, cfg.max_depth), cfg.triangulation_max_error_px / self.camera.fx);
        let mut out = Vec::new();
        let mut outliers = HashSet::new();
        for f in self.features.iter_mut().filter(|f| !f.landmark) {
            let Some(first) = f.first else { continue };
            let Some(first_pose) = first.pose else { continue };
            // The pair saw its depth at first sight: no waiting for parallax.
            if let Some(depth) = first.depth.filter(|d| *d >= range.0 && *d <= range.1) {
                let p_w = first_pose.q_wc * (Vec3::new(first.uv.x, first.uv.y, 1.0) * depth) + first_pose.p_wc;
                f.p_w = Some(p_w);
                f.landmark = true;
                out.push(NewLandmark { id: f.id, p_w, anchor: first.keyframe, anchor_uv: first.uv, depth });
                continue;
            }
            let parallax = parallax_px(&first.uv, &f.uv, Some((&first_pose, pose)), self.camera.fx);
            if parallax < cfg.triangulation_parallax {
                continue;
            }
            match triangulate(&first_pose, &first.uv, pose, &f.uv, range, max_err) {
                Triangulated::Point { p_w, depth } => {
                    f.p_w = Some(p_w);
                    f.landmark = true;
                    out.push(NewLandmark { id: f.id, p_w, anchor: first.keyframe, anchor_uv: first.uv, depth });
                }
                Triangulated::Rejected if parallax > cfg.outlier_parallax_factor * cfg.triangulation_parallax => {
                    outliers.insert(f.id);
                }
                Triangulated::Rejected => {}
            }
        }
        self.features.retain(|f| !outliers.contains(&f.id));
        out
    }

    /// New corners in the cells below their share; they are first seen in `keyframe` if given.
    fn detect(&mut self, cur: &O::Prepared, keyframe: Option<(u64, Option<CameraPose>)>) -> usize {
        let max = self.params.max_features;
        if self.features.len() >= max {
            return 0;
        }
        let existing: Vec<Vec2> = self.features.iter().map(|f| f.px).collect();
        let reqs = self.grid.requests(&existing, max);
        if reqs.is_empty() {
            return 0;
        }
        let cells: Vec<_> = reqs.iter().map(|r| r.1).collect();
        let lacks: Vec<usize> = reqs.iter().map(|r| r.2).collect();
        let found = self.ops.detect(cur, &cells, &existing, self.params.cfg.min_distance);
        let mut added = 0;
        for px in select(&found, &lacks, max - self.features.len()) {
            if !self.camera.contains(&px, self.params.cfg.border) {
                continue;
            }
            let Some(uv) = self.uv_of(&px) else { continue };
            let first = keyframe.map(|(k, pose)| FirstSight { keyframe: k, uv, pose, depth: None });
            self.features.push(Feature {
                id: self.next_id,
                px,
                uv,
                velocity: Vec2::zeros(),
                kf_uv: first.map(|_| uv),
                first,
                p_w: None,
                landmark: false,
                frames: 1,
                stereo: None,
            });
            self.next_id += 1;
            added += 1;
        }
        added
    }

    /// Processes one image with the INS body pose at its (IMU-clock) time, when the INS has one.
    pub fn process(&mut self, t: f64, img: &GrayImage, prior: Option<(Quat, Vec3)>) -> Result<FrameOutput, ImageError> {
        let mut out = self.process_deferred(t, img, prior)?;
        if let Some(late) = self.detect_pending() {
            if out.kind != FrameKind::Tracking {
                out.observations.extend(late.observations);
            }
            out.stats.new = late.new;
            out.stats.features = late.features;
            out.stats.detect_ms += late.detect_ms;
            out.stats.total_ms += late.detect_ms;
        }
        Ok(out)
    }

    /// `process` without the corner detection, which `detect_pending` then runs: the window can
    /// optimize a keyframe while its new corners are found (they have no landmark yet, so its
    /// optimization does not need them; the next frame is tracked after them).
    pub fn process_deferred(&mut self, t: f64, img: &GrayImage, prior: Option<(Quat, Vec3)>) -> Result<FrameOutput, ImageError> {
        self.process_deferred_pair(t, img, None, prior)
    }

    /// `process_deferred` with the stereo pair's second image (`img1`; None: this frame mono).
    pub fn process_deferred_pair(
        &mut self,
        t: f64,
        img: &GrayImage,
        img1: Option<&GrayImage>,
        prior: Option<(Quat, Vec3)>,
    ) -> Result<FrameOutput, ImageError> {
        let t0 = Instant::now();
        self.pending = None;
        img.check_usable((self.camera.width as usize, self.camera.height as usize))?;
        let cur = self.ops.prepare(img)?;
        if let Some(st) = self.stereo.as_mut() {
            // A second image that cannot be used leaves the frame mono (the runner checked and
            // counted it before).
            let size = (st.rig.cam1.width as usize, st.rig.cam1.height as usize);
            st.last = img1.filter(|i| i.check_usable(size).is_ok()).and_then(|i| self.ops.prepare(i).ok());
        }
        let pose = prior.map(|(q, p)| CameraPose::from_body(&q, &p, &self.extrinsic));
        let mean = img.data.iter().step_by(31).map(|&v| v as f64).sum::<f64>() / img.data.iter().step_by(31).count().max(1) as f64;
        if self.prev.as_ref().map(|p| t - p.t > self.params.cfg.max_track_gap).unwrap_or(false) {
            self.features.clear();
            self.prev = None;
        }
        if let (true, Some(prev)) = (self.params.check_histogram, self.prev.as_ref()) {
            if (mean - prev.mean).abs() > self.params.cfg.illumination_jump {
                // An abrupt illumination change (a tunnel exit): LK would give garbage; start over.
                self.features.clear();
                self.prev = None;
            }
        }
        let before = self.features.len();
        let lost = self.track(&cur, t, pose.as_ref());
        let track_ms = t0.elapsed().as_secs_f64() * 1e3;
        let parallax = self.mean_parallax(pose.as_ref());
        let kind = self.policy.decide(t, self.last_keyframe.map(|k| k.0), self.last_inserted, parallax);
        for f in self.features.iter_mut() {
            f.stereo = None;
        }
        let stereo = if kind != FrameKind::Tracking {
            let all: Vec<usize> = (0..self.features.len()).collect();
            self.match_stereo(&cur, &all, pose.as_ref())
        } else {
            0
        };
        let t1 = Instant::now();
        let mut new_landmarks = Vec::new();
        let mut keyframe = None;
        self.pending = match kind {
            FrameKind::Keyframe => {
                let k = self.next_keyframe;
                self.next_keyframe += 1;
                keyframe = Some(k);
                for f in self.features.iter_mut() {
                    // Seen first before the INS had a pose (before the initialization): start
                    // again from here, where triangulation has poses to work with.
                    if f.first.map(|s| s.pose.is_none() && pose.is_some()).unwrap_or(true) {
                        f.first = Some(FirstSight { keyframe: k, uv: f.uv, pose, depth: f.stereo.and_then(|s| s.1) });
                    }
                    f.kf_uv = Some(f.uv);
                }
                if let Some(p) = pose.as_ref() {
                    new_landmarks = self.triangulate_at(p);
                }
                self.last_keyframe = Some((t, pose));
                self.last_inserted = Some(t);
                Some(Some((k, pose)))
            }
            FrameKind::Observation => {
                self.last_inserted = Some(t);
                Some(None)
            }
            // Between keyframes only refill after heavy losses (a blackout, a fast turn).
            FrameKind::Tracking if self.features.len() * 2 < self.params.max_features => Some(None),
            FrameKind::Tracking => None,
        };
        let detect_ms = t1.elapsed().as_secs_f64() * 1e3;
        let observations = if kind == FrameKind::Tracking { Vec::new() } else { self.features() };
        let stats = FrameStats {
            features: self.features.len(),
            tracked: before - lost,
            lost,
            new: 0,
            landmarks: self.features.iter().filter(|f| f.landmark).count(),
            parallax: parallax.unwrap_or(0.0),
            track_ms,
            detect_ms,
            total_ms: t0.elapsed().as_secs_f64() * 1e3,
            stereo,
        };
        self.prev = Some(Previous { image: cur, t, pose, mean });
        Ok(FrameOutput { t, kind, keyframe, pose, observations, new_landmarks, stats })
    }

    /// The corner detection `process_deferred` left, on its frame; None when it left none.
    pub fn detect_pending(&mut self) -> Option<LateDetection> {
        let keyframe = self.pending.take()?;
        let prev = self.prev.take()?;
        let t0 = Instant::now();
        let first_new = self.next_id;
        let new = self.detect(&prev.image, keyframe);
        if self.stereo.is_some() && new > 0 {
            // The new corners into that frame's cam1; in a keyframe their stereo depth is the
            // first sight's.
            let idx: Vec<usize> = (0..self.features.len()).filter(|&i| self.features[i].id >= first_new).collect();
            self.match_stereo(&prev.image, &idx, prev.pose.as_ref());
            for &i in &idx {
                let f = &mut self.features[i];
                if let Some(first) = f.first.as_mut() {
                    first.depth = f.stereo.and_then(|s| s.1);
                }
            }
        }
        self.prev = Some(prev);
        let observations = self
            .features
            .iter()
            .filter(|f| f.id >= first_new)
            .map(|f| Observation { id: f.id, px: f.px, uv: f.uv, velocity: f.velocity, uv1: f.stereo.map(|s| s.0) })
            .collect();
        Some(LateDetection {
            keyframe: keyframe.is_some(),
            observations,
            new,
            features: self.features.len(),
            detect_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The window's refined landmark positions (better flow predictions).
    pub fn update_landmarks(&mut self, points: &[(u64, Vec3)]) {
        for (id, p) in points {
            if let Some(f) = self.features.iter_mut().find(|f| f.id == *id) {
                f.p_w = Some(*p);
            }
        }
    }

    /// Landmarks the window culled as outliers: their tracks end.
    pub fn remove(&mut self, ids: &HashSet<u64>) {
        self.features.retain(|f| !ids.contains(&f.id));
    }

    /// Landmarks the window marginalized with their first keyframe: a track still alive goes on under a
    /// new id, first seen at the next keyframe, so no observation is used twice.
    pub fn retire(&mut self, ids: &HashSet<u64>) {
        for f in self.features.iter_mut().filter(|f| ids.contains(&f.id)) {
            f.id = self.next_id;
            self.next_id += 1;
            f.first = None;
            f.kf_uv = None;
            f.landmark = false;
        }
    }
}
