//! Counted, logged anomalies in the input (bad samples, time going backwards, GNSS jumps ...). Nothing
//! in the input is fatal: each problem is logged (the first few of each kind, through the `log`
//! facade) and counted into summary.json under the kind's name.
use std::collections::BTreeMap;

/// How many of each kind are logged before the rest are only counted.
const LOG_FIRST: u64 = 5;

macro_rules! kinds {
    ($($(#[doc = $doc:literal])* $kind:ident = $name:literal,)*) => {
        /// Every kind of anomaly a run counts; `name()` is its key in summary.json.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum AnomalyKind {
            $($(#[doc = $doc])* $kind,)*
        }

        impl AnomalyKind {
            pub const ALL: &'static [AnomalyKind] = &[$(AnomalyKind::$kind,)*];

            pub fn name(self) -> &'static str {
                match self {
                    $(AnomalyKind::$kind => $name,)*
                }
            }
        }
    };
}

kinds! {
    /// A bag whose index or a chunk is damaged: read as far as it goes.
    BagDamaged = "bag_damaged",
    BagBadMessage = "bag_bad_message",
    ImuMalformedLine = "imu_malformed_line",
    ImuNonFinite = "imu_non_finite",
    ImuOutOfRange = "imu_out_of_range",
    ImuDuplicate = "imu_duplicate",
    ImuTimeBackwards = "imu_time_backwards",
    ImuTimeJump = "imu_time_jump",
    /// A gap bridged at the nominal rate.
    ImuGap = "imu_gap",
    /// Live: an IMU message its publisher numbered (`header.seq`) that never reached the node, one
    /// count per message (`ros::seq_gaps`).
    ImuLost = "imu_lost",
    ImuErrMalformedLine = "imu_err_malformed_line",
    CovarianceMalformedLine = "covariance_malformed_line",
    /// The configured `imudatarate` is not the data's: the data's is used.
    ImuRateMismatch = "imu_rate_mismatch",
    GnssMalformedLine = "gnss_malformed_line",
    GnssNoFix = "gnss_no_fix",
    GnssBadCovariance = "gnss_bad_covariance",
    GnssNonFinite = "gnss_non_finite",
    GnssZeroStd = "gnss_zero_std",
    GnssStdAboveThreshold = "gnss_std_above_threshold",
    GnssTimeJump = "gnss_time_jump",
    GnssTimeBackwards = "gnss_time_backwards",
    GnssLate = "gnss_late",
    /// Live: a fix its publisher numbered that never reached the node, as `imu_lost`.
    GnssLost = "gnss_lost",
    /// Down-weighted to the chi-square threshold.
    GnssJump = "gnss_jump",
    GnssJumpAfterGap = "gnss_jump_after_gap",
    GnssAfterImuEnd = "gnss_after_imu_end",
    /// Live: an image its publisher numbered that never reached the node, as `imu_lost` (rosrust's
    /// subscriber drops images when the process is too starved of CPU to take them in).
    ImageLost = "image_lost",
    ImageBadStamp = "image_bad_stamp",
    ImageUndecodable = "image_undecodable",
    /// With `cam1`: an image without its pair's partner at the same stamp (used mono, or dropped
    /// when it is cam1's).
    StereoUnpaired = "stereo_unpaired",
    ImageUnusable = "image_unusable",
    ImageTimeBackwards = "image_time_backwards",
    ImageTimeJump = "image_time_jump",
    /// No image for more than a second (frames resumed after it).
    ImageGap = "image_gap",
    /// A frame whose time a later node had already passed.
    FrameLate = "frame_late",
    FgoUnusable = "fgo_unusable",
    /// The front-end thread ended before the run (a panic): the rest runs without the camera.
    FrontendStopped = "frontend_stopped",
    /// A heading the alignment proposed and the initialization's batch found less certain than the
    /// criterion: not used, the initialization goes on.
    HeadingRejected = "heading_rejected",
    /// A start without GNSS whose frame transform never reached its criterion: at the end, the
    /// history moved into the world frame by the best fit there was.
    FrameNotFixed = "frame_not_fixed",
    /// An IMU factor whose preintegration covariance is not positive definite: left out of the window.
    ImuFactorLeftOut = "imu_factor_left_out",
    OptimizerStopped = "optimizer_stopped",
    /// Live: so many jobs queued behind the window optimizer that the INS thread waited for it (the
    /// real-time output paused).
    OptimizerBehind = "optimizer_behind",
    TumMalformedLine = "tum_malformed_line",
    GtMalformedLine = "gt_malformed_line",
    KaistImuMalformed = "kaist_imu_malformed",
    KaistGnssMalformed = "kaist_gnss_malformed",
    KaistGnssNoFix = "kaist_gnss_no_fix",
    KaistTruthMalformed = "kaist_truth_malformed",
    KaistStampMalformed = "kaist_stamp_malformed",
    KaistImageUnreadable = "kaist_image_unreadable",
}

#[derive(Clone, Debug, Default)]
pub struct Anomalies {
    counts: BTreeMap<AnomalyKind, u64>,
    quiet: bool,
}

impl Anomalies {
    /// A counter that does not log (tests, simulations).
    pub fn quiet() -> Self {
        Self { counts: BTreeMap::new(), quiet: true }
    }

    pub fn record(&mut self, kind: AnomalyKind, detail: impl FnOnce() -> String) {
        self.record_n(kind, 1, detail);
    }

    /// `n` anomalies of one event (messages lost together): counted `n` times, logged once, when
    /// fewer than the first few of the kind were logged before it.
    pub fn record_n(&mut self, kind: AnomalyKind, n: u64, detail: impl FnOnce() -> String) {
        if n == 0 {
            return;
        }
        let count = self.counts.entry(kind).or_insert(0);
        let before = *count;
        *count += n;
        if !self.quiet && before < LOG_FIRST {
            let more = if *count >= LOG_FIRST { " (further ones are only counted)" } else { "" };
            log::warn!("{}: {}{more}", kind.name(), detail());
        }
    }

    pub fn count(&self, kind: AnomalyKind) -> u64 {
        self.counts.get(&kind).copied().unwrap_or(0)
    }

    pub fn total(&self) -> u64 {
        self.counts.values().sum()
    }

    pub fn is_empty(&self) -> bool {
        self.counts.is_empty()
    }

    /// The counts by name, as summary.json has them (sorted by name).
    pub fn by_name(&self) -> BTreeMap<String, u64> {
        self.counts.iter().map(|(k, v)| (k.name().to_string(), *v)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_snake_case() {
        let names: std::collections::BTreeSet<_> = AnomalyKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names.len(), AnomalyKind::ALL.len());
        assert!(names.iter().all(|n| n.chars().all(|c| c.is_ascii_lowercase() || c == '_')));
    }

    #[test]
    fn counts_by_name() {
        let mut a = Anomalies::quiet();
        a.record(AnomalyKind::GnssJump, String::new);
        a.record(AnomalyKind::GnssJump, String::new);
        a.record(AnomalyKind::ImuGap, String::new);
        a.record_n(AnomalyKind::ImuLost, 0, String::new);
        assert_eq!(a.count(AnomalyKind::GnssJump), 2);
        assert_eq!(a.total(), 3);
        // A kind recorded zero times is not listed.
        assert_eq!(a.by_name().into_iter().collect::<Vec<_>>(), vec![("gnss_jump".to_string(), 2), ("imu_gap".to_string(), 1)]);
        a.record_n(AnomalyKind::ImuLost, 7, String::new);
        assert_eq!((a.count(AnomalyKind::ImuLost), a.total()), (7, 10));
    }
}
