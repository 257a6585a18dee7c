//! What a GNSS fix must pass before it becomes a node: the input checks (finite, a positive std
//! below `gnssthreshold`, in time order, not thrown far ahead of the IMU, inside the configured use
//! span) and, once the INS runs, the jump test against the INS prediction. Every rejection is
//! counted; the chi-square reweighting after each solve is `gnss_outliers`.
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::imu::sanitize::MAX_BRIDGE_S;
use crate::measurements::GeodeticFix;

/// The gate's thresholds, SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct GnssGateOptions {
    /// A fix whose largest std is above this (m) is not used (IC-GVINS `gnssthreshold`).
    pub max_std_m: f64,
    /// A fix this far (m) from the INS prediction, with a std claiming far better, is a jump.
    pub jump_m: f64,
    /// A jump this soon (s) after the last consistent fix enters down-weighted; later it enters as
    /// it is (the prediction itself may have drifted).
    pub jump_window_s: f64,
    /// The chi-square threshold a down-weighted jump enters at (3 dof).
    pub chi2: f64,
    /// Fixes after this time (s, sensor clock) are not used (IC-GVINS `gnssoutagetime`).
    pub use_until_s: Option<f64>,
    /// Spans (s from the first IMU sample) whose fixes are not used (`gnss.outages`: a test switch).
    pub outages: Vec<(f64, f64)>,
}

pub struct GnssGate {
    opts: GnssGateOptions,
    last_fix_t: Option<f64>,
    /// The last fix that agreed with the INS prediction.
    last_consistent_fix_t: Option<f64>,
    /// The first IMU sample's time: the outages' zero.
    origin_t: Option<f64>,
}

impl GnssGate {
    pub fn new(opts: GnssGateOptions) -> Self {
        Self { opts, last_fix_t: None, last_consistent_fix_t: None, origin_t: None }
    }

    /// The first IMU sample's time (the first call counts).
    pub fn set_origin(&mut self, t: f64) {
        self.origin_t.get_or_insert(t);
    }

    /// Whether `t` falls in a configured outage (before the first IMU sample nothing is known: the
    /// replay holds fixes until the IMU reaches them, so this does not happen there).
    fn in_outage(&self, t: f64) -> bool {
        let Some(o) = self.origin_t else { return false };
        self.opts.outages.iter().any(|&(a, b)| (a..=b).contains(&(t - o)))
    }

    /// vins mode: no fix after `t` (s).
    pub fn use_until(&mut self, t: f64) {
        self.opts.use_until_s = Some(t);
    }

    /// The input checks, in the order a user reads the counts; `last_imu_t` is the newest IMU time.
    pub fn admit(&mut self, f: &GeodeticFix, last_imu_t: Option<f64>, anomalies: &mut Anomalies) -> bool {
        let vals = [f.t, f.pos.lat, f.pos.lon, f.pos.h, f.std_ned.x, f.std_ned.y, f.std_ned.z];
        if !vals.iter().all(|v| v.is_finite()) {
            anomalies.record(AnomalyKind::GnssNonFinite, || format!("GNSS fix at t={} has NaN/Inf; skipped", f.t));
            return false;
        }
        if f.std_ned.min() <= 0.0 {
            anomalies.record(AnomalyKind::GnssZeroStd, || format!("GNSS fix at t={} has a zero std; skipped", f.t));
            return false;
        }
        if f.std_ned.max() > self.opts.max_std_m {
            anomalies.record(AnomalyKind::GnssStdAboveThreshold, || {
                format!("GNSS fix at t={} has std {:.2} m > gnssthreshold {}; skipped", f.t, f.std_ned.max(), self.opts.max_std_m)
            });
            return false;
        }
        if let Some(imu_t) = last_imu_t.filter(|t| f.t > t + MAX_BRIDGE_S) {
            // Live, a fix thrown far ahead (a damaged stamp) would sit at the head of the queue and
            // make every later fix look like time going backwards.
            anomalies.record(AnomalyKind::GnssTimeJump, || {
                format!("GNSS fix at t={} is {:.1} s ahead of the IMU (a damaged stamp); skipped", f.t, f.t - imu_t)
            });
            return false;
        }
        if let Some(last) = self.last_fix_t {
            if f.t <= last {
                anomalies.record(AnomalyKind::GnssTimeBackwards, || format!("GNSS time {} is not after {}; skipped", f.t, last));
                return false;
            }
        }
        if self.opts.use_until_s.map(|u| f.t > u).unwrap_or(false) || self.in_outage(f.t) {
            return false;
        }
        self.last_fix_t = Some(f.t);
        true
    }

    /// The jump test of a fix `d` m from the INS-predicted antenna position: the std inflation it
    /// enters the window with (1: as it is).
    pub fn inflation(&mut self, t: f64, d: f64, std_max: f64, anomalies: &mut Anomalies) -> f64 {
        let mut inflation = 1.0;
        if d > self.opts.jump_m && d > 10.0 * std_max {
            let recent = self.last_consistent_fix_t.map(|last| t - last <= self.opts.jump_window_s).unwrap_or(false);
            if recent {
                // Enters at the chi-square threshold: too weak to drag the window along, and the
                // test after the solve gives it its weight back if the estimate comes to agree.
                inflation = d / (std_max * self.opts.chi2.sqrt());
                anomalies.record(AnomalyKind::GnssJump, || {
                    format!("GNSS fix at t={t} is {d:.1} m from the INS prediction (std {std_max:.2} m); down-weighted")
                });
            } else {
                anomalies.record(AnomalyKind::GnssJumpAfterGap, || {
                    format!(
                        "GNSS fix at t={t} is {d:.1} m from the INS prediction, {:.0} s after the last consistent fix; taken as it is",
                        self.last_consistent_fix_t.map(|last| t - last).unwrap_or(f64::INFINITY)
                    )
                });
            }
        }
        if inflation == 1.0 {
            self.last_consistent_fix_t = Some(t);
        }
        inflation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;
    use crate::geometry::Vec3;

    fn gate() -> GnssGate {
        GnssGate::new(GnssGateOptions {
            max_std_m: 20.0,
            jump_m: 10.0,
            jump_window_s: 5.0,
            chi2: 7.815,
            use_until_s: None,
            outages: vec![(2.0, 2.4)],
        })
    }

    fn fix(t: f64, std: f64) -> GeodeticFix {
        GeodeticFix { t, pos: Geodetic::from_degrees(30.0, 114.0, 20.0), std_ned: Vec3::repeat(std) }
    }

    #[test]
    fn input_checks_count_each_kind_and_keep_time_order() {
        let (mut g, mut a) = (gate(), Anomalies::quiet());
        assert!(g.admit(&fix(1.0, 0.02), Some(1.0), &mut a));
        assert!(!g.admit(&fix(1.0, 0.02), Some(1.0), &mut a), "same time twice");
        assert!(!g.admit(&fix(2.0, 0.0), Some(2.0), &mut a));
        assert!(!g.admit(&fix(2.0, 25.0), Some(2.0), &mut a));
        assert!(!g.admit(&fix(f64::NAN, 0.02), Some(2.0), &mut a));
        assert!(!g.admit(&fix(2.0 + MAX_BRIDGE_S + 1.0, 0.02), Some(2.0), &mut a));
        assert!(g.admit(&fix(2.0, 0.02), Some(2.0), &mut a), "a rejected fix does not move the clock");
        for k in [
            AnomalyKind::GnssTimeBackwards,
            AnomalyKind::GnssZeroStd,
            AnomalyKind::GnssStdAboveThreshold,
            AnomalyKind::GnssNonFinite,
            AnomalyKind::GnssTimeJump,
        ] {
            assert_eq!(a.count(k), 1, "{k:?}");
        }
        g.set_origin(0.5);
        // The outage is 2.0-2.4 s after the first IMU sample: 2.5-2.9 s on the clock.
        assert!(g.admit(&fix(2.2, 0.02), Some(2.2), &mut a), "before the outage");
        assert!(!g.admit(&fix(2.7, 0.02), Some(2.7), &mut a), "inside the outage: not used, not counted");
        assert!(g.admit(&fix(3.0, 0.02), Some(3.0), &mut a), "after the outage");
        g.use_until(3.2);
        assert!(!g.admit(&fix(3.3, 0.02), Some(3.3), &mut a), "after the use span: not used, not counted");
        assert_eq!(a.total(), 5);
    }

    #[test]
    fn a_jump_soon_after_a_consistent_fix_enters_at_the_chi2_threshold() {
        let (mut g, mut a) = (gate(), Anomalies::quiet());
        assert_eq!(g.inflation(1.0, 0.05, 0.02, &mut a), 1.0);
        let k = g.inflation(2.0, 50.0, 0.02, &mut a);
        // Whitened by the inflated std, the 50 m residual sits at sqrt(chi2).
        assert!((50.0 / (0.02 * k) - 7.815f64.sqrt()).abs() < 1e-9);
        assert_eq!(a.count(AnomalyKind::GnssJump), 1);
        // 10 s after the last consistent fix the INS may have drifted: taken as it is.
        assert_eq!(g.inflation(11.5, 50.0, 0.02, &mut a), 1.0);
        assert_eq!(a.count(AnomalyKind::GnssJumpAfterGap), 1);
    }
}
