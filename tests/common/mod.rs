//! Shared helpers of the integration tests: where the real data lives and how a missing file is
//! treated (a failure in CI, a printed skip elsewhere).
#![allow(dead_code)]
use std::path::{Path, PathBuf};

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

/// `icgvins run --mode gvins` on a config and a bag into `out`.
pub fn run_gvins(config: &Path, bag: &Path, out: &Path) -> std::process::Output {
    run_mode("gvins", config, bag, out)
}

/// `icgvins run --mode MODE` of a bag.
pub fn run_mode(mode: &str, config: &Path, bag: &Path, out: &Path) -> std::process::Output {
    std::process::Command::new(bin())
        .args(["run", "--mode", mode, "--config"])
        .arg(config)
        .arg("--bag")
        .arg(bag)
        .arg("--out")
        .arg(out)
        .output()
        .expect("icgvins runs")
}

/// `icgvins sim ARGS --out OUT` with the test data, which must succeed.
pub fn simulate(args: &[&str], out: &Path) {
    let o = std::process::Command::new(bin())
        .arg("sim")
        .args(args)
        .arg("--out")
        .arg(out)
        .env("ICGVINS_DATA", data_dir())
        .output()
        .expect("icgvins runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A fresh output directory for one test. Its bags (a rendered minute is 1.5 GB) are deleted when the
/// test ends, passed or failed, so a CI run's disk holds one test's bags at a time, not all of them;
/// the small files (configs, trajectories, summaries) stay for a post-mortem.
pub fn out_dir(name: &str) -> Scratch {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("test output directory");
    Scratch(d)
}

pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        remove_bags(&self.0);
    }
}

fn remove_bags(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            remove_bags(&p);
        } else if p.extension().is_some_and(|x| x == "bag") {
            let _ = std::fs::remove_file(&p);
        }
    }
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

/// Debian's roscore on a private port, for one test; stopped (with rosmaster and rosout) on drop.
/// Its ROS_HOME (logs, with a `latest` symlink) is outside the repository: roslaunch walks the
/// package directory following links.
pub struct RosMaster {
    core: std::process::Child,
    home: PathBuf,
    pub env: Vec<(String, String)>,
}

impl RosMaster {
    pub fn start(port: u16) -> RosMaster {
        use std::process::{Command, Stdio};
        let home = std::env::temp_dir().join(format!("icgvins-ros-{}-{port}", std::process::id()));
        let _ = std::fs::create_dir_all(&home);
        let env = vec![
            ("ROS_MASTER_URI".to_string(), format!("http://127.0.0.1:{port}")),
            ("ROS_HOME".to_string(), home.display().to_string()),
            ("ROS_IP".to_string(), "127.0.0.1".to_string()),
        ];
        let core = Command::new("roscore")
            .args(["-p", &port.to_string()])
            .envs(env.clone())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("roscore starts");
        let up = (0..100).any(|_| {
            std::thread::sleep(std::time::Duration::from_millis(100));
            Command::new("rostopic")
                .arg("list")
                .envs(env.clone())
                .stdin(Stdio::null())
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        });
        let m = RosMaster { core, home, env };
        assert!(up, "roscore did not come up on port {port}");
        m
    }
}

impl Drop for RosMaster {
    fn drop(&mut self) {
        let _ = self.core.kill();
        let _ = self.core.wait();
        // roscore's children (rosmaster, rosout) log under this ROS_HOME: end them by that path.
        let _ = std::process::Command::new("pkill").args(["-KILL", "-f"]).arg(self.home.join("log")).status();
        let _ = std::fs::remove_dir_all(&self.home);
    }
}
