//! GNSS-RTK as a receiver reports it: the antenna position (lever arm applied) at a fixed rate;
//! fixed solutions with white noise plus a slowly varying multipath part (2 cm / 4 cm horizontal /
//! vertical in total, reported honestly); degraded zones with float solutions (0.3-1 m) and multipath
//! outliers (2-50 m) whose reported std is too small; outages by time or by region; jumps of a given
//! size that still claim a fixed solution.
use super::motion::Motion;
use super::noise::{GaussMarkov, Noise};
use crate::geo::LocalFrame;
use crate::geometry::Vec3;
use crate::measurements::GeodeticFix;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Zone {
    /// Time interval [t0, t1) s from the start, or a horizontal box [n0, e0, n1, e1] in metres.
    #[serde(default)]
    pub time: Option<[f64; 2]>,
    #[serde(default)]
    pub region: Option<[f64; 4]>,
    pub kind: ZoneKind,
    /// For `jump`: how far (m, horizontal) the fixes are off.
    #[serde(default)]
    pub offset_m: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum ZoneKind {
    /// No solution at all (a corridor, a tunnel).
    Outage,
    /// Float solutions, honest std between 0.3 and 1 m; with `outlier_rate` of multipath jumps.
    Degraded,
    /// Fixes `offset_m` off in one horizontal direction while claiming the fixed solution's std
    /// (a wrong ambiguity fix): the worst outlier, one the reported std does not betray.
    Jump,
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GnssModel {
    #[serde(default = "d_rate")]
    pub rate_hz: f64,
    #[serde(default = "d_h")]
    pub std_h: f64,
    #[serde(default = "d_v")]
    pub std_v: f64,
    /// Fraction of fixes in degraded zones that are multipath outliers.
    #[serde(default = "d_outliers")]
    pub outlier_rate: f64,
    #[serde(default)]
    pub zones: Vec<Zone>,
    /// Share of the fixed-solution variance that varies slowly (multipath, correlation time 30 s);
    /// 0 gives white noise, as a position sensor simulated from truth (the seed 002 EuRoC set-up).
    #[serde(default = "d_multipath")]
    pub multipath_share: f64,
    /// Time of the first fix after the start (s): receivers fix on their own clock's whole seconds,
    /// which need not fall on a camera frame.
    #[serde(default)]
    pub phase_s: f64,
}

fn d_multipath() -> f64 {
    0.5
}

fn d_rate() -> f64 {
    1.0
}
fn d_h() -> f64 {
    0.02
}
fn d_v() -> f64 {
    0.04
}
fn d_outliers() -> f64 {
    0.1
}

impl Default for GnssModel {
    fn default() -> Self {
        Self {
            rate_hz: d_rate(),
            std_h: d_h(),
            std_v: d_v(),
            outlier_rate: d_outliers(),
            zones: Vec::new(),
            multipath_share: d_multipath(),
            phase_s: 0.0,
        }
    }
}

/// Correlation time of the multipath part of a fixed solution's error, s.
const MULTIPATH_TAU: f64 = 30.0;

impl GnssModel {
    fn zone_at(&self, t_rel: f64, p: &Vec3) -> Option<&Zone> {
        self.zones.iter().find(|z| {
            let in_time = z.time.map(|[a, b]| t_rel >= a && t_rel < b).unwrap_or(true);
            let in_region = z
                .region
                .map(|[n0, e0, n1, e1]| p.x >= n0.min(n1) && p.x <= n0.max(n1) && p.y >= e0.min(e1) && p.y <= e0.max(e1))
                .unwrap_or(true);
            in_time && in_region && (z.time.is_some() || z.region.is_some())
        })
    }

    /// The fixes over the motion, and for each whether it is an outlier (for evaluation only).
    pub fn generate(&self, motion: &dyn Motion, frame: &LocalFrame, lever_b: &Vec3, seed: u64) -> Vec<(GeodeticFix, bool)> {
        let mut noise = Noise::new(seed);
        let share = self.multipath_share.clamp(0.0, 1.0);
        let white = |s: f64| s * (1.0 - share).sqrt();
        let mut mp_h = GaussMarkov::new(self.std_h * share.sqrt(), MULTIPATH_TAU, &mut noise);
        let mut mp_v = GaussMarkov::new(self.std_v * share.sqrt(), MULTIPATH_TAU, &mut noise);
        let dt = 1.0 / self.rate_hz;
        let t_first = motion.start() + self.phase_s.rem_euclid(dt);
        let n = ((motion.end() - t_first) / dt).floor().max(0.0) as usize;
        let mut out = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let t = t_first + k as f64 * dt;
            let (p, _, _, q) = motion.state(t);
            let ant = p + q * lever_b;
            let h = mp_h.step(dt, &mut noise);
            let v = mp_v.step(dt, &mut noise);
            let fixed = |noise: &mut Noise| {
                Vec3::new(
                    h.x + noise.gauss() * white(self.std_h),
                    h.y + noise.gauss() * white(self.std_h),
                    v.z + noise.gauss() * white(self.std_v),
                )
            };
            let (err, std, outlier) = match self.zone_at(t - motion.start(), &ant).map(|z| (z.kind, z.offset_m)) {
                Some((ZoneKind::Outage, _)) => continue,
                Some((ZoneKind::Jump, offset)) => {
                    let dir = Vec3::new(1.0, 1.0, 0.0).normalize();
                    (fixed(&mut noise) + dir * offset, Vec3::new(self.std_h, self.std_h, self.std_v), true)
                }
                Some((ZoneKind::Degraded, _)) => {
                    if noise.chance(self.outlier_rate) {
                        // Multipath: metres off, but the receiver still claims decimetres.
                        let mag = noise.uniform(2.0, 50.0);
                        let dir = noise.gauss3(1.0).normalize();
                        (dir * mag, Vec3::new(0.3, 0.3, 0.6), true)
                    } else {
                        let s = noise.uniform(0.3, 1.0);
                        (noise.gauss3(s), Vec3::new(s, s, 2.0 * s), false)
                    }
                }
                None => (fixed(&mut noise), Vec3::new(self.std_h, self.std_h, self.std_v), false),
            };
            out.push((GeodeticFix { t, pos: frame.to_geodetic(&(ant + err)), std_ned: std }, outlier));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;
    use crate::sim::motion::LandVehicle;
    use crate::sim::spline::CubicBSpline;

    #[test]
    fn fixed_errors_match_their_std_and_zones_apply() {
        let ctrl: Vec<Vec3> = (0..400).map(|k| Vec3::new(k as f64 * 2.0, 0.0, 0.0)).collect();
        let motion = LandVehicle::new(CubicBSpline::new(0.0, 1.0, ctrl).unwrap(), 0.0);
        let frame = LocalFrame::new(Geodetic::from_degrees(30.0, 114.0, 20.0));
        let lever = Vec3::new(0.5, 0.0, -1.0);
        let model = GnssModel {
            zones: vec![
                Zone { time: Some([100.0, 130.0]), region: None, kind: ZoneKind::Outage, offset_m: 0.0 },
                Zone { time: None, region: Some([500.0, -10.0, 600.0, 10.0]), kind: ZoneKind::Degraded, offset_m: 0.0 },
                Zone { time: Some([320.0, 323.0]), region: None, kind: ZoneKind::Jump, offset_m: 50.0 },
            ],
            phase_s: 0.25,
            ..GnssModel::default()
        };
        let fixes = model.generate(&motion, &frame, &lever, 3);
        assert!(fixes.iter().all(|(f, _)| !(100.0..130.0).contains(&f.t)));
        // Fixes on the receiver's own phase, not the motion's start.
        assert!(fixes.iter().all(|(f, _)| ((f.t - 0.25).rem_euclid(1.0)).min(1.0 - (f.t - 0.25).rem_euclid(1.0)) < 1e-9));
        let (mut s2, mut n) = (0.0, 0.0);
        for (f, outlier) in &fixes {
            let (p, _, _, q) = motion.state(f.t);
            let e = frame.to_world(&f.pos) - (p + q * lever);
            let degraded = (500.0..=600.0).contains(&(p.x + 0.5));
            if (320.0..323.0).contains(&f.t) {
                // A jump claims a fixed solution's std.
                assert!(*outlier && (e.xy().norm() - 50.0).abs() < 0.2 && f.std_ned.x < 0.05, "{e}");
            } else if !degraded {
                s2 += e.x * e.x;
                n += 1.0;
                assert!(!outlier);
            }
        }
        let std_n = (s2 / n).sqrt();
        assert!((0.01..0.035).contains(&std_n), "fixed north std {std_n}");
        assert!(fixes.iter().any(|(f, _)| f.std_ned.x >= 0.3), "the degraded zone gives float solutions");
    }
}
