//! Shared helpers of the integration tests: where the real data lives and how a missing file is
//! treated (a failure in CI, a printed skip elsewhere).
#![allow(dead_code)]
use std::path::PathBuf;

pub fn data_dir() -> PathBuf {
    std::env::var_os("ICGVINS_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
}

/// The path of a data file, or None (after printing why) when it is missing outside CI.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let p = data_dir().join(rel);
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI: data file {} is missing (set ICGVINS_DATA)", p.display());
    }
    println!("skipped: data file {} not found (set ICGVINS_DATA)", p.display());
    None
}

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_icgvins"))
}

pub fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("test output directory");
    d
}

/// Whether a system tool (Debian's ROS tools) can be run: a failure in CI, a printed skip elsewhere.
pub fn tool_available(cmd: &str, arg: &str) -> bool {
    if std::process::Command::new(cmd).arg(arg).output().is_ok() {
        return true;
    }
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI: `{cmd}` is not installed (scripts/install-deps.sh ros)");
    }
    println!("skipped: `{cmd}` is not installed");
    false
}
