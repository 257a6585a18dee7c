//! Normal gravity (Somigliana with the free-air height correction, WGS84 constants).
use super::wgs84::{A, E2, F, GM, OMEGA_E};

/// Standard gravity (m/s^2): the unit `g` of datasheets.
pub const G0: f64 = 9.80665;

/// Normal gravity magnitude (m/s^2) at geodetic latitude `lat` (rad) and height `h` (m). It includes
/// the centrifugal part, so it is the gravity an Earth-fixed frame sees.
pub fn normal_gravity(lat: f64, h: f64) -> f64 {
    const GAMMA_E: f64 = 9.780_325_335_9;
    const K: f64 = 0.001_931_852_652_41;
    let s2 = lat.sin().powi(2);
    let gamma0 = GAMMA_E * (1.0 + K * s2) / (1.0 - E2 * s2).sqrt();
    let m = OMEGA_E * OMEGA_E * A * A * (A * (1.0 - F)) / GM;
    gamma0 * (1.0 - 2.0 / A * (1.0 + F + m - 2.0 * F * s2) * h + 3.0 / (A * A) * h * h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // WGS84 equator and pole values, and the free-air gradient of about 3.086e-6 /s^2.
        assert!((normal_gravity(0.0, 0.0) - 9.780_325_3).abs() < 1e-6);
        assert!((normal_gravity(std::f64::consts::FRAC_PI_2, 0.0) - 9.832_184_9).abs() < 1e-6);
        let grad = (normal_gravity(0.5, 0.0) - normal_gravity(0.5, 1000.0)) / 1000.0;
        assert!((grad - 3.086e-6).abs() < 2e-8);
    }
}
