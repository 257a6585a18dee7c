//! Window nodes and the keys of their parameter blocks.
use super::factors::FeatureObs;
use crate::geometry::{quat_from_xyzw, quat_to_xyzw, vec3, Vec3};
use crate::imu::NavState;
use crate::solver::BlockKind;
use std::collections::BTreeMap;

pub type NodeId = u64;

/// A parameter block of the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    /// `[p_wb, q_wb]` of a node.
    Pose(NodeId),
    /// `[v_wb, bg, ba]` of a node.
    SpeedBias(NodeId),
    /// `[t_bc, q_bc]`: the camera-IMU extrinsic.
    Extrinsic,
    /// `td` (s): `t_imu = t_cam + td`.
    TimeOffset,
    /// `[t_10, q_10]`: a stereo pair's cam0-to-cam1 transform, `x_c1 = R_10 x_c0 + t_10`.
    Stereo,
    /// Inverse depth of a landmark in its anchor keyframe, by feature id.
    Landmark(u64),
    /// `[yaw, t_gw]`: the 4-DoF transform from the start frame W into the GNSS frame G while it is
    /// estimated (`x_G = Rz(yaw) x_W + t_gw`, seed 002's middle stage).
    FrameGw,
}

impl Key {
    pub fn kind(&self) -> BlockKind {
        match self {
            Key::Pose(_) | Key::Extrinsic | Key::Stereo => BlockKind::Pose,
            Key::SpeedBias(_) => BlockKind::Vector(9),
            Key::TimeOffset | Key::Landmark(_) => BlockKind::Vector(1),
            Key::FrameGw => BlockKind::Vector(4),
        }
    }
    pub fn node(&self) -> Option<NodeId> {
        match self {
            Key::Pose(n) | Key::SpeedBias(n) => Some(*n),
            _ => None,
        }
    }
}

/// A GNSS-RTK position of the antenna in the world frame, with its standard deviations along the world
/// (NED) axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssFix {
    pub t: f64,
    pub p_w: Vec3,
    pub std: Vec3,
}

/// A fix attached to a node, with the factor by which the chi-square test inflated its std.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssObservation {
    pub fix: GnssFix,
    pub inflation: f64,
    /// The inflation it entered with (1, or the jump test's). A fix that entered at 1 starts every
    /// solve from it, so the test judges it at an estimate it could pull; a flagged jump keeps what
    /// the last solve made of it (`SlidingWindow::optimize_with`).
    pub entry: f64,
}

impl GnssObservation {
    pub fn new(fix: GnssFix) -> Self {
        Self { fix, inflation: 1.0, entry: 1.0 }
    }
}

/// The features a keyframe (or an observation frame, used by one optimization only) saw, by id, and
/// the time offset the node's time was taken with.
#[derive(Clone, Debug)]
pub struct VisualFrame {
    pub keyframe: bool,
    pub obs: BTreeMap<u64, FeatureObs>,
}

#[derive(Clone, Debug)]
pub struct Node {
    pub id: NodeId,
    pub t: f64,
    pub pose: [f64; 7],
    pub sb: [f64; 9],
    pub gnss: Option<GnssObservation>,
    pub visual: Option<VisualFrame>,
}

impl Node {
    pub fn from_nav(id: NodeId, s: &NavState) -> Self {
        let mut pose = [0.0; 7];
        pose[..3].copy_from_slice(s.p_wb.as_slice());
        quat_to_xyzw(&s.q_wb, &mut pose[3..]);
        let mut sb = [0.0; 9];
        sb[..3].copy_from_slice(s.v_wb.as_slice());
        sb[3..6].copy_from_slice(s.bg.as_slice());
        sb[6..].copy_from_slice(s.ba.as_slice());
        Self { id, t: s.t, pose, sb, gnss: None, visual: None }
    }

    pub fn nav(&self) -> NavState {
        NavState {
            t: self.t,
            p_wb: vec3(&self.pose),
            q_wb: quat_from_xyzw(&self.pose[3..]),
            v_wb: vec3(&self.sb),
            bg: vec3(&self.sb[3..]),
            ba: vec3(&self.sb[6..]),
        }
    }

    pub fn bg(&self) -> Vec3 {
        vec3(&self.sb[3..])
    }
    pub fn ba(&self) -> Vec3 {
        vec3(&self.sb[6..])
    }
}
