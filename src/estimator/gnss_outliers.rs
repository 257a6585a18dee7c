//! GNSS outliers are reweighted, not removed (seed III.D.5): after the first optimization a fix whose
//! whitened residual fails the chi-square test (3 dof, 95 %: 7.815) has its std inflated by
//! sqrt(chi2 / 7.815), so a multipath jump loses its pull while a valid fix is never thrown away.
//! The first step is purely quadratic on purpose: after a GNSS outage the state is uncertain and the
//! returning fixes must be able to pull it back (a robust loss would cap their pull, the test would then
//! find them far from the state and inflate them, and the estimate would never come back); an outlier
//! against a well-known state moves it little, fails the test and loses its weight for the second step.
//! Every solve starts a fix that entered at full weight from that weight again (`GnssObservation::entry`),
//! so the test always judges it at an estimate it could pull.

#[derive(Clone, Copy, Debug)]
pub struct GnssTest {
    /// Chi-square threshold (3 dof).
    pub chi2: f64,
}

impl Default for GnssTest {
    fn default() -> Self {
        Self { chi2: 7.815 }
    }
}

/// The std inflation factor for a fix whose chi-square against its own std is `chi2`.
pub fn inflation_for(chi2: f64, test: &GnssTest) -> f64 {
    if chi2 > test.chi2 {
        (chi2 / test.chi2).sqrt()
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inflation_brings_chi2_to_threshold() {
        let t = GnssTest::default();
        assert_eq!(inflation_for(3.0, &t), 1.0);
        let k = inflation_for(7.815 * 400.0, &t);
        assert!((k - 20.0).abs() < 1e-12);
        // After inflation the fix sits exactly at the threshold.
        assert!((7.815 * 400.0 / (k * k) - 7.815).abs() < 1e-9);
    }
}
