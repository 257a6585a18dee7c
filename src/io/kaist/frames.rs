//! KAIST's frames into ours. The vehicle frame is forward-left-up and every sensor is given by its
//! pose in it; our body frame is forward-right-down (IMU convention of IC-GVINS) with its origin at the
//! IMU, so the IMU needs no lever arm and the truth is the IMU's pose. The truth and the GPS come on
//! the UTM grid, whose north differs from true north by the meridian convergence: attitudes are turned
//! by it before they become local NED, then world NED at the origin.
use super::files::{Extrinsic, VehiclePose};
use crate::geo::utm::{from_utm, r_enu_grid, r_ned_enu, to_utm, UtmZone};
use crate::geo::{Geodetic, LocalFrame};
use crate::geometry::{Mat3, Quat, Vec3};

/// `R_bv`: vehicle (forward-left-up) vectors into the body frame (forward-right-down).
pub fn r_bv() -> Mat3 {
    Mat3::from_diagonal(&Vec3::new(1.0, -1.0, -1.0))
}

pub struct KaistFrames {
    /// The IMU's pose in the vehicle frame.
    pub imu: Extrinsic,
    pub zone: UtmZone,
    pub world: LocalFrame,
}

impl KaistFrames {
    /// `R_bi`: IMU-frame measurements into the body frame.
    pub fn r_bi(&self) -> Mat3 {
        r_bv() * self.imu.r
    }

    /// A sensor's pose in the body frame: `(R_bs, t_bs)` with P_b = R_bs P_s + t_bs.
    pub fn in_body(&self, s: &Extrinsic) -> (Mat3, Vec3) {
        (r_bv() * s.r, r_bv() * (s.t - self.imu.t))
    }

    /// `R_wg` at a point: UTM grid vectors into the world frame.
    fn r_wg(&self, g: &Geodetic) -> Mat3 {
        let p_w = self.world.to_world(g);
        self.world.r_wn(&p_w) * r_ned_enu() * r_enu_grid(g.lat, g.lon, self.zone)
    }

    /// The body (IMU) pose in the world frame from a vehicle pose on the grid; the grid's third axis is
    /// taken as ellipsoidal height, as the VRS receiver's altitude.
    pub fn body_pose(&self, v: &VehiclePose) -> (Vec3, Quat) {
        let p_gb = v.p_gv + v.r_gv * self.imu.t;
        let (lat, lon) = from_utm(p_gb.x, p_gb.y, self.zone);
        let g = Geodetic { lat, lon, h: p_gb.z };
        let r_wb = self.r_wg(&g) * v.r_gv * r_bv().transpose();
        (self.world.to_world(&g), Quat::from_matrix(&r_wb))
    }

    /// The inverse of `body_pose`: the vehicle pose on the grid whose body pose is `(p_wb, q_wb)`.
    pub fn vehicle_pose(&self, t: f64, p_wb: &Vec3, q_wb: &Quat) -> VehiclePose {
        let g = self.world.to_geodetic(p_wb);
        let (e, n) = to_utm(g.lat, g.lon, self.zone);
        let r_gv = self.r_wg(&g).transpose() * q_wb.to_rotation_matrix().into_inner() * r_bv();
        VehiclePose { t, r_gv, p_gv: Vec3::new(e, n, g.h) - r_gv * self.imu.t }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames() -> KaistFrames {
        let origin = Geodetic::from_degrees(37.40, 127.10, 60.0);
        KaistFrames {
            imu: Extrinsic { r: Mat3::identity(), t: Vec3::new(-0.07, 0.0, 1.7) },
            zone: UtmZone::of(37.40, 127.10),
            world: LocalFrame::new(origin),
        }
    }

    #[test]
    fn a_level_vehicle_heading_grid_north_points_the_body_x_axis_at_grid_north() {
        let f = frames();
        let (lat, lon) = (f.world.origin.lat, f.world.origin.lon);
        let (e, n) = to_utm(lat, lon, f.zone);
        // Vehicle x (forward) along grid north, y (left) along grid west, z up.
        let r_gv = Mat3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let v = VehiclePose { t: 0.0, r_gv, p_gv: Vec3::new(e, n, 60.0) - r_gv * f.imu.t };
        let (p, q) = f.body_pose(&v);
        assert!(p.norm() < 1e-3, "{p}");
        let fwd = q * Vec3::x();
        let down = q * Vec3::z();
        // West of the central meridian true north leans east on the grid, so grid north is west of
        // true north by the convergence: a heading of -gamma.
        let gamma = (129.0f64 - 127.10).to_radians() * lat.sin();
        assert!((fwd.y.atan2(fwd.x) + gamma).abs() < 1e-4, "heading {} vs {}", fwd.y.atan2(fwd.x), -gamma);
        assert!((down - Vec3::z()).norm() < 1e-6);
    }

    #[test]
    fn body_and_vehicle_poses_round_trip() {
        let f = frames();
        let p = Vec3::new(1200.0, -3400.0, -12.0);
        let q = Quat::from_euler_angles(0.02, -0.03, 2.1);
        let v = f.vehicle_pose(5.0, &p, &q);
        let (p2, q2) = f.body_pose(&v);
        assert!((p2 - p).norm() < 1e-4, "{}", (p2 - p).norm());
        assert!(q2.angle_to(&q) < 1e-9);
    }
}
