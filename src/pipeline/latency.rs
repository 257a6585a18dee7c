//! Live runs: how late each real-time pose is written after its IMU sample arrived. A pose later
//! than one IMU period means the output paused (the INS thread waited on something), which is what a
//! controller downstream feels. Bounded for hours of data: a histogram, not a list.
use super::summary::Latency;
use std::collections::VecDeque;
use std::time::Instant;

/// Histogram bin (ms) and range; later poses are kept one by one (they are rare, and the worst
/// one is reported exactly).
const BIN_MS: f64 = 0.05;
const BINS: usize = 4000;
/// Poses later than the histogram kept one by one; beyond, only counted (a quantile that falls
/// there is reported as the maximum, an upper bound).
const MAX_LATE: usize = 4096;
/// Samples awaiting their pose: more means the INS is far behind; the oldest are forgotten.
const MAX_PENDING: usize = 1 << 14;
/// The clean sample's time can differ from the raw stamp by rounding (the sanitizer's grid).
const SAME_T: f64 = 1e-6;

pub struct LatencyRecorder {
    pending: VecDeque<(f64, Instant)>,
    bins: Vec<u32>,
    late_ms: Vec<f64>,
    count: usize,
    max_ms: f64,
    max_t: f64,
    over_period: usize,
    period_ms: f64,
}

impl LatencyRecorder {
    pub fn new(imu_rate_hz: f64) -> Self {
        Self {
            pending: VecDeque::new(),
            bins: vec![0; BINS],
            late_ms: Vec::new(),
            count: 0,
            max_ms: 0.0,
            max_t: f64::NAN,
            over_period: 0,
            period_ms: 1e3 / imu_rate_hz,
        }
    }

    /// An IMU sample stamped `t` arrived at `at` (the subscriber's callback, the replay's schedule).
    pub fn arrived(&mut self, t: f64, at: Instant) {
        if !t.is_finite() {
            return;
        }
        if self.pending.len() >= MAX_PENDING {
            self.pending.pop_front();
        }
        self.pending.push_back((t, at));
    }

    /// The pose at `t` is written now.
    pub fn written(&mut self, t: f64, now: Instant) {
        while self.pending.front().is_some_and(|p| p.0 < t - SAME_T) {
            self.pending.pop_front();
        }
        // A pose between raw stamps (a bridged gap) became possible when the next sample came.
        let Some(&(_, at)) = self.pending.front() else { return };
        let ms = now.saturating_duration_since(at).as_secs_f64() * 1e3;
        self.count += 1;
        if ms > self.max_ms {
            (self.max_ms, self.max_t) = (ms, t);
        }
        if ms > self.period_ms {
            // The output paused: when, and by how much (with `-v`, beside what else happened then).
            self.over_period += 1;
            log::debug!("the pose at t={t:.3} was written {ms:.1} ms after its sample");
        }
        match ((ms / BIN_MS) as usize).min(BINS) {
            // Past `MAX_LATE` such poses only `count` and `max_ms` hear of one.
            BINS if self.late_ms.len() < MAX_LATE => self.late_ms.push(ms),
            BINS => {}
            b => self.bins[b] += 1,
        }
    }

    /// The quantile `q` (nearest rank), at the upper edge of its bin (within 0.05 ms).
    fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = (q * (self.count - 1) as f64).round() as usize;
        let mut seen = 0;
        for (b, &n) in self.bins.iter().enumerate() {
            seen += n as usize;
            if seen > rank {
                return Some((b + 1) as f64 * BIN_MS);
            }
        }
        let mut late = self.late_ms.clone();
        late.sort_by(f64::total_cmp);
        // Ranks past the kept ones: at most the maximum.
        Some(late.get(rank - seen).copied().unwrap_or(self.max_ms))
    }

    pub fn summary(&self) -> Option<Latency> {
        (self.count > 0).then(|| Latency {
            median: self.quantile(0.5),
            p95: self.quantile(0.95),
            max: Some(self.max_ms),
            max_t: Some(self.max_t),
            over_one_period: self.over_period,
            imu_period_ms: self.period_ms,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn lateness_is_measured_from_the_samples_arrival() {
        let t0 = Instant::now();
        let mut r = LatencyRecorder::new(200.0);
        for k in 0..100 {
            r.arrived(k as f64 * 0.005, t0 + Duration::from_millis(5 * k));
        }
        // Every pose 1 ms after its sample, except one written 30 ms late (the output paused).
        for k in 0..100u64 {
            let late = if k == 50 { 30 } else { 1 };
            r.written(k as f64 * 0.005, t0 + Duration::from_millis(5 * k + late));
        }
        let s = r.summary().expect("poses were written");
        assert_eq!(s.over_one_period, 1);
        assert!((s.max.unwrap_or(0.0) - 30.0).abs() < 1e-6);
        assert!((s.max_t.unwrap_or(0.0) - 0.25).abs() < 1e-9);
        let median = s.median.unwrap_or(0.0);
        assert!(median > 0.99 && median <= 1.05, "median {median}");
        assert!((s.imu_period_ms - 5.0).abs() < 1e-12);
    }

    #[test]
    fn very_late_poses_are_bounded_and_still_reported() {
        let t0 = Instant::now();
        let mut r = LatencyRecorder::new(200.0);
        let n = MAX_LATE + 100;
        for k in 0..n {
            r.arrived(k as f64, t0);
        }
        // Every pose 1 s late, the last 2 s: past the histogram, more than the list keeps.
        for k in 0..n {
            let late = if k + 1 == n { 2000 } else { 1000 };
            r.written(k as f64, t0 + Duration::from_millis(late));
        }
        assert_eq!(r.late_ms.len(), MAX_LATE);
        let s = r.summary().expect("poses were written");
        assert_eq!(s.over_one_period, n);
        assert!((s.median.unwrap_or(0.0) - 1000.0).abs() < 1e-6, "{:?}", s.median);
        // The 95th percentile falls among the kept ones; the max is exact.
        assert!((s.p95.unwrap_or(0.0) - 1000.0).abs() < 1e-6, "{:?}", s.p95);
        assert!((s.max.unwrap_or(0.0) - 2000.0).abs() < 1e-6);
    }

    #[test]
    fn pending_samples_are_bounded() {
        let t0 = Instant::now();
        let mut r = LatencyRecorder::new(200.0);
        for k in 0..(MAX_PENDING + 10) {
            r.arrived(k as f64, t0);
        }
        assert_eq!(r.pending.len(), MAX_PENDING);
        assert!(r.summary().is_none());
    }
}
