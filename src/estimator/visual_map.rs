//! The window's landmark map (seed III.D): landmarks as inverse depth in their first observing
//! keyframe still in the window, the camera-IMU extrinsic and time offset, the reprojection factors
//! they give, and the strict outlier culling of III.D.5 (depth 1-100 m and <= 4.5 px per observation,
//! a landmark removed when its mean error exceeds 1.5 px).
use super::factors::{FeatureObs, LinearPrior, ReprojectionFactor};
use super::state::{Node, NodeId};
use crate::geometry::Extrinsic;
use crate::geometry::{quat_from_xyzw, quat_to_xyzw, vec3, Quat, Vec3};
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
}

#[derive(Clone, Debug)]
pub struct Landmark {
    pub anchor: NodeId,
    pub rho: f64,
    /// Observing nodes whose observation was found an outlier (not used any more).
    pub outliers: BTreeSet<NodeId>,
}

/// A reprojection factor of the window and what it joins.
pub struct VisualFactor {
    pub id: u64,
    pub anchor: NodeId,
    pub node: NodeId,
    pub factor: ReprojectionFactor,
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
        let mut extrinsic = [0.0; 7];
        extrinsic[..3].copy_from_slice(ex.t_bc.as_slice());
        quat_to_xyzw(&ex.q_bc, &mut extrinsic[3..]);
        let (st, sr) = cfg.extrinsic_std;
        let std = [st, st, st, sr, sr, sr, cfg.td_std];
        let j = DMatrix::from_diagonal(&DVector::from_iterator(7, std.iter().map(|s| 1.0 / s)));
        let prior = LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(1)], vec![extrinsic.to_vec(), vec![td]], DVector::zeros(7), j);
        Self { cfg, extrinsic, td, landmarks: BTreeMap::new(), prior }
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
        let mut out = Vec::new();
        for (&id, l) in &self.landmarks {
            let Some(i) = node_of(nodes, l.anchor).and_then(|n| obs_of(n, id)) else { continue };
            for n in nodes.iter().filter(|n| n.id != l.anchor && !l.outliers.contains(&n.id)) {
                if let Some(j) = obs_of(n, id) {
                    out.push(VisualFactor {
                        id,
                        anchor: l.anchor,
                        node: n.id,
                        factor: ReprojectionFactor::new(i, j, self.cfg.focal_px, self.cfg.sigma_px),
                    });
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
        let mut err: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
        for f in &factors {
            let (Some(a), Some(b), Some(l)) = (node_of(nodes, f.anchor), node_of(nodes, f.node), self.landmarks.get(&f.id)) else {
                continue;
            };
            let rho = [l.rho];
            let params: [&[f64]; 5] = [&a.pose, &b.pose, &self.extrinsic, &rho, &td];
            let depth = f.factor.point_in_j(&params).z;
            let mut r = [0.0; 2];
            let ok = f.factor.evaluate(&params, &mut r, &mut [None, None, None, None, None]);
            let px = (r[0].hypot(r[1])) * self.cfg.sigma_px;
            if self.cfg.strict_culling {
                if !ok || depth < lo || depth > hi || px > self.cfg.max_obs_err_px {
                    outliers.push((f.id, f.node));
                    continue;
                }
                let e = err.entry(f.id).or_insert((0.0, 0));
                e.0 += px;
                e.1 += 1;
            } else if !ok || depth <= 0.0 {
                removed.insert(f.id);
            }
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
