//! Shared line handling for the whitespace/comma separated text formats.
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::io::IoError;
use std::io::BufRead;
use std::path::Path;

/// Opens a file with a one-line message naming it when it cannot be read.
pub fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, IoError> {
    std::fs::File::open(path).map(std::io::BufReader::new).map_err(|e| IoError::open(path, e))
}

/// An integer-nanosecond field (EuRoC, KAIST) to seconds: split at the second before the conversion
/// so no precision is lost in a double's mantissa; a negative stamp is not one.
pub fn ns_to_s(field: &str) -> Option<f64> {
    field.trim().parse::<u64>().ok().map(crate::time::from_ns)
}

/// Calls `f` with the numeric fields of every data line (comments `#` and `%` and blank lines
/// skipped, separators comma or white space). Lines that are not all numbers, or have fewer than
/// `min_fields`, are counted as `kind` and skipped.
pub fn for_each_row(
    path: &Path,
    min_fields: usize,
    kind: AnomalyKind,
    anomalies: &mut Anomalies,
    mut f: impl FnMut(&[f64], &str),
) -> Result<(), IoError> {
    let reader = open(path)?;
    for (no, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| IoError::read(path, e))?;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with('%') {
            continue;
        }
        let parsed: Result<Vec<f64>, _> =
            l.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).map(|s| s.parse::<f64>()).collect();
        match parsed {
            Ok(v) if v.len() >= min_fields => f(&v, l),
            _ => anomalies
                .record(kind, || format!("{}:{}: not a data row ({} numbers expected): {l:.60}", path.display(), no + 1, min_fields)),
        }
    }
    Ok(())
}
