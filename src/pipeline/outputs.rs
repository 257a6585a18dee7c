//! The run's output files in `--out DIR`: `trajectory.tum` (real-time INS at IMU rate),
//! `keyframes.tum` (each window node's final estimate), `gvins.nav` (IC-GVINS nav format),
//! `imu_err.txt` (each node's final IMU biases, IC-GVINS's IMU_ERR in text), `history.tum` (every
//! node after the final full-graph solve).
use crate::estimator::state::Node;
use crate::estimator::window::NewestMarginal;
use crate::frontend::FrameStats;
use crate::geo::LocalFrame;
use crate::imu::NavState;
use crate::io::{nav, tum, IoError};
use crate::measurements::FrameKind;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub struct Outputs {
    trajectory: OutFile,
    keyframes: OutFile,
    nav: OutFile,
    imu_err: OutFile,
    /// `tgw.txt`, from the first fit of a start without GNSS.
    tgw: Option<OutFile>,
    /// `covariance.txt`, from the first solve with `output_covariance`.
    covariance: Option<OutFile>,
    /// With a camera: `frontend.csv`, `extrinsic.txt`, `landmarks.txt`, written as the run goes
    /// (held to the end, an hour's rows were megabytes of a heap that should stay flat).
    visual: Option<VisualFiles>,
    dir: PathBuf,
    pub realtime_count: usize,
    pub keyframe_count: usize,
}

struct VisualFiles {
    frontend: OutFile,
    extrinsic: OutFile,
    landmarks: OutFile,
}

/// A buffered output file that knows its path (for the errors).
struct OutFile {
    w: BufWriter<File>,
    path: PathBuf,
}

impl OutFile {
    fn create(dir: &Path, name: &str) -> Result<Self, IoError> {
        let path = dir.join(name);
        let w = File::create(&path).map(BufWriter::new).map_err(|e| IoError::create(&path, e))?;
        Ok(Self { w, path })
    }

    /// Runs `f` on the writer; its I/O error names the file.
    fn put(&mut self, f: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>) -> Result<(), IoError> {
        f(&mut self.w).map_err(|e| IoError::write(&self.path, e))
    }
}

impl VisualFiles {
    fn create(dir: &Path) -> Result<Self, IoError> {
        let mut frontend = OutFile::create(dir, "frontend.csv")?;
        frontend.put(|w| writeln!(w, "t,kind,features,tracked,lost,new,landmarks,parallax_px,track_ms,detect_ms,total_ms,stereo"))?;
        let mut extrinsic = OutFile::create(dir, "extrinsic.txt")?;
        extrinsic.put(|w| {
            writeln!(
                w,
                "# t tx ty tz [m] roll pitch yaw [deg] td [s]: camera in the body frame (P_b = R_bc P_c + t_bc); \
                 a stereo pair adds tx ty tz [m] roll pitch yaw [deg] of x_c1 = R_10 x_c0 + t_10 (Kalibr's T_cn_cnm1)"
            )
        })?;
        let mut landmarks = OutFile::create(dir, "landmarks.txt")?;
        landmarks.put(|w| writeln!(w, "# id x y z [m]: landmarks in the world frame (local NED at the origin)"))?;
        Ok(Self { frontend, extrinsic, landmarks })
    }
}

impl Outputs {
    /// The run's files; `visual` adds the camera's.
    pub fn create(dir: &Path, visual: bool) -> Result<Self, IoError> {
        std::fs::create_dir_all(dir).map_err(|e| IoError::create(dir, e))?;
        let mut trajectory = OutFile::create(dir, "trajectory.tum")?;
        let mut keyframes = OutFile::create(dir, "keyframes.tum")?;
        let nav = OutFile::create(dir, "gvins.nav")?;
        let mut imu_err = OutFile::create(dir, "imu_err.txt")?;
        imu_err
            .put(|w| writeln!(w, "# t bg_x bg_y bg_z [deg/h] ba_x ba_y ba_z [mGal]: each node's final IMU bias estimate (body frame)"))?;
        let header = "# t x y z qx qy qz qw: IMU pose in the world frame (local NED at the origin)";
        trajectory.put(|w| writeln!(w, "{header}"))?;
        keyframes.put(|w| writeln!(w, "{header}"))?;
        let visual = if visual { Some(VisualFiles::create(dir)?) } else { None };
        Ok(Self {
            trajectory,
            keyframes,
            nav,
            imu_err,
            tgw: None,
            covariance: None,
            visual,
            dir: dir.to_path_buf(),
            realtime_count: 0,
            keyframe_count: 0,
        })
    }

    /// One real-time state; `gvins.nav` only once the frame is placed on the Earth.
    pub fn realtime(&mut self, frame: Option<&LocalFrame>, s: &NavState) -> Result<(), IoError> {
        self.trajectory.put(|w| tum::write_pose(w, s.t, &s.p_wb, &s.q_wb))?;
        if let Some(frame) = frame {
            self.nav.put(|w| nav::write_state(w, frame, s))?;
        }
        self.realtime_count += 1;
        Ok(())
    }

    /// One fit of the frame transform of a start without GNSS (`tgw.txt`).
    pub fn frame_transform(
        &mut self,
        t: f64,
        yaw: f64,
        t_gw: &crate::geometry::Vec3,
        yaw_std: f64,
        fixes: usize,
        stage: &str,
    ) -> Result<(), IoError> {
        if self.tgw.is_none() {
            let mut f = OutFile::create(&self.dir, "tgw.txt")?;
            f.put(|w| {
                writeln!(
                    w,
                    "# t yaw[deg] tx ty tz[m] yaw_std[deg] fixes stage: x_G = Rz(yaw) x_W + t, the camera/IMU start frame W into the world"
                )
            })?;
            self.tgw = Some(f);
        }
        let line =
            format!("{t:.6} {:.4} {:.4} {:.4} {:.4} {:.4} {fixes} {stage}", yaw.to_degrees(), t_gw.x, t_gw.y, t_gw.z, yaw_std.to_degrees());
        match self.tgw.as_mut() {
            Some(f) => f.put(|w| writeln!(w, "{line}")),
            None => Ok(()),
        }
    }

    /// One line of `covariance.txt` (`io::covariance`): the newest window node after a solve.
    pub fn marginal(&mut self, m: &NewestMarginal) -> Result<(), IoError> {
        if self.covariance.is_none() {
            let mut f = OutFile::create(&self.dir, "covariance.txt")?;
            f.put(|w| writeln!(w, "{}", crate::io::covariance::HEADER))?;
            self.covariance = Some(f);
        }
        match self.covariance.as_mut() {
            Some(f) => f.put(|w| crate::io::covariance::write(w, m)),
            None => Ok(()),
        }
    }

    pub fn keyframe(&mut self, n: &Node) -> Result<(), IoError> {
        let s = n.nav();
        self.keyframes.put(|w| tum::write_pose(w, s.t, &s.p_wb, &s.q_wb))?;
        self.imu_err.put(|w| crate::io::imu_err::write(w, s.t, &s.bg, &s.ba))?;
        self.keyframe_count += 1;
        Ok(())
    }

    /// `history.tum`: every node of the run after the final full-graph solve (seed 002's final
    /// trajectory estimates), beside the live `trajectory.tum` and `keyframes.tum`.
    pub fn history(dir: &Path, states: &[NavState]) -> Result<(), IoError> {
        let mut h = OutFile::create(dir, "history.tum")?;
        h.put(|w| {
            writeln!(w, "# t x y z qx qy qz qw: IMU pose in the world frame after the final full-graph solve")?;
            for s in states {
                tum::write_pose(w, s.t, &s.p_wb, &s.q_wb)?;
            }
            w.flush()
        })
    }

    /// One processed frame's line of `frontend.csv`.
    pub fn frame(&mut self, t: f64, kind: FrameKind, s: &FrameStats) -> Result<(), IoError> {
        let Some(v) = self.visual.as_mut() else { return Ok(()) };
        let kind = match kind {
            FrameKind::Keyframe => "keyframe",
            FrameKind::Observation => "observation",
            FrameKind::Tracking => "tracking",
        };
        v.frontend.put(|w| {
            writeln!(
                w,
                "{t:.6},{kind},{},{},{},{},{},{:.2},{:.3},{:.3},{:.3},{}",
                s.features, s.tracked, s.lost, s.new, s.landmarks, s.parallax, s.track_ms, s.detect_ms, s.total_ms, s.stereo
            )
        })
    }

    /// One calibration estimate of `extrinsic.txt`, as IC-GVINS writes it (`t tx ty tz roll pitch
    /// yaw[deg] td`), then a stereo pair's transform.
    pub fn calibration(&mut self, t: f64, ex: &crate::geometry::Extrinsic, td: f64, stereo: Option<&[f64; 7]>) -> Result<(), IoError> {
        let Some(v) = self.visual.as_mut() else { return Ok(()) };
        let a = crate::geometry::euler_zyx(&ex.q_bc);
        v.extrinsic.put(|w| {
            write!(
                w,
                "{t:.6} {:.5} {:.5} {:.5} {:.4} {:.4} {:.4} {td:.6}",
                ex.t_bc.x,
                ex.t_bc.y,
                ex.t_bc.z,
                a.x.to_degrees(),
                a.y.to_degrees(),
                a.z.to_degrees()
            )?;
            if let Some(s) = stereo {
                let a = crate::geometry::euler_zyx(&crate::geometry::quat_from_xyzw(&s[3..]));
                write!(w, " {:.6} {:.6} {:.6} {:.4} {:.4} {:.4}", s[0], s[1], s[2], a.x.to_degrees(), a.y.to_degrees(), a.z.to_degrees())?;
            }
            writeln!(w)
        })
    }

    /// A landmark of `landmarks.txt` (world frame), as it leaves the map.
    pub fn map_point(&mut self, id: u64, p: &crate::geometry::Vec3) -> Result<(), IoError> {
        let Some(v) = self.visual.as_mut() else { return Ok(()) };
        v.landmarks.put(|w| writeln!(w, "{id} {:.4} {:.4} {:.4}", p.x, p.y, p.z))
    }

    pub fn flush(&mut self) -> Result<(), IoError> {
        for f in [&mut self.trajectory, &mut self.keyframes, &mut self.nav, &mut self.imu_err] {
            f.put(|w| w.flush())?;
        }
        if let Some(v) = self.visual.as_mut() {
            for f in [&mut v.frontend, &mut v.extrinsic, &mut v.landmarks] {
                f.put(|w| w.flush())?;
            }
        }
        // The files a run may not have (a drop would flush them too, but lose a write error).
        for f in [self.tgw.as_mut(), self.covariance.as_mut()].into_iter().flatten() {
            f.put(|w| w.flush())?;
        }
        Ok(())
    }
}
