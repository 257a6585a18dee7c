//! Turns raw IMU readings (rates or increments, in sensor axes) into clean body-frame `ImuSample`s.
//! Non-finite or out-of-range readings, duplicates, time going backwards and stamps thrown more than
//! a minute ahead are skipped; gaps are bridged at the nominal rate with the rates held (what
//! IC-GVINS does by duplicating samples), so the INS never takes one giant step. Each case is
//! counted in `Anomalies`.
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
}

impl ImuSanitizer {
    pub fn new(r_bs: SensorToBody, rate_hz: f64) -> Self {
        Self { r_bs, nominal_dt: 1.0 / rate_hz, last_t: None, last_rates: None }
    }

    pub fn nominal_dt(&self) -> f64 {
        self.nominal_dt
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
        let (w0, f0) = self.last_rates.unwrap_or((w, f));
        self.last_t = Some(t);
        self.last_rates = Some((w, f));
        if dt <= GAP_FACTOR * self.nominal_dt {
            // Trapezoid between the two rate samples; increments are taken as they are.
            let (dth, dv) = if is_rate { (0.5 * (w0 + w) * dt, 0.5 * (f0 + f) * dt) } else { (w * dt, f * dt) };
            return vec![ImuSample::new(t, dt, dth, dv)];
        }
        anomalies.record(AnomalyKind::ImuGap, || format!("IMU gap of {dt:.3} s before t={t}; bridged with the rates held"));
        let n = (dt / self.nominal_dt).round().max(1.0) as usize;
        let step = dt / n as f64;
        (1..=n)
            .map(|k| {
                let tk = if k == n { t } else { last_t + step * k as f64 };
                ImuSample { gap: dt, ..ImuSample::new(tk, step, w * step, f * step) }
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
}
