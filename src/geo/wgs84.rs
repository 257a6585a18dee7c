//! WGS84 ellipsoid and geodetic <-> ECEF conversions.
use crate::geometry::{Mat3, Vec3};

pub const A: f64 = 6_378_137.0;
pub const F: f64 = 1.0 / 298.257_223_563;
pub const E2: f64 = F * (2.0 - F);
/// Earth rotation rate, rad/s.
pub const OMEGA_E: f64 = 7.292_115_0e-5;
/// Earth's gravitational constant GM, m^3/s^2.
pub const GM: f64 = 3.986_004_418e14;

/// Geodetic coordinates: latitude and longitude in radians, ellipsoidal height in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geodetic {
    pub lat: f64,
    pub lon: f64,
    pub h: f64,
}

impl Geodetic {
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, h: f64) -> Self {
        Self { lat: lat_deg.to_radians(), lon: lon_deg.to_radians(), h }
    }

    /// Prime-vertical radius of curvature N.
    pub fn rn(&self) -> f64 {
        A / (1.0 - E2 * self.lat.sin().powi(2)).sqrt()
    }

    pub fn to_ecef(&self) -> Vec3 {
        let n = self.rn();
        let (sl, cl) = self.lat.sin_cos();
        let (so, co) = self.lon.sin_cos();
        Vec3::new((n + self.h) * cl * co, (n + self.h) * cl * so, (n * (1.0 - E2) + self.h) * sl)
    }

    /// ECEF to geodetic by Bowring's iteration, converged to below 1e-12 rad everywhere off the poles'
    /// axis (where longitude is undefined and set to 0).
    pub fn from_ecef(e: &Vec3) -> Self {
        let p = (e.x * e.x + e.y * e.y).sqrt();
        let lon = if p > 1e-9 { e.y.atan2(e.x) } else { 0.0 };
        let mut lat = e.z.atan2(p * (1.0 - E2));
        let mut h = 0.0;
        for _ in 0..8 {
            let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
            // Well conditioned at every latitude, unlike p / cos(lat) - N near the poles.
            h = p * lat.cos() + e.z * lat.sin() - A * (1.0 - E2 * lat.sin().powi(2)).sqrt();
            let next = e.z.atan2(p * (1.0 - E2 * n / (n + h)));
            let done = (next - lat).abs() < 1e-13;
            lat = next;
            if done {
                break;
            }
        }
        Self { lat, lon, h }
    }

    /// `R_en`: rotates local NED vectors at this point into ECEF.
    pub fn r_en(&self) -> Mat3 {
        let (sl, cl) = self.lat.sin_cos();
        let (so, co) = self.lon.sin_cos();
        Mat3::new(-sl * co, -so, -cl * co, -sl * so, co, -cl * so, cl, 0.0, -sl)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ecef_round_trip() {
        for &(lat, lon, h) in &[(30.0, 114.0, 20.0), (-47.3, -8.5, 4500.0), (89.9, 10.0, -30.0)] {
            let g = Geodetic::from_degrees(lat, lon, h);
            let back = Geodetic::from_ecef(&g.to_ecef());
            assert!((back.lat - g.lat).abs() < 1e-12);
            assert!((back.lon - g.lon).abs() < 1e-12);
            assert!((back.h - g.h).abs() < 1e-6);
        }
    }

    #[test]
    fn ned_axes_are_orthonormal_and_down_is_inward() {
        let g = Geodetic::from_degrees(30.0, 114.0, 0.0);
        let r = g.r_en();
        assert!((r.transpose() * r - Mat3::identity()).norm() < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
        let down = r.column(2).into_owned();
        assert!(down.dot(&g.to_ecef()) < 0.0);
    }
}
