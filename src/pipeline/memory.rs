//! The process's memory for `summary.json`: the peak resident set (`VmHWM`, exact, but it counts
//! the pages of a memory-mapped bag the reader has touched: 487 MB RSS against 44 MB of heap on
//! one bag) and the peak anonymous memory (the heap and stacks), which the kernel does not keep:
//! sampled once per second of data and at the end, so a lower bound of the true peak (the end's
//! full-graph solve, over before the last sample, shows only in the peak RSS).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, PartialEq)]
pub struct MemoryStats {
    pub peak_rss_mb: f64,
    pub peak_anon_mb: f64,
}

/// `RssAnon` and `VmHWM` of this process in kB, from `/proc/self/status` (Linux).
fn status_kb() -> Option<(u64, u64)> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_status(&text)
}

fn parse_status(text: &str) -> Option<(u64, u64)> {
    let field = |name: &str| {
        text.lines().find_map(|l| l.strip_prefix(name)).and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
    };
    Some((field("RssAnon:")?, field("VmHWM:")?))
}

/// Samples the anonymous memory at most once per `every` of data time.
pub struct MemorySampler {
    peak_anon_kb: u64,
    next_t: f64,
    every_s: f64,
}

impl MemorySampler {
    pub fn new() -> Self {
        Self { peak_anon_kb: 0, next_t: f64::NEG_INFINITY, every_s: 1.0 }
    }

    /// At data time `t`: reads the status when a second of data has passed since the last read.
    pub fn at(&mut self, t: f64) {
        if t.is_nan() || t < self.next_t {
            return;
        }
        self.next_t = t + self.every_s;
        self.sample();
    }

    fn sample(&mut self) -> Option<u64> {
        let (anon, hwm) = status_kb()?;
        self.peak_anon_kb = self.peak_anon_kb.max(anon);
        Some(hwm)
    }

    /// The figures, with a last sample now. None where `/proc` is not there.
    pub fn finish(&mut self) -> Option<MemoryStats> {
        let hwm = self.sample()?;
        Some(MemoryStats { peak_rss_mb: hwm as f64 / 1024.0, peak_anon_mb: self.peak_anon_kb as f64 / 1024.0 })
    }
}

impl Default for MemorySampler {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_fields_are_read_and_a_missing_one_gives_none() {
        let text = "Name:\ticgvins\nVmHWM:\t  487100 kB\nVmRSS:\t  400000 kB\nRssAnon:\t   44032 kB\nRssFile:\t  356000 kB\n";
        assert_eq!(parse_status(text), Some((44032, 487100)));
        assert_eq!(parse_status("Name:\ticgvins\nVmHWM:\t 1 kB\n"), None);
    }

    /// The process's own figures (Linux, where the project runs): anonymous memory is part of the
    /// resident set, and a sample within the same second of data is not taken again.
    #[cfg(target_os = "linux")]
    #[test]
    fn this_process_has_a_peak_rss_at_least_its_anonymous_memory() {
        let mut m = MemorySampler::new();
        m.at(0.0);
        let first = m.peak_anon_kb;
        assert!(first > 0, "no RssAnon read");
        m.peak_anon_kb = 0;
        m.at(0.5);
        assert_eq!(m.peak_anon_kb, 0, "sampled again within a second of data");
        m.at(f64::NAN);
        assert_eq!(m.peak_anon_kb, 0, "a NaN time sampled");
        let s = m.finish().expect("/proc/self/status on Linux");
        assert!(s.peak_anon_mb > 0.0 && s.peak_rss_mb >= s.peak_anon_mb, "{s:?}");
    }
}
