//! Camera poses from INS body poses and the camera-IMU extrinsic (`P_b = R_bc P_c + t_bc`, IC-GVINS's
//! `q_b_c`, `t_b_c`).
use crate::geometry::{Quat, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extrinsic {
    pub q_bc: Quat,
    pub t_bc: Vec3,
}

impl Extrinsic {
    /// This camera's frame in `other`'s, `x_other = r x_this + t`, from both body extrinsics (a
    /// stereo pair's cam0 in cam1).
    pub fn in_camera(&self, other: &Extrinsic) -> (crate::geometry::Mat3, Vec3) {
        let (r_b0, r_b1) = (self.q_bc.to_rotation_matrix().into_inner(), other.q_bc.to_rotation_matrix().into_inner());
        (r_b1.transpose() * r_b0, r_b1.transpose() * (self.t_bc - other.t_bc))
    }
}

/// `q_wc`, `p_wc`: the camera frame (z forward, x right, y down) in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    pub q_wc: Quat,
    pub p_wc: Vec3,
}

impl CameraPose {
    pub fn from_body(q_wb: &Quat, p_wb: &Vec3, ex: &Extrinsic) -> Self {
        Self { q_wc: q_wb * ex.q_bc, p_wc: p_wb + q_wb * ex.t_bc }
    }

    pub fn to_camera(&self, p_w: &Vec3) -> Vec3 {
        self.q_wc.inverse() * (p_w - self.p_wc)
    }

    pub fn to_world(&self, p_c: &Vec3) -> Vec3 {
        self.q_wc * p_c + self.p_wc
    }

    /// `R_c2c1`: rotates vectors of camera frame `self` into camera frame `other`.
    pub fn rotation_to(&self, other: &CameraPose) -> Quat {
        other.q_wc.inverse() * self.q_wc
    }
}
