//! Moving the estimate into another world frame (`x' = R x + t`): a start without GNSS entering the
//! GNSS frame. What a state becomes, and what each block of a prior is to the move; the window and
//! the history apply them.
use super::factors::WorldBlock;
use super::state::{Key, NodeId};
use crate::geometry::{Quat, Vec3};
use crate::imu::ins::EarthModel;
use crate::imu::NavState;
use std::collections::BTreeMap;

/// A move of the world frame, `x' = R x + t`, and the Earth model's change with it: the Earth rate
/// `w_ie` (world frame after the move) that the gyro bias held while the frame was not known, and
/// the gravity's change `dg` (W's measured gravity replaced by the world's normal gravity) that the
/// accelerometer bias held.
#[derive(Clone, Copy, Debug)]
pub struct WorldChange {
    pub r: Quat,
    pub t: Vec3,
    pub w_ie: Vec3,
    pub dg: Vec3,
}

impl WorldChange {
    /// A rigid move in the same Earth model (a drift taken out).
    pub fn rigid(r: Quat, t: Vec3) -> Self {
        Self { r, t, w_ie: Vec3::zeros(), dg: Vec3::zeros() }
    }

    /// A state after the move. The biases take what the old model held: the gyro's the Earth rate,
    /// the accelerometer's the gravity change (`R_wb (f - ba) + g` unchanged). Exact for the
    /// attitude the state has (the biases are body-frame constants, the Earth rate and gravity are
    /// not), as the levelling is.
    pub fn nav(&self, s: &NavState) -> NavState {
        let q_wb = self.r * s.q_wb;
        let q_bw = q_wb.inverse();
        NavState {
            p_wb: self.r * s.p_wb + self.t,
            q_wb,
            v_wb: self.r * s.v_wb,
            bg: s.bg - q_bw * self.w_ie,
            ba: s.ba + q_bw * self.dg,
            ..*s
        }
    }

    /// A state's bias changes, old minus new (gyro, accelerometer; body frame).
    pub fn bias_shift(&self, old: &NavState, moved: &NavState) -> (Vec3, Vec3) {
        (old.bg - moved.bg, old.ba - moved.ba)
    }
}

/// The gravity's change at the origin from one Earth model to another (world frame; zero when both
/// are the same frame's normal gravity).
pub fn gravity_change(from: &EarthModel, to: &EarthModel) -> Vec3 {
    to.gravity(&Vec3::zeros()) - from.gravity(&Vec3::zeros())
}

/// What a window key is to a move of the world (`shift`: each node's bias changes).
pub fn world_block(k: &Key, shift: &BTreeMap<NodeId, (Vec3, Vec3)>) -> WorldBlock {
    match k {
        Key::Pose(_) => WorldBlock::Pose,
        Key::SpeedBias(n) => {
            let (bg, ba) = shift.get(n).copied().unwrap_or_else(|| (Vec3::zeros(), Vec3::zeros()));
            WorldBlock::SpeedBias { bg, ba }
        }
        _ => WorldBlock::Other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::{Geodetic, LocalFrame};
    use crate::geometry::rot_z;

    /// The accelerometer bias takes the gravity change so that the acceleration a state's
    /// specific force gives stays what it was (level or tilted), and a W that had the world's own
    /// gravity changes nothing.
    #[test]
    fn gravity_change_goes_into_the_accelerometer_bias() {
        let frame = LocalFrame::new(Geodetic::from_degrees(47.4, 8.5, 450.0));
        let world = EarthModel::new(frame.clone(), true);
        let measured = EarthModel::unplaced(9.79);
        assert_eq!(gravity_change(&EarthModel { with_earth_rate: false, ..world.clone() }, &world), Vec3::zeros());
        let dg = gravity_change(&measured, &world);
        assert!((dg.z - (world.gravity_at_origin() - 9.79)).abs() < 1e-12 && dg.xy().norm() < 1e-12);
        let r = rot_z(0.7);
        let q = crate::geometry::exp_so3(&Vec3::new(0.2, -0.1, 1.3));
        let s = NavState {
            t: 1.0,
            p_wb: Vec3::new(1.0, 2.0, 3.0),
            q_wb: q,
            v_wb: Vec3::new(0.5, 0.0, -0.1),
            bg: Vec3::zeros(),
            ba: Vec3::new(0.01, -0.02, 0.03),
        };
        let change = WorldChange { r, t: Vec3::new(4.0, 5.0, 6.0), w_ie: Vec3::zeros(), dg };
        let m = change.nav(&s);
        let f = Vec3::new(0.3, -0.2, -9.7);
        // The acceleration in the old frame, rotated, is the acceleration in the new one.
        let a_old = s.q_wb * (f - s.ba) + measured.gravity(&Vec3::zeros());
        let a_new = m.q_wb * (f - m.ba) + world.gravity(&Vec3::zeros());
        assert!((r * a_old - a_new).norm() < 1e-12, "{:?}", r * a_old - a_new);
    }
}
