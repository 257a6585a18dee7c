//! Universal Transverse Mercator on WGS84 (KAIST Complex Urban gives its truth and GPS positions as
//! UTM easting/northing). Krüger's series to fourth order in the third flattening n (Karney 2011,
//! "Transverse Mercator with an accuracy of a few nanometres", eqs. 35-36): well below a millimetre
//! within a zone, which the round-trip and meridian-arc tests check.
use super::wgs84::{A, F};
use crate::geometry::{Mat3, Vec3};

const K0: f64 = 0.9996;
const FALSE_EASTING: f64 = 500_000.0;
const FALSE_NORTHING_SOUTH: f64 = 10_000_000.0;

/// A UTM zone: its number (1-60) and hemisphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UtmZone {
    pub number: u8,
    pub north: bool,
}

impl UtmZone {
    /// The standard zone of a point (no Norway/Svalbard exceptions: KAIST and the i2Nav data are far
    /// from them).
    pub fn of(lat_deg: f64, lon_deg: f64) -> Self {
        let number = (((lon_deg + 180.0) / 6.0).floor() as i64).rem_euclid(60) as u8 + 1;
        Self { number, north: lat_deg >= 0.0 }
    }

    fn central_meridian(&self) -> f64 {
        (self.number as f64 * 6.0 - 183.0).to_radians()
    }

    fn false_northing(&self) -> f64 {
        if self.north {
            0.0
        } else {
            FALSE_NORTHING_SOUTH
        }
    }
}

struct Series {
    /// Rectifying radius A of Karney's eq. 14.
    radius: f64,
    alpha: [f64; 4],
    beta: [f64; 4],
    delta: [f64; 4],
    /// 2 sqrt(n) / (1 + n), the eccentricity e.
    e: f64,
}

fn series() -> Series {
    let n = F / (2.0 - F);
    let (n2, n3, n4) = (n * n, n * n * n, n * n * n * n);
    Series {
        radius: A / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0),
        alpha: [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0 + 41.0 * n4 / 180.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0 + 557.0 * n4 / 1440.0,
            61.0 * n3 / 240.0 - 103.0 * n4 / 140.0,
            49561.0 * n4 / 161280.0,
        ],
        beta: [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0 - n4 / 360.0,
            n2 / 48.0 + n3 / 15.0 - 437.0 * n4 / 1440.0,
            17.0 * n3 / 480.0 - 37.0 * n4 / 840.0,
            4397.0 * n4 / 161280.0,
        ],
        delta: [
            2.0 * n - 2.0 * n2 / 3.0 - 2.0 * n3 + 116.0 * n4 / 45.0,
            7.0 * n2 / 3.0 - 8.0 * n3 / 5.0 - 227.0 * n4 / 45.0,
            56.0 * n3 / 15.0 - 136.0 * n4 / 35.0,
            4279.0 * n4 / 630.0,
        ],
        e: 2.0 * n.sqrt() / (1.0 + n),
    }
}

/// Latitude, longitude (rad) to easting, northing (m) in `zone`.
pub fn to_utm(lat: f64, lon: f64, zone: UtmZone) -> (f64, f64) {
    let s = series();
    let dl = lon - zone.central_meridian();
    let t = (lat.sin().atanh() - s.e * (s.e * lat.sin()).atanh()).sinh();
    let xi_p = t.atan2(dl.cos());
    let eta_p = (dl.sin() / (1.0 + t * t).sqrt()).atanh();
    let (mut xi, mut eta) = (xi_p, eta_p);
    for (j, a) in s.alpha.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi += a * (k * xi_p).sin() * (k * eta_p).cosh();
        eta += a * (k * xi_p).cos() * (k * eta_p).sinh();
    }
    (FALSE_EASTING + K0 * s.radius * eta, zone.false_northing() + K0 * s.radius * xi)
}

/// Easting, northing (m) in `zone` to latitude, longitude (rad).
pub fn from_utm(easting: f64, northing: f64, zone: UtmZone) -> (f64, f64) {
    let s = series();
    let xi = (northing - zone.false_northing()) / (K0 * s.radius);
    let eta = (easting - FALSE_EASTING) / (K0 * s.radius);
    let (mut xi_p, mut eta_p) = (xi, eta);
    for (j, b) in s.beta.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi_p -= b * (k * xi).sin() * (k * eta).cosh();
        eta_p -= b * (k * xi).cos() * (k * eta).sinh();
    }
    let chi = (xi_p.sin() / eta_p.cosh()).asin();
    let mut lat = chi;
    for (j, d) in s.delta.iter().enumerate() {
        lat += d * (2.0 * (j + 1) as f64 * chi).sin();
    }
    (lat, zone.central_meridian() + eta_p.sinh().atan2(xi_p.cos()))
}

/// `R_enu_grid`: vectors given on the UTM grid (easting, northing, up) at a point into its local
/// east-north-up frame. The two differ by the meridian convergence (about 1.2 deg in Seoul, 2 deg of
/// longitude off the central meridian), which a truth attitude must not keep.
pub fn r_enu_grid(lat: f64, lon: f64, zone: UtmZone) -> Mat3 {
    // Grid directions of true north and east by differencing the projection (1e-7 rad is ~0.6 m:
    // the convergence comes out to ~1e-9 rad).
    let h = 1e-7;
    let (e0, n0) = to_utm(lat, lon, zone);
    let (e1, n1) = to_utm(lat + h, lon, zone);
    let gamma = (e1 - e0).atan2(n1 - n0);
    // True north is turned by gamma clockwise from grid north (seen from above): an ENU vector is the
    // grid vector turned back by it about up.
    let (sg, cg) = gamma.sin_cos();
    Mat3::new(cg, -sg, 0.0, sg, cg, 0.0, 0.0, 0.0, 1.0)
}

/// `R_ned_enu`: ENU vectors into NED.
pub fn r_ned_enu() -> Mat3 {
    Mat3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// A grid vector (easting, northing, up) at a point as NED.
pub fn grid_to_ned(v: &Vec3, lat: f64, lon: f64, zone: UtmZone) -> Vec3 {
    r_ned_enu() * r_enu_grid(lat, lon, zone) * v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_meridian_gives_the_scaled_meridian_arc() {
        // On the central meridian easting is the false easting and northing k0 times the meridian arc
        // (WGS84 arc to 45 deg: 4 984 944.378 m).
        let zone = UtmZone::of(45.0, 9.0);
        let (e, n) = to_utm(45f64.to_radians(), 9f64.to_radians(), zone);
        assert_eq!(zone.number, 32);
        assert!((e - 500_000.0).abs() < 1e-6, "{e}");
        assert!((n - K0 * 4_984_944.378).abs() < 2e-3, "{n}");
    }

    #[test]
    fn round_trip_is_sub_millimetre_across_a_zone() {
        for &(lat, lon) in &[(37.4, 127.1), (36.37, 127.36), (-33.9, 151.2), (0.5, 2.9), (60.0, 5.5), (30.5, 114.3)] {
            let zone = UtmZone::of(lat, lon);
            let (e, n) = to_utm(f64::to_radians(lat), f64::to_radians(lon), zone);
            let (la, lo) = from_utm(e, n, zone);
            let err = ((la - lat.to_radians()).powi(2) + ((lo - lon.to_radians()) * lat.to_radians().cos()).powi(2)).sqrt() * A;
            assert!(err < 1e-4, "{lat} {lon}: {err} m");
        }
    }

    #[test]
    fn convergence_has_the_textbook_size_and_sign() {
        // Meridians converge on the pole, which the grid puts on the central meridian: west of it a
        // northward step moves east on the grid, by gamma ~ (lon0 - lon) sin(lat).
        let (lat, lon) = (37.5f64.to_radians(), 127.0f64.to_radians());
        let zone = UtmZone::of(37.5, 127.0);
        let r = r_enu_grid(lat, lon, zone);
        let north_in_grid = r.transpose() * Vec3::y();
        let gamma = north_in_grid.x.atan2(north_in_grid.y);
        let expected = (129.0f64 - 127.0).to_radians() * lat.sin();
        assert!((gamma - expected).abs() < 1e-4, "{gamma} vs {expected}");
        // The grid direction of a small northward step agrees with it.
        let (e0, n0) = to_utm(lat, lon, zone);
        let (e1, n1) = to_utm(lat + 1e-6, lon, zone);
        assert!(((e1 - e0).atan2(n1 - n0) - gamma).abs() < 1e-7);
    }
}
