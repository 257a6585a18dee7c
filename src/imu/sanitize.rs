//! Turns raw IMU readings (rates or increments, in sensor axes) into clean body-frame `ImuSample`s.
//! Non-finite or out-of-range readings, duplicates, time going backwards and stamps thrown more than
//! a minute ahead are skipped; gaps are bridged at the nominal rate with the rates interpolated
//! between the readings at the gap's ends (IC-GVINS duplicates the last sample), so the INS never
//! takes one giant step. Each case is counted in `Anomalies`.
use super::sample::{ImuSample, SensorToBody};
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geometry::Vec3;

use crate::measurements::RawImu;

/// Beyond these a MEMS reading is a glitch, not motion (2000 deg/s, 50 g).
const MAX_RATE: f64 = 35.0;
const MAX_ACCEL: f64 = 490.0;
/// An interval longer than this many nominal periods is a gap (IC-GVINS: 1.5).
const GAP_FACTOR: f64 = 1.5;
/// The longest gap bridged (s). A reading further ahead is a damaged stamp (a bit flip gave one 3e9 s
/// ahead, whose bridge would have allocated 45 TB): skipped like time going backwards; an IMU that
/// really went silent this long left nothing an INS could bridge.
pub const MAX_BRIDGE_S: f64 = 60.0;

pub struct ImuSanitizer {
    r_bs: SensorToBody,
    nominal_dt: f64,
    last_t: Option<f64>,
    last_rates: Option<(Vec3, Vec3)>,
    /// The first intervals of the data, to check the configured rate against (then None).
    first_intervals: Option<Vec<f64>>,
}

/// Intervals of the data the configured rate is checked against.
const RATE_CHECK_SAMPLES: usize = 20;

impl ImuSanitizer {
    pub fn new(r_bs: SensorToBody, rate_hz: f64) -> Self {
        Self { r_bs, nominal_dt: 1.0 / rate_hz, last_t: None, last_rates: None, first_intervals: Some(Vec::new()) }
    }

    pub fn nominal_dt(&self) -> f64 {
        self.nominal_dt
    }

    /// The configured rate against the first intervals of the data: more than a factor of two off
    /// (a wrong `imudatarate`), the data's median interval is taken instead, logged and counted;
    /// bridging every interval as a gap at a rate far above the data's would ask for thousands of
    /// samples per reading.
    fn check_rate(&mut self, dt: f64, anomalies: &mut Anomalies) {
        let Some(seen) = self.first_intervals.as_mut() else { return };
        seen.push(dt);
        if seen.len() < RATE_CHECK_SAMPLES {
            return;
        }
        seen.sort_by(f64::total_cmp);
        let median = seen[seen.len() / 2];
        self.first_intervals = None;
        if median > 2.0 * self.nominal_dt || median < 0.5 * self.nominal_dt {
            let configured = 1.0 / self.nominal_dt;
            anomalies.record(AnomalyKind::ImuRateMismatch, || {
                format!("the IMU data comes at {:.1} Hz, the config says imudatarate {configured}; the data's rate is used", 1.0 / median)
            });
            self.nominal_dt = median;
        }
    }

    /// Feeds one reading; returns the samples it completes (none, one, or several across a gap).
    pub fn push(&mut self, raw: &RawImu, anomalies: &mut Anomalies) -> Vec<ImuSample> {
        let t = raw.t();
        let (a, b, is_rate) = match *raw {
            RawImu::Rate { gyro, accel, .. } => (gyro, accel, true),
            RawImu::Increment { dtheta, dvel, .. } => (dtheta, dvel, false),
        };
        if !t.is_finite() || !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
            anomalies.record(AnomalyKind::ImuNonFinite, || format!("IMU reading at t={t} has NaN/Inf; skipped"));
            return Vec::new();
        }
        // Rates of this reading, in body axes.
        let (w, f) = if is_rate {
            (self.r_bs.apply(&a), self.r_bs.apply(&b))
        } else {
            let dt = self.last_t.map(|l| t - l).filter(|d| *d > 0.0 && *d <= GAP_FACTOR * self.nominal_dt).unwrap_or(self.nominal_dt);
            (self.r_bs.apply(&a) / dt, self.r_bs.apply(&b) / dt)
        };
        if w.amax() > MAX_RATE || f.amax() > MAX_ACCEL {
            anomalies.record(AnomalyKind::ImuOutOfRange, || {
                format!("IMU reading at t={t} out of range (|w|={:.1} rad/s, |f|={:.1} m/s^2); skipped", w.amax(), f.amax())
            });
            return Vec::new();
        }
        let Some(last_t) = self.last_t else {
            self.last_t = Some(t);
            self.last_rates = Some((w, f));
            if is_rate {
                return Vec::new();
            }
            let dt = self.nominal_dt;
            return vec![ImuSample::new(t, dt, w * dt, f * dt)];
        };
        if t == last_t {
            anomalies.record(AnomalyKind::ImuDuplicate, || format!("IMU reading repeats t={t}; skipped"));
            return Vec::new();
        }
        if t < last_t {
            anomalies.record(AnomalyKind::ImuTimeBackwards, || format!("IMU time goes back from {last_t} to {t}; skipped"));
            return Vec::new();
        }
        if t - last_t > MAX_BRIDGE_S {
            anomalies.record(AnomalyKind::ImuTimeJump, || {
                format!(
                    "IMU time jumps {:.1} s ahead, from {last_t} to {t} (more than {MAX_BRIDGE_S} s: a damaged stamp); skipped",
                    t - last_t
                )
            });
            return Vec::new();
        }
        let dt = t - last_t;
        self.check_rate(dt, anomalies);
        let (w0, f0) = self.last_rates.unwrap_or((w, f));
        self.last_t = Some(t);
        self.last_rates = Some((w, f));
        if dt <= GAP_FACTOR * self.nominal_dt {
            // Trapezoid between the two rate samples; increments are taken as they are.
            let (dth, dv) = if is_rate { (0.5 * (w0 + w) * dt, 0.5 * (f0 + f) * dt) } else { (w * dt, f * dt) };
            return vec![ImuSample::new(t, dt, dth, dv)];
        }
        anomalies.record(AnomalyKind::ImuGap, || format!("IMU gap of {dt:.3} s before t={t}; bridged between the readings at its ends"));
        let n = (dt / self.nominal_dt).round().max(1.0) as usize;
        let step = dt / n as f64;
        // The rates go linearly from the reading before the gap to the one after it (the mean of
        // the random walks the preintegration's gap noise models), each sample at its midpoint.
        (1..=n)
            .map(|k| {
                let tk = if k == n { t } else { last_t + step * k as f64 };
                let a = (k as f64 - 0.5) / n as f64;
                let (wk, fk) = (w0 + (w - w0) * a, f0 + (f - f0) * a);
                ImuSample { gap: dt, ..ImuSample::new(tk, step, wk * step, fk * step) }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Mat3;

    fn rate(t: f64) -> RawImu {
        RawImu::Rate { t, gyro: Vec3::new(0.01, 0.0, 0.0), accel: Vec3::new(0.0, 0.0, -9.8) }
    }

    #[test]
    fn bad_readings_are_counted_not_fatal() {
        let mut s = ImuSanitizer::new(SensorToBody(Mat3::identity()), 100.0);
        let mut an = Anomalies::quiet();
        let mut out = Vec::new();
        out.extend(s.push(&rate(0.00), &mut an));
        out.extend(s.push(&rate(0.01), &mut an));
        out.extend(s.push(&RawImu::Rate { t: 0.02, gyro: Vec3::new(f64::NAN, 0.0, 0.0), accel: Vec3::zeros() }, &mut an));
        out.extend(s.push(&rate(0.005), &mut an));
        out.extend(s.push(&rate(0.01), &mut an));
        out.extend(s.push(&rate(2.01), &mut an));
        // A stamp thrown far ahead (a damaged message) is skipped, not bridged; the stream goes on.
        out.extend(s.push(&rate(3.1e9), &mut an));
        out.extend(s.push(&rate(2.02), &mut an));
        assert_eq!(an.count(AnomalyKind::ImuTimeJump), 1);
        assert_eq!(an.count(AnomalyKind::ImuNonFinite), 1);
        assert_eq!(an.count(AnomalyKind::ImuTimeBackwards), 1);
        assert_eq!(an.count(AnomalyKind::ImuDuplicate), 1);
        assert_eq!(an.count(AnomalyKind::ImuGap), 1);
        // One real interval, 200 bridged steps of 10 ms across the 2 s gap, one after the jump.
        assert_eq!(out.len(), 202);
        assert!((out.last().unwrap().t - 2.02).abs() < 1e-12);
        let total: f64 = out.iter().map(|x| x.dt).sum();
        assert!((total - 2.02).abs() < 1e-9);
    }

    #[test]
    fn a_gap_is_bridged_between_the_readings_at_its_ends() {
        // 100 Hz; 0.1 s without a reading while the rate about z goes from 0.2 to 0.6 rad/s.
        let mut s = ImuSanitizer::new(SensorToBody(Mat3::identity()), 100.0);
        let mut an = Anomalies::quiet();
        let at = |t: f64, wz: f64| RawImu::Rate { t, gyro: Vec3::new(0.0, 0.0, wz), accel: Vec3::new(0.0, 0.0, -9.8) };
        s.push(&at(0.00, 0.2), &mut an);
        s.push(&at(0.01, 0.2), &mut an);
        let out = s.push(&at(0.11, 0.6), &mut an);
        assert_eq!(an.count(AnomalyKind::ImuGap), 1);
        assert_eq!(out.len(), 10);
        assert!(out.iter().all(|x| x.gap == 0.1));
        // Each sample's rate at its midpoint of the straight line between the two readings.
        for (k, x) in out.iter().enumerate() {
            let want = 0.2 + 0.4 * (k as f64 + 0.5) / 10.0;
            assert!((x.dtheta.z / x.dt - want).abs() < 1e-12, "sample {k}: {} against {want}", x.dtheta.z / x.dt);
        }
        // The angle over the gap is the trapezoid's, not the later reading's held (0.06 rad).
        let angle: f64 = out.iter().map(|x| x.dtheta.z).sum();
        assert!((angle - 0.04).abs() < 1e-12, "{angle}");
    }

    #[test]
    fn a_wrong_configured_rate_gives_way_to_the_data() {
        // 200 Hz data, the config saying 10 kHz: every interval would be a gap of 50 samples.
        let mut san = ImuSanitizer::new(SensorToBody(Mat3::identity()), 10_000.0);
        let mut an = Anomalies::quiet();
        let mut out = 0;
        for k in 0..400 {
            let raw = RawImu::Rate { t: k as f64 * 0.005, gyro: Vec3::zeros(), accel: Vec3::new(0.0, 0.0, -9.8) };
            out += san.push(&raw, &mut an).len();
        }
        assert_eq!(an.count(AnomalyKind::ImuRateMismatch), 1);
        assert!((san.nominal_dt() - 0.005).abs() < 1e-12);
        // The first 19 intervals were bridged at 10 kHz (50 samples each), the rest one each.
        assert_eq!(out, 19 * 50 + 380);
    }
}
