//! The window's landmark map (seed III.D): landmarks as inverse depth in their first observing
//! keyframe still in the window, the camera-IMU extrinsic and time offset, the reprojection factors
//! they give, and the strict outlier culling of III.D.5 (depth 1-100 m and <= 4.5 px per observation,
//! a landmark removed when its mean error exceeds 1.5 px). With a stereo pair (`VisualConfig::cam1`)
//! an observation that carries cam1's coordinates adds cam1's factor beside cam0's: in another
//! keyframe `ReprojectionFactor::new_stereo`, in the anchor itself `SameFrameStereoFactor` (the depth
//! at first sight); the culling treats both cameras' errors alike and an outlier in either ends the
//! landmark's use of that keyframe.
use super::factors::{FeatureObs, LinearPrior, ReprojectionFactor, SameFrameStereoFactor};
use super::state::{Key, Node, NodeId};
use crate::geometry::Extrinsic;
use crate::geometry::Mat3;
use crate::geometry::{pose_block, quat_from_xyzw, vec3, Quat, Vec3};
use crate::solver::{BlockKind, Factor};
use nalgebra::{DMatrix, DVector};
use std::collections::{BTreeMap, BTreeSet, VecDeque};

#[derive(Clone, Debug)]
pub struct VisualConfig {
    /// Focal length (px) that turns normalized errors into pixels, and the pixel noise (px).
    pub focal_px: f64,
    pub sigma_px: f64,
    pub depth_range: (f64, f64),
    /// The paper's strict culling; false: VINS-Mono's (landmarks behind the camera only), the
    /// IC-VINS-O ablation.
    pub strict_culling: bool,
    /// Chi-square threshold (2 dof, 95 %) for removing reprojection factors after the first step.
    pub chi2: f64,
    pub max_obs_err_px: f64,
    pub max_mean_err_px: f64,
    /// Huber threshold on the whitened residual.
    pub huber: f64,
    pub estimate_extrinsic: bool,
    pub estimate_td: bool,
    /// Calibration uncertainty: extrinsic translation (m) and rotation (rad), time offset (s). The
    /// extrinsic is not observable from a few keyframes without rotation between them (the cameras
    /// and the landmarks can shift together), so the calibration a user gives is a prior.
    pub extrinsic_std: (f64, f64),
    pub td_std: f64,
    /// A stereo pair's second camera as calibrated: `x_c1 = r_10 x_c0 + t_10`.
    pub cam1: Option<(Mat3, Vec3)>,
    /// Estimate the pair's transform in the window (under a prior of `stereo_std`, m and rad)
    /// rather than hold it: a stereo calibration's 0.02 deg is a quarter pixel of disparity, a
    /// bias of 1.5 % on a 12 cm pair's depth at 5 m, which the GNSS fixes then fight.
    pub estimate_stereo: bool,
    pub stereo_std: (f64, f64),
    /// The reprojection noise estimated from the window's own residuals after every solve (their
    /// robust scale, never below this floor, px); None keeps `sigma_px` (the paper's 1.5 px).
    pub noise_floor_px: Option<f64>,
}

/// The median of the norm of a 2-D isotropic Gaussian error (Rayleigh) in its per-axis sigma:
/// `sqrt(2 ln 2)`.
const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_7;

/// Fewer residuals than this leave the noise estimate where it was.
const NOISE_MIN_RESIDUALS: usize = 30;

#[derive(Clone, Debug)]
pub struct Landmark {
    pub anchor: NodeId,
    pub rho: f64,
    /// Observing nodes whose observation was found an outlier (not used any more).
    pub outliers: BTreeSet<NodeId>,
}

/// Which camera saw the landmark where.
#[derive(Clone, Debug)]
pub enum VisualTerm {
    /// cam0 in keyframe `node`.
    Mono(ReprojectionFactor),
    /// cam1 in keyframe `node` (another than the anchor).
    Stereo(ReprojectionFactor),
    /// cam1 in the anchor keyframe: blocks `[rho, td, stereo]` only.
    SameFrame(SameFrameStereoFactor),
}

/// A reprojection factor of the window and what it joins.
pub struct VisualFactor {
    pub id: u64,
    pub anchor: NodeId,
    /// The observing keyframe (the anchor for `SameFrame`).
    pub node: NodeId,
    pub term: VisualTerm,
}

impl VisualFactor {
    /// The window's blocks the factor takes, in its order.
    pub fn keys(&self) -> Vec<Key> {
        match self.term {
            VisualTerm::SameFrame(_) => vec![Key::Landmark(self.id), Key::TimeOffset, Key::Stereo],
            VisualTerm::Stereo(_) => {
                vec![Key::Pose(self.anchor), Key::Pose(self.node), Key::Extrinsic, Key::Landmark(self.id), Key::TimeOffset, Key::Stereo]
            }
            VisualTerm::Mono(_) => {
                vec![Key::Pose(self.anchor), Key::Pose(self.node), Key::Extrinsic, Key::Landmark(self.id), Key::TimeOffset]
            }
        }
    }

    pub fn factor(&self) -> &dyn Factor {
        match &self.term {
            VisualTerm::Mono(f) | VisualTerm::Stereo(f) => f,
            VisualTerm::SameFrame(f) => f,
        }
    }

    pub fn into_factor(self) -> Box<dyn Factor> {
        match self.term {
            VisualTerm::Mono(f) | VisualTerm::Stereo(f) => Box::new(f),
            VisualTerm::SameFrame(f) => Box::new(f),
        }
    }
}

#[derive(Clone, Debug)]
pub struct VisualMap {
    pub cfg: VisualConfig,
    /// `[t_bc, q_bc]`.
    pub extrinsic: [f64; 7],
    pub td: f64,
    pub landmarks: BTreeMap<u64, Landmark>,
    /// The calibration prior on `[Extrinsic, TimeOffset]` (never marginalized: it stays in every
    /// problem, and no marginalization includes it, so it is counted once).
    pub prior: LinearPrior,
    /// A stereo pair's `[t_10, q_10]` and its calibration prior (kept as `prior` is).
    pub stereo: Option<([f64; 7], LinearPrior)>,
}

fn node_of(nodes: &VecDeque<Node>, id: NodeId) -> Option<&Node> {
    let first = nodes.front()?.id;
    nodes.get(id.checked_sub(first)? as usize).filter(|n| n.id == id)
}

fn obs_of(n: &Node, id: u64) -> Option<FeatureObs> {
    n.visual.as_ref().and_then(|v| v.obs.get(&id).copied())
}

impl VisualMap {
    pub fn new(cfg: VisualConfig, ex: &Extrinsic, td: f64) -> Self {
        let extrinsic = pose_block(&ex.t_bc, &ex.q_bc);
        let (st, sr) = cfg.extrinsic_std;
        let std = [st, st, st, sr, sr, sr, cfg.td_std];
        let j = DMatrix::from_diagonal(&DVector::from_iterator(7, std.iter().map(|s| 1.0 / s)));
        let prior = LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(1)], vec![extrinsic.to_vec(), vec![td]], DVector::zeros(7), j);
        let stereo = cfg.cam1.map(|(r_10, t_10)| {
            let x = pose_block(&t_10, &Quat::from_matrix(&r_10));
            let (st, sr) = cfg.stereo_std;
            let w = [st, st, st, sr, sr, sr].map(|s| 1.0 / s);
            let j = DMatrix::from_diagonal(&DVector::from_row_slice(&w));
            (x, LinearPrior::new(vec![BlockKind::Pose], vec![x.to_vec()], DVector::zeros(6), j))
        });
        Self { cfg, extrinsic, td, landmarks: BTreeMap::new(), prior, stereo }
    }

    /// The pair's `[t_10, q_10]` as estimated (identity without a pair: no factor reads it then).
    pub fn stereo_block(&self) -> [f64; 7] {
        self.stereo.as_ref().map(|s| s.0).unwrap_or([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    }

    pub fn extrinsic(&self) -> Extrinsic {
        Extrinsic { q_bc: quat_from_xyzw(&self.extrinsic[3..]), t_bc: vec3(&self.extrinsic) }
    }

    fn camera(&self, n: &Node) -> (Quat, Vec3) {
        let ex = self.extrinsic();
        let (p, q) = (vec3(&n.pose), quat_from_xyzw(&n.pose[3..]));
        (q * ex.q_bc, p + q * ex.t_bc)
    }

    /// Anchors a triangulated landmark in the oldest keyframe of the window that saw it; false when
    /// none did or its depth there is out of range.
    pub fn add(&mut self, id: u64, p_w: &Vec3, nodes: &VecDeque<Node>) -> bool {
        if self.landmarks.contains_key(&id) {
            return false;
        }
        let Some(anchor) = nodes.iter().find(|n| n.visual.as_ref().map(|v| v.keyframe && v.obs.contains_key(&id)).unwrap_or(false)) else {
            return false;
        };
        let (q_wc, p_wc) = self.camera(anchor);
        let z = (q_wc.inverse() * (p_w - p_wc)).z;
        if !(z >= self.cfg.depth_range.0 && z <= self.cfg.depth_range.1) {
            return false;
        }
        self.landmarks.insert(id, Landmark { anchor: anchor.id, rho: 1.0 / z, outliers: BTreeSet::new() });
        true
    }

    /// Every usable reprojection factor of the window.
    pub fn factors(&self, nodes: &VecDeque<Node>) -> Vec<VisualFactor> {
        let (f, sigma) = (self.cfg.focal_px, self.cfg.sigma_px);
        // cam1's coordinates with the observation's own velocity and offset (one exposure).
        let in_cam1 = |o: &FeatureObs| o.uv1.map(|uv| FeatureObs { uv, ..*o });
        let mut out = Vec::new();
        for (&id, l) in &self.landmarks {
            let Some(i) = node_of(nodes, l.anchor).and_then(|n| obs_of(n, id)) else { continue };
            let anchor = l.anchor;
            if let (Some(_), Some(j), false) = (&self.stereo, in_cam1(&i), l.outliers.contains(&anchor)) {
                let term = VisualTerm::SameFrame(SameFrameStereoFactor::new(i, j, f, sigma));
                out.push(VisualFactor { id, anchor, node: anchor, term });
            }
            for n in nodes.iter().filter(|n| n.id != anchor && !l.outliers.contains(&n.id)) {
                let Some(j) = obs_of(n, id) else { continue };
                out.push(VisualFactor { id, anchor, node: n.id, term: VisualTerm::Mono(ReprojectionFactor::new(i, j, f, sigma)) });
                if let (Some(_), Some(j1)) = (&self.stereo, in_cam1(&j)) {
                    let term = VisualTerm::Stereo(ReprojectionFactor::new_stereo(i, j1, f, sigma));
                    out.push(VisualFactor { id, anchor, node: n.id, term });
                }
            }
        }
        out
    }

    /// The landmark in the world frame at the current estimates.
    pub fn point_w(&self, id: u64, nodes: &VecDeque<Node>) -> Option<Vec3> {
        let l = self.landmarks.get(&id)?;
        let n = node_of(nodes, l.anchor)?;
        let o = obs_of(n, id)?;
        let uv = o.uv - (self.td - o.td) * o.velocity;
        let (q_wc, p_wc) = self.camera(n);
        Some(q_wc * (Vec3::new(uv.x, uv.y, 1.0) / l.rho) + p_wc)
    }

    pub fn points(&self, nodes: &VecDeque<Node>) -> Vec<(u64, Vec3)> {
        self.landmarks.keys().filter_map(|&id| self.point_w(id, nodes).map(|p| (id, p))).collect()
    }

    /// Outlier culling after the optimization; returns the landmarks removed from the map.
    pub fn cull(&mut self, nodes: &VecDeque<Node>) -> BTreeSet<u64> {
        let (lo, hi) = self.cfg.depth_range;
        let mut removed = BTreeSet::new();
        let mut outliers: Vec<(u64, NodeId)> = Vec::new();
        let factors = self.factors(nodes);
        let td = [self.td];
        let pair = self.stereo_block();
        let mut err: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
        let mut inliers_px = Vec::new();
        for f in &factors {
            let (Some(a), Some(b), Some(l)) = (node_of(nodes, f.anchor), node_of(nodes, f.node), self.landmarks.get(&f.id)) else {
                continue;
            };
            let rho = [l.rho];
            let mut r = [0.0; 2];
            let (ok, depth) = match &f.term {
                VisualTerm::Mono(rf) | VisualTerm::Stereo(rf) => {
                    let params: [&[f64]; 6] = [&a.pose, &b.pose, &self.extrinsic, &rho, &td, &pair];
                    (rf.evaluate(&params, &mut r, &mut [None, None, None, None, None, None]), rf.point_in_j(&params).z)
                }
                // In its own frame the depth is the anchor's, checked below.
                VisualTerm::SameFrame(sf) => (sf.evaluate(&[&rho, &td, &pair], &mut r, &mut [None, None, None]), 1.0 / l.rho),
            };
            let px = (r[0].hypot(r[1])) * self.cfg.sigma_px;
            if self.cfg.strict_culling {
                if !ok || depth < lo || depth > hi || px > self.cfg.max_obs_err_px {
                    outliers.push((f.id, f.node));
                    continue;
                }
                let e = err.entry(f.id).or_insert((0.0, 0));
                e.0 += px;
                e.1 += 1;
                inliers_px.push(px);
            } else if !ok || depth <= 0.0 {
                removed.insert(f.id);
            } else {
                inliers_px.push(px);
            }
        }
        if let (Some(floor), true) = (self.cfg.noise_floor_px, inliers_px.len() >= NOISE_MIN_RESIDUALS) {
            // The median is robust to the outliers still among them; the floor keeps a window that
            // fits its own landmarks too well (few keyframes, little parallax) from claiming more.
            let mid = inliers_px.len() / 2;
            let (_, median, _) = inliers_px.select_nth_unstable_by(mid, f64::total_cmp);
            self.cfg.sigma_px = (*median / RAYLEIGH_MEDIAN).max(floor);
        }
        for (id, node) in outliers {
            if let Some(l) = self.landmarks.get_mut(&id) {
                l.outliers.insert(node);
            }
        }
        for (&id, l) in &self.landmarks {
            let depth = 1.0 / l.rho;
            let bad_anchor = if self.cfg.strict_culling { !(depth >= lo && depth <= hi) } else { !(depth > 0.0) };
            let bad_mean = self.cfg.strict_culling && err.get(&id).map(|(s, n)| s / *n as f64 > self.cfg.max_mean_err_px).unwrap_or(false);
            if bad_anchor || bad_mean {
                removed.insert(id);
            }
        }
        for id in &removed {
            self.landmarks.remove(id);
        }
        removed
    }

    /// Landmarks anchored in `node`.
    pub fn anchored_at(&self, node: NodeId) -> Vec<u64> {
        self.landmarks.iter().filter(|(_, l)| l.anchor == node).map(|(&id, _)| id).collect()
    }

    /// Forgets what referred to a node that leaves the window without marginalization.
    pub fn forget_node(&mut self, node: NodeId) {
        for l in self.landmarks.values_mut() {
            l.outliers.remove(&node);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::state::VisualFrame;
    use crate::geometry::Vec2;
    use crate::imu::NavState;
    use crate::solver::{Loss, Problem, SolverOptions};

    /// A 12 cm pair, cam1 to the right of cam0 and toed in by half a degree; cam0 = body.
    fn pair() -> (Mat3, Vec3) {
        let r_10 = Quat::from_scaled_axis(Vec3::new(0.0, 0.5f64.to_radians(), 0.0)).to_rotation_matrix().into_inner();
        (r_10, Vec3::new(-0.12, 0.0, 0.0))
    }

    fn cfg(stereo: bool) -> VisualConfig {
        VisualConfig {
            focal_px: 800.0,
            sigma_px: 1.0,
            depth_range: (1.0, 100.0),
            strict_culling: true,
            chi2: 5.991,
            max_obs_err_px: 4.5,
            max_mean_err_px: 1.5,
            huber: 1.0,
            estimate_extrinsic: false,
            estimate_td: false,
            extrinsic_std: (0.01, 0.01),
            td_std: 0.01,
            cam1: stereo.then(pair),
            estimate_stereo: false,
            stereo_std: (1e-3, 1e-3),
            noise_floor_px: None,
        }
    }

    fn points() -> Vec<Vec3> {
        (0..12).map(|k| Vec3::new(-2.0 + 0.35 * k as f64, 1.0 - 0.2 * k as f64, 3.0 + 1.5 * k as f64)).collect()
    }

    /// Keyframe nodes at `xs` along x, identity attitude, each seeing every point in both cameras.
    fn scene(xs: &[f64]) -> VecDeque<Node> {
        let (r_10, t_10) = pair();
        xs.iter()
            .enumerate()
            .map(|(k, x)| {
                let s = NavState {
                    t: k as f64,
                    p_wb: Vec3::new(*x, 0.0, 0.0),
                    q_wb: Quat::identity(),
                    v_wb: Vec3::zeros(),
                    bg: Vec3::zeros(),
                    ba: Vec3::zeros(),
                };
                let mut n = Node::from_nav(k as u64, &s);
                let obs = points()
                    .iter()
                    .enumerate()
                    .map(|(id, p)| {
                        let c0 = p - s.p_wb;
                        let c1 = r_10 * c0 + t_10;
                        let uv1 = Some(Vec2::new(c1.x / c1.z, c1.y / c1.z));
                        (id as u64, FeatureObs { uv: Vec2::new(c0.x / c0.z, c0.y / c0.z), velocity: Vec2::zeros(), td: 0.0, uv1 })
                    })
                    .collect();
                n.visual = Some(VisualFrame { keyframe: true, obs });
                n
            })
            .collect()
    }

    fn map(stereo: bool, nodes: &VecDeque<Node>) -> VisualMap {
        let mut m = VisualMap::new(cfg(stereo), &Extrinsic { q_bc: Quat::identity(), t_bc: Vec3::zeros() }, 0.0);
        for (id, p) in points().iter().enumerate() {
            assert!(m.add(id as u64, p, nodes));
        }
        m
    }

    fn residual(f: &VisualFactor, m: &VisualMap, nodes: &VecDeque<Node>) -> f64 {
        let rho = [m.landmarks[&f.id].rho];
        let (a, b) = (node_of(nodes, f.anchor).unwrap(), node_of(nodes, f.node).unwrap());
        let mut r = [0.0; 2];
        let pair = m.stereo_block();
        let params: Vec<&[f64]> = match f.term {
            VisualTerm::SameFrame(_) => vec![&rho, &[0.0], &pair],
            VisualTerm::Stereo(_) => vec![&a.pose, &b.pose, &m.extrinsic, &rho, &[0.0], &pair],
            VisualTerm::Mono(_) => vec![&a.pose, &b.pose, &m.extrinsic, &rho, &[0.0]],
        };
        let mut none: Vec<Option<&mut [f64]>> = params.iter().map(|_| None).collect();
        assert!(f.factor().evaluate(&params, &mut r, &mut none));
        r[0].hypot(r[1])
    }

    #[test]
    fn stereo_observations_add_cam1_factors_exact_at_the_truth() {
        let nodes = scene(&[0.0, 0.4]);
        let mono = map(false, &nodes).factors(&nodes);
        assert_eq!(mono.len(), 12);
        assert!(mono.iter().all(|f| matches!(f.term, VisualTerm::Mono(_))));
        let m = map(true, &nodes);
        let f = m.factors(&nodes);
        // Per landmark: cam1 in its anchor, cam0 and cam1 in the other keyframe.
        let count = |pred: fn(&VisualTerm) -> bool| f.iter().filter(|x| pred(&x.term)).count();
        assert_eq!(
            (
                count(|t| matches!(t, VisualTerm::SameFrame(_))),
                count(|t| matches!(t, VisualTerm::Mono(_))),
                count(|t| matches!(t, VisualTerm::Stereo(_)))
            ),
            (12, 12, 12)
        );
        for x in &f {
            assert!(residual(x, &m, &nodes) < 1e-9, "{:?}", x.keys());
            let n = match x.term {
                VisualTerm::SameFrame(_) => 3,
                VisualTerm::Mono(_) => 5,
                VisualTerm::Stereo(_) => 6,
            };
            assert_eq!(x.keys().len(), n);
        }
    }

    /// The point of a pair: one keyframe alone gives each landmark its depth.
    #[test]
    fn one_keyframe_of_a_pair_gives_the_depth() {
        let nodes = scene(&[0.0]);
        assert!(map(false, &nodes).factors(&nodes).is_empty(), "mono: no factor from one keyframe");
        let mut m = map(true, &nodes);
        let truth: Vec<f64> = m.landmarks.values().map(|l| l.rho).collect();
        for l in m.landmarks.values_mut() {
            l.rho *= 1.3;
        }
        let mut pb = Problem::new();
        let td = pb.add_block(BlockKind::Vector(1), &[0.0]);
        pb.set_constant(td);
        let st = pb.add_block(BlockKind::Pose, &m.stereo_block());
        pb.set_constant(st);
        let blocks: Vec<_> = m.landmarks.values().map(|l| pb.add_block(BlockKind::Vector(1), &[l.rho])).collect();
        for f in m.factors(&nodes) {
            let id = f.id as usize;
            pb.add_residual(f.into_factor(), &[blocks[id], td, st], Loss::None);
        }
        pb.solve(&SolverOptions::default());
        for (k, b) in blocks.iter().enumerate() {
            let depth = 1.0 / pb.value(*b)[0];
            assert!((depth * truth[k] - 1.0).abs() < 1e-6, "landmark {k}: depth {depth} against {}", 1.0 / truth[k]);
        }
    }

    /// The pair's transform estimated: started 0.3 deg and 2 mm off the one the images were made
    /// with, three keyframes (poses held) and their landmarks take it back to the truth.
    #[test]
    fn the_window_finds_the_pairs_own_transform() {
        let nodes = scene(&[0.0, 0.4, 0.8]);
        let mut m = map(true, &nodes);
        let truth = m.stereo_block();
        let q_err = Quat::from_scaled_axis(Vec3::new(0.1, 0.3, -0.2).normalize() * 0.3f64.to_radians());
        let start = pose_block(&(vec3(&truth) + Vec3::new(0.002, 0.0, 0.0)), &(quat_from_xyzw(&truth[3..]) * q_err));
        if let Some((x, _)) = m.stereo.as_mut() {
            *x = start;
        }
        let mut pb = Problem::new();
        let mut blocks = BTreeMap::new();
        for n in &nodes {
            let b = pb.add_block(BlockKind::Pose, &n.pose);
            pb.set_constant(b);
            blocks.insert(Key::Pose(n.id), b);
        }
        for (k, x) in [(Key::Extrinsic, m.extrinsic.to_vec()), (Key::TimeOffset, vec![0.0])] {
            let b = pb.add_block(k.kind(), &x);
            pb.set_constant(b);
            blocks.insert(k, b);
        }
        blocks.insert(Key::Stereo, pb.add_block(BlockKind::Pose, &start));
        for (id, l) in &m.landmarks {
            blocks.insert(Key::Landmark(*id), pb.add_block(BlockKind::Vector(1), &[l.rho * 1.1]));
        }
        for f in m.factors(&nodes) {
            let ids: Vec<_> = f.keys().iter().map(|k| blocks[k]).collect();
            pb.add_residual(f.into_factor(), &ids, Loss::None);
        }
        pb.solve(&SolverOptions::default());
        let x = pb.value(blocks[&Key::Stereo]);
        let angle = quat_from_xyzw(&truth[3..]).angle_to(&quat_from_xyzw(&x[3..]));
        let dt = (vec3(x) - vec3(&truth)).norm();
        assert!(angle < 1e-3f64.to_radians() && dt < 1e-5, "{:.5} deg and {dt:.2e} m off the truth", angle.to_degrees());
    }

    /// The camera's noise from the window's residuals: observations with 0.4 px of Gaussian noise per
    /// axis (the anchors' cam0 exact, so each residual is one observation's noise) give it back to
    /// within the median's spread over 108 residuals; 0.1 px of noise stops at the floor.
    #[test]
    fn the_online_noise_is_the_residuals_robust_scale_above_its_floor() {
        let estimate = |sigma_px: f64| {
            let mut nodes = scene(&[0.0, 0.4, 0.8, 1.2, 1.6]);
            let mut noise = crate::sim::noise::Noise::new(5);
            let mut draw = || Vec2::new(noise.gauss(), noise.gauss()) * (sigma_px / 800.0);
            for (k, node) in nodes.iter_mut().enumerate() {
                for o in node.visual.as_mut().unwrap().obs.values_mut() {
                    if k > 0 {
                        o.uv += draw();
                    }
                    o.uv1 = o.uv1.map(|uv| uv + draw());
                }
            }
            let mut m = map(true, &nodes);
            m.cfg.noise_floor_px = Some(0.3);
            assert_eq!(m.factors(&nodes).len(), 108);
            m.cull(&nodes);
            m.cfg.sigma_px
        };
        let s = estimate(0.4);
        println!("0.4 px of noise: {s:.3} px");
        // Measured 0.389 px; the median's relative spread over 108 Rayleigh samples is ~6 %.
        assert!((s / 0.4 - 1.0).abs() < 0.1, "0.4 px of noise estimated as {s} px");
        assert_eq!(estimate(0.1), 0.3, "below the floor");
    }

    /// A cam1 observation 10 px off in the second keyframe: that keyframe's use of the landmark
    /// ends (both cameras), its own-frame pair stays.
    #[test]
    fn a_bad_cam1_observation_is_culled_with_its_keyframe() {
        let mut nodes = scene(&[0.0, 0.4]);
        if let Some(o) = nodes[1].visual.as_mut().and_then(|v| v.obs.get_mut(&3)) {
            o.uv1 = o.uv1.map(|uv| uv + Vec2::new(10.0 / 800.0, 0.0));
        }
        let mut m = map(true, &nodes);
        let removed = m.cull(&nodes);
        assert!(removed.is_empty(), "one bad observation does not end the landmark: {removed:?}");
        assert_eq!(m.landmarks[&3].outliers.iter().copied().collect::<Vec<_>>(), vec![1]);
        let left: Vec<_> = m.factors(&nodes).into_iter().filter(|f| f.id == 3).collect();
        assert_eq!(left.len(), 1);
        assert!(matches!(left[0].term, VisualTerm::SameFrame(_)));
        assert!(m.landmarks.iter().filter(|(id, _)| **id != 3).all(|(_, l)| l.outliers.is_empty()));
    }

    /// The history's relative constraint a departing stereo keyframe leaves: its own-frame pair
    /// fixes the landmarks' depths, so the observer's distance along the baseline (x) is held; from
    /// cam0 alone it is the monocular scale, free.
    #[test]
    fn the_history_keeps_the_scale_the_pair_gives() {
        use crate::estimator::history::relative_constraint;
        use crate::estimator::marginalization::LinearizedFactor;
        let nodes = scene(&[0.0, 0.4]);
        let info_x = |stereo: bool| {
            let m = map(stereo, &nodes);
            let value = |k: Key| -> Vec<f64> {
                match k {
                    Key::Pose(n) => node_of(&nodes, n).map(|n| n.pose.to_vec()).unwrap_or_default(),
                    Key::Landmark(id) => vec![m.landmarks[&id].rho],
                    Key::Extrinsic => m.extrinsic.to_vec(),
                    Key::Stereo => m.stereo_block().to_vec(),
                    _ => vec![0.0],
                }
            };
            let lin: Vec<LinearizedFactor> = m
                .factors(&nodes)
                .iter()
                .filter_map(|f| {
                    let keys = f.keys();
                    let vals: Vec<Vec<f64>> = keys.iter().map(|k| value(*k)).collect();
                    let refs: Vec<&[f64]> = vals.iter().map(|v| v.as_slice()).collect();
                    crate::solver::linearize(f.factor(), &refs).map(|lin| LinearizedFactor { keys, lin })
                })
                .collect();
            let (kept, f) = relative_constraint(&lin, 0, value).expect("a constraint to the observer");
            assert_eq!(kept, vec![1]);
            let x_a = nodes[0].pose;
            let x_b = nodes[1].pose;
            let l = crate::solver::linearize(&f, &[&x_a, &x_b]).expect("evaluates");
            let j = &l.jacobians[1];
            (j.transpose() * j)[(0, 0)]
        };
        let (mono, stereo) = (info_x(false), info_x(true));
        // Measured: 1.05e4 (sigma 1 px, f 800 px, 12 landmarks); 3.4e3 with the own-frame terms left
        // out of the constraint, 0 mono.
        println!("information along x: mono {mono}, stereo {stereo}");
        assert!(stereo > 1e4, "stereo information along x {stereo}");
        assert!(mono < 1e-3 * stereo, "mono information along x {mono} against stereo {stereo}");
    }
}
