//! The world frame: local NED fixed to the Earth at a geodetic origin. Gravity and the Earth rate are
//! expressed in it; because it is Earth-fixed there is no transport rate, as in eq. (1) of the paper.
use super::gravity::normal_gravity;
use super::wgs84::{Geodetic, OMEGA_E};
use crate::geometry::{Mat3, Vec3};

#[derive(Clone, Debug)]
pub struct LocalFrame {
    pub origin: Geodetic,
    origin_ecef: Vec3,
    /// `R_ew`: world (NED at the origin) to ECEF.
    r_ew: Mat3,
}

impl LocalFrame {
    pub fn new(origin: Geodetic) -> Self {
        Self { origin, origin_ecef: origin.to_ecef(), r_ew: origin.r_en() }
    }

    /// Geodetic point to world-frame position (m, NED at the origin).
    pub fn to_world(&self, g: &Geodetic) -> Vec3 {
        self.r_ew.transpose() * (g.to_ecef() - self.origin_ecef)
    }

    pub fn to_geodetic(&self, p_w: &Vec3) -> Geodetic {
        Geodetic::from_ecef(&(self.origin_ecef + self.r_ew * p_w))
    }

    /// `R_wn`: the local NED frame at world position `p_w` into the world frame (it differs from identity
    /// by the angle the Earth's curvature turns the vertical, 1 mrad per 6.4 km).
    pub fn r_wn(&self, p_w: &Vec3) -> Mat3 {
        self.r_ew.transpose() * self.to_geodetic(p_w).r_en()
    }

    /// Earth rotation rate in the world frame, rad/s.
    pub fn earth_rate(&self) -> Vec3 {
        let (s, c) = self.origin.lat.sin_cos();
        Vec3::new(OMEGA_E * c, 0.0, -OMEGA_E * s)
    }

    /// Gravity (gravitation plus centrifugal) in the world frame at world position `p_w`: normal gravity
    /// along the local down there, which is tilted from the origin's down away from the origin.
    pub fn gravity(&self, p_w: &Vec3) -> Vec3 {
        let g = self.to_geodetic(p_w);
        let down_w = self.r_ew.transpose() * g.r_en().column(2);
        down_w * normal_gravity(g.lat, g.h)
    }

    /// Velocity in the world frame to local NED at world position `p_w`.
    pub fn velocity_ned(&self, p_w: &Vec3, v_w: &Vec3) -> Vec3 {
        self.r_wn(p_w).transpose() * v_w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_round_trip_and_gravity_direction() {
        let f = LocalFrame::new(Geodetic::from_degrees(30.0, 114.0, 50.0));
        let p = Vec3::new(1200.0, -800.0, -30.0);
        let back = f.to_world(&f.to_geodetic(&p));
        assert!((back - p).norm() < 1e-8);
        let g0 = f.gravity(&Vec3::zeros());
        assert!(g0.x.abs() < 1e-12 && g0.y.abs() < 1e-12 && g0.z > 9.79);
        // 1.2 km north the vertical has turned by ~1.2e3 / 6.37e6 rad towards the south.
        let g = f.gravity(&Vec3::new(1200.0, 0.0, 0.0));
        assert!((g.x / g.z + 1200.0 / 6.36e6).abs() < 3e-6);
    }
}
