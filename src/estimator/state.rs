//! Window nodes and the keys of their parameter blocks.
use crate::geometry::{quat_from_xyzw, quat_to_xyzw, vec3, Vec3};
use crate::imu::NavState;
use crate::solver::BlockKind;

pub type NodeId = u64;

/// A parameter block of the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    /// `[p_wb, q_wb]` of a node.
    Pose(NodeId),
    /// `[v_wb, bg, ba]` of a node.
    SpeedBias(NodeId),
}

impl Key {
    pub fn kind(&self) -> BlockKind {
        match self {
            Key::Pose(_) => BlockKind::Pose,
            Key::SpeedBias(_) => BlockKind::Vector(9),
        }
    }
    pub fn node(&self) -> NodeId {
        match self {
            Key::Pose(n) | Key::SpeedBias(n) => *n,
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
}

#[derive(Clone, Debug)]
pub struct Node {
    pub id: NodeId,
    pub t: f64,
    pub pose: [f64; 7],
    pub sb: [f64; 9],
    pub gnss: Option<GnssObservation>,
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
        Self { id, t: s.t, pose, sb, gnss: None }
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
