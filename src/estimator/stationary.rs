//! The stationary period before a motion: the zero-velocity detector over the IMU rates, the sums the
//! levelling averages, and where a slow motion that the detector let in began.
use crate::geometry::Vec3;
use crate::imu::{ImuErrorModel, ImuSample};
use std::collections::VecDeque;

/// Sliding zero-velocity detector over the IMU rates.
pub(super) struct StaticDetector {
    pub(super) window: f64,
    pub(super) samples: VecDeque<ImuSample>,
}

impl StaticDetector {
    pub(super) fn push(&mut self, s: &ImuSample) {
        self.samples.push_back(*s);
        while self.samples.front().map(|f| s.t - f.t > self.window).unwrap_or(false) {
            self.samples.pop_front();
        }
    }

    pub(super) fn full(&self) -> bool {
        match (self.samples.front(), self.samples.back()) {
            (Some(a), Some(b)) => b.t - (a.t - a.dt) >= 0.95 * self.window,
            _ => false,
        }
    }

    pub(super) fn stds(&self) -> (f64, f64) {
        let n = self.samples.len().max(1) as f64;
        let (mut mw, mut mf) = (Vec3::zeros(), Vec3::zeros());
        for s in &self.samples {
            mw += s.gyro_rate();
            mf += s.specific_force();
        }
        mw /= n;
        mf /= n;
        let (mut vw, mut vf) = (Vec3::zeros(), Vec3::zeros());
        for s in &self.samples {
            vw += (s.gyro_rate() - mw).map(|x| x * x);
            vf += (s.specific_force() - mf).map(|x| x * x);
        }
        ((vw / n).map(f64::sqrt).amax(), (vf / n).map(f64::sqrt).amax())
    }
}

/// Sums over the stationary period.
#[derive(Default, Clone)]
pub(super) struct StaticSums {
    pub(super) dtheta: Vec3,
    pub(super) dvel: Vec3,
    pub(super) time: f64,
    pub(super) t_end: f64,
}

/// Length (s) of the blocks whose means `motion_onset` compares.
const ONSET_BLOCK_S: f64 = 0.5;
/// Blocks (2 s) a stationary period keeps, however its end looks.
const ONSET_MIN_BLOCKS: usize = 4;
/// A final block whose mean rate or specific force is this many spreads from the earlier blocks'
/// mean is motion.
const ONSET_SIGMAS: f64 = 5.0;

/// Where the motion that ended a stationary period began: the end of the last of its 0.5 s blocks
/// whose means agree with the blocks before. The detector tests the spread of the rates, and a
/// slow, smooth start has little: a MAV tilting as its motors spin up turns at 0.5-1 deg/s for a
/// second with a sample std below the threshold (the MH_03 track), and averaging that into the
/// levelling takes the turn for 400 deg/h of gyro bias. The agreement is judged against the
/// period's own block-to-block spread (jitter of a platform at rest, vibration), or the sensor's
/// white noise where that is larger, so only a departure from the period's behaviour cuts it.
pub(super) fn motion_onset(still: &VecDeque<ImuSample>, noise: &ImuErrorModel) -> f64 {
    let end = still.back().map(|b| b.t).unwrap_or(0.0);
    // Block means (rate, specific force) and end times, from the newest block back.
    let mut blocks: Vec<(Vec3, Vec3, f64)> = Vec::new();
    let (mut w, mut f, mut time, mut t_block_end) = (Vec3::zeros(), Vec3::zeros(), 0.0, end);
    for s in still.iter().rev() {
        if time >= ONSET_BLOCK_S - 1e-9 {
            blocks.push((w / time, f / time, t_block_end));
            (w, f, time, t_block_end) = (Vec3::zeros(), Vec3::zeros(), 0.0, s.t);
        }
        w += s.dtheta;
        f += s.dvel;
        time += s.dt;
    }
    blocks.reverse();
    let floor_w = noise.arw / ONSET_BLOCK_S.sqrt();
    let floor_f = noise.vrw / ONSET_BLOCK_S.sqrt();
    let mut kept = blocks.len();
    while kept > ONSET_MIN_BLOCKS {
        let earlier = &blocks[..kept - 1];
        let n = earlier.len() as f64;
        let mean_w = earlier.iter().map(|b| b.0).sum::<Vec3>() / n;
        let mean_f = earlier.iter().map(|b| b.1).sum::<Vec3>() / n;
        let spread = |mean: &Vec3, get: &dyn Fn(&(Vec3, Vec3, f64)) -> Vec3| {
            (earlier.iter().map(|b| (get(b) - mean).map(|x| x * x)).sum::<Vec3>() / (n - 1.0)).map(f64::sqrt)
        };
        let sw = spread(&mean_w, &|b| b.0).map(|x| x.max(floor_w));
        let sf = spread(&mean_f, &|b| b.1).map(|x| x.max(floor_f));
        let last = &blocks[kept - 1];
        let out_w = (last.0 - mean_w).component_div(&sw).amax();
        let out_f = (last.1 - mean_f).component_div(&sf).amax();
        if out_w <= ONSET_SIGMAS && out_f <= ONSET_SIGMAS {
            break;
        }
        kept -= 1;
    }
    if kept == blocks.len() {
        end
    } else {
        blocks[kept - 1].2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 200 Hz samples at rest for `still` s with white noise and a platform wobble (rad/s amplitude), then a spin-up
    /// tilting at 0.8 deg/s about x for `tilt` s: the detector's std stays low, so only the means show it.
    fn rest_then_tilt(still: f64, tilt: f64, wobble: f64) -> VecDeque<ImuSample> {
        let dt = 0.005;
        let mut seed: u64 = 12345;
        let mut gauss = move || {
            // Sum of uniforms: deterministic, near-Gaussian, unit variance.
            (0..12)
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let bias = Vec3::new(0.002, -0.003, 0.001);
        let n = ((still + tilt) / dt).round() as usize;
        let mut angle: f64 = 0.0;
        (1..=n)
            .map(|k| {
                let t = k as f64 * dt;
                let rate = if t > still { 0.8f64.to_radians() } else { wobble * (t * 1.3).sin() };
                angle += rate * dt;
                let w = bias + Vec3::new(rate, 0.0, 0.0) + Vec3::new(gauss(), gauss(), gauss()) * 1.7e-4 / dt.sqrt();
                let f = Vec3::new(0.0, -9.81 * angle.sin(), -9.81 * angle.cos()) + Vec3::new(gauss(), gauss(), gauss()) * 2e-3 / dt.sqrt();
                ImuSample { t, dt, dtheta: w * dt, dvel: f * dt, gap: 0.0 }
            })
            .collect()
    }

    #[test]
    fn a_slow_spin_up_ends_the_stationary_period_where_it_starts() {
        let noise = ImuErrorModel { arw: 1.7e-4, vrw: 2e-3, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 0.01 };
        // The ADIS16448's noise at 200 Hz; the detector's 0.0072 rad/s threshold passes the tilt.
        let still = rest_then_tilt(8.0, 1.2, 1e-3);
        let onset = motion_onset(&still, &noise);
        assert!((7.5..=8.0).contains(&onset), "onset {onset}, the tilt starts at 8.0 s");
        // At rest to the end: the whole period is kept.
        let rest = rest_then_tilt(8.0, 0.0, 1e-3);
        assert_eq!(motion_onset(&rest, &noise), rest.back().unwrap().t);
        // Without the wobble the spread is the white noise's, and the tilt is found as well.
        let calm = rest_then_tilt(8.0, 1.2, 0.0);
        assert!((7.5..=8.0).contains(&motion_onset(&calm, &noise)));
    }
}
