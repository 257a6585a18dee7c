//! The strapdown step shared by the INS and the preintegration: the rotation vector and the velocity
//! increment of one IMU interval in the frame of the body at the interval's start, with the two-sample
//! coning and sculling corrections (Savage), which need the previous interval.
use crate::geometry::Vec3;

#[derive(Clone, Copy, Debug)]
pub struct CompensatedIncrement {
    /// Rotation vector from b(k-1) to b(k).
    pub phi: Vec3,
    /// Velocity increment in b(k-1), with the rotation and sculling terms.
    pub dv: Vec3,
}

/// `prev` are the previous interval's bias-corrected increments scaled to this interval's length
/// (see `scale_previous`), or `None` at the start of a stream.
pub fn compensate(prev: Option<(Vec3, Vec3)>, dtheta: &Vec3, dvel: &Vec3) -> CompensatedIncrement {
    let rot = 0.5 * dtheta.cross(dvel);
    match prev {
        Some((pth, pdv)) => {
            CompensatedIncrement { phi: dtheta + pth.cross(dtheta) / 12.0, dv: dvel + rot + (pth.cross(dvel) + pdv.cross(dtheta)) / 12.0 }
        }
        None => CompensatedIncrement { phi: *dtheta, dv: dvel + rot },
    }
}

/// The previous interval's increments rescaled to an interval of `dt`: the two-sample formulas assume
/// equal intervals, and intervals split at a node time are shorter.
pub fn scale_previous(prev_dtheta: &Vec3, prev_dvel: &Vec3, prev_dt: f64, dt: f64) -> Option<(Vec3, Vec3)> {
    if prev_dt <= 0.0 || dt <= 0.0 {
        return None;
    }
    let s = dt / prev_dt;
    Some((prev_dtheta * s, prev_dvel * s))
}
