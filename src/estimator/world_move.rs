//! Moving the estimate into another world frame (`x' = R x + t`): a start without GNSS entering the
//! GNSS frame. What a state becomes, and what each block of a prior is to the move; the window and
//! the history apply them.
use super::factors::WorldBlock;
use super::state::{Key, NodeId};
use crate::geometry::{Quat, Vec3};
use crate::imu::NavState;
use std::collections::BTreeMap;

/// A state after the world frame moved by `x' = R x + t`, its gyro bias without the Earth rate
/// `w_ie` (world frame after the move) that it held while the frame was not known.
pub fn move_nav(s: &NavState, r: &Quat, t: &Vec3, w_ie: &Vec3) -> NavState {
    let q_wb = r * s.q_wb;
    NavState { p_wb: r * s.p_wb + t, q_wb, v_wb: r * s.v_wb, bg: s.bg - q_wb.inverse() * w_ie, ..*s }
}

/// What a window key is to a move of the world (`shift`: each node's gyro bias change).
pub fn world_block(k: &Key, shift: &BTreeMap<NodeId, Vec3>) -> WorldBlock {
    match k {
        Key::Pose(_) => WorldBlock::Pose,
        Key::SpeedBias(n) => WorldBlock::SpeedBias(shift.get(n).copied().unwrap_or_else(Vec3::zeros)),
        _ => WorldBlock::Other,
    }
}
