//! Counted, logged anomalies in the input (bad samples, time going backwards, GNSS jumps ...). Nothing
//! in the input is fatal: each problem is logged (the first few of each kind) and counted into
//! summary.json.
use std::collections::BTreeMap;

/// How many of each kind are logged before the rest are only counted.
const LOG_FIRST: u64 = 5;

#[derive(Clone, Debug, Default)]
pub struct Anomalies {
    counts: BTreeMap<&'static str, u64>,
    quiet: bool,
}

impl Anomalies {
    /// A counter that does not log (tests, simulations).
    pub fn quiet() -> Self {
        Self { counts: BTreeMap::new(), quiet: true }
    }

    pub fn record(&mut self, kind: &'static str, detail: impl FnOnce() -> String) {
        let n = self.counts.entry(kind).or_insert(0);
        *n += 1;
        if !self.quiet && *n <= LOG_FIRST {
            let more = if *n == LOG_FIRST { " (further ones are only counted)" } else { "" };
            eprintln!("warning: {kind}: {}{more}", detail());
        }
    }

    pub fn count(&self, kind: &str) -> u64 {
        self.counts.get(kind).copied().unwrap_or(0)
    }

    pub fn counts(&self) -> &BTreeMap<&'static str, u64> {
        &self.counts
    }
}
