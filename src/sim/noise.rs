//! Deterministic random numbers for the simulator: a seeded ChaCha generator (rand's StdRng, pinned
//! by Cargo.lock) with Gaussian draws by Box-Muller, so a seed always gives the same sequence.
use crate::geometry::Vec3;
use rand::{rngs::StdRng, Rng, SeedableRng};

pub struct Noise {
    rng: StdRng,
    spare: Option<f64>,
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        Self { rng: StdRng::seed_from_u64(seed), spare: None }
    }

    /// Standard normal draw.
    pub fn gauss(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1: f64 = self.rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = self.rng.gen();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    pub fn gauss3(&mut self, sigma: f64) -> Vec3 {
        Vec3::new(self.gauss(), self.gauss(), self.gauss()) * sigma
    }

    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.rng.gen_range(lo..hi)
    }

    pub fn chance(&mut self, p: f64) -> bool {
        self.rng.gen::<f64>() < p
    }
}

/// A first-order Gauss-Markov process per axis with stationary std `sigma` and correlation time `tau`
/// (a random walk of density `sigma` when `tau` is infinite).
pub struct GaussMarkov {
    pub value: Vec3,
    sigma: f64,
    tau: f64,
}

impl GaussMarkov {
    /// Starts from a draw of the stationary distribution.
    pub fn new(sigma: f64, tau: f64, noise: &mut Noise) -> Self {
        let start = if tau.is_finite() { noise.gauss3(sigma) } else { Vec3::zeros() };
        Self { value: start, sigma, tau }
    }

    pub fn step(&mut self, dt: f64, noise: &mut Noise) -> Vec3 {
        if self.tau.is_finite() {
            let phi = (-dt / self.tau).exp();
            self.value = self.value * phi + noise.gauss3(self.sigma * (1.0 - phi * phi).sqrt());
        } else {
            self.value += noise.gauss3(self.sigma * dt.sqrt());
        }
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_keeps_its_stationary_std_and_seeds_repeat() {
        let mut n = Noise::new(42);
        let mut gm = GaussMarkov::new(2.0, 10.0, &mut n);
        let (mut s2, mut count) = (0.0, 0.0);
        for _ in 0..200_000 {
            let v = gm.step(0.01, &mut n);
            s2 += v.norm_squared() / 3.0;
            count += 1.0;
        }
        let std = (s2 / count).sqrt();
        assert!((std - 2.0).abs() < 0.3, "{std}");
        let (mut a, mut b) = (Noise::new(7), Noise::new(7));
        assert!((0..100).all(|_| a.gauss() == b.gauss()));
    }
}
