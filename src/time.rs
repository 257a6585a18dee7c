//! Time on the sensor clock: seconds as f64 everywhere in the estimator, converted from the integer
//! stamps of the formats in one place, and one tolerance for "the same instant".
//!
//! A bag stamp is about 1.7e9 s, where an f64 resolves 2.4e-7 s: a tolerance below that (1e-9,
//! 1e-12) is an exact comparison there and a rounding-dependent one near zero (simulations start at
//! 0). `SAME_TIME_S` is four times the resolution at bag stamps and far below any sensor period.

/// Two stamps closer than this are the same instant (s).
pub const SAME_TIME_S: f64 = 1e-6;

/// Whether `a` and `b` are the same instant.
pub fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_TIME_S
}

/// Seconds from a ROS stamp (`sec`, `nsec`) or a nanosecond count split at 1e9.
pub fn from_sec_nsec(sec: u64, nsec: u64) -> f64 {
    sec as f64 + nsec as f64 * 1e-9
}

/// Seconds from nanoseconds (EuRoC, KAIST, bag record times).
pub fn from_ns(ns: u64) -> f64 {
    from_sec_nsec(ns / 1_000_000_000, ns % 1_000_000_000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bag_stamp_keeps_its_microseconds() {
        let t = from_ns(1_403_715_273_262_142_976);
        assert!((t - 1_403_715_273.262_143).abs() < 5e-7, "{t}");
        // The tolerance is above the resolution there: the next representable stamp is the same
        // instant, one 10 us later is not.
        let next = f64::from_bits(t.to_bits() + 1);
        assert!(same_time(t, next) && !same_time(t, t + 1e-5));
        assert_eq!(from_sec_nsec(12, 500_000_000), 12.5);
    }
}
