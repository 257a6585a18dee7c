//! The run's output files in `--out DIR`: `trajectory.tum` (real-time INS at IMU rate),
//! `keyframes.tum` (each window node's final estimate), `gvins.nav` (IC-GVINS nav format),
//! `imu_err.txt` (each node's final IMU biases, IC-GVINS's IMU_ERR in text).
use crate::estimator::state::Node;
use crate::geo::LocalFrame;
use crate::imu::NavState;
use crate::io::{nav, tum};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

pub struct Outputs {
    trajectory: BufWriter<File>,
    keyframes: BufWriter<File>,
    nav: BufWriter<File>,
    imu_err: BufWriter<File>,
    pub realtime_count: usize,
    pub keyframe_count: usize,
}

fn create(dir: &Path, name: &str) -> Result<BufWriter<File>, String> {
    let p = dir.join(name);
    File::create(&p).map(BufWriter::new).map_err(|e| format!("cannot create {}: {e}", p.display()))
}

impl Outputs {
    pub fn create(dir: &Path) -> Result<Self, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create output directory {}: {e}", dir.display()))?;
        let mut trajectory = create(dir, "trajectory.tum")?;
        let mut keyframes = create(dir, "keyframes.tum")?;
        let nav = create(dir, "gvins.nav")?;
        let mut imu_err = create(dir, "imu_err.txt")?;
        writeln!(imu_err, "# t bg_x bg_y bg_z [deg/h] ba_x ba_y ba_z [mGal]: each node's final IMU bias estimate (body frame)")
            .map_err(|e| e.to_string())?;
        let header = "# t x y z qx qy qz qw: IMU pose in the world frame (local NED at the origin)";
        writeln!(trajectory, "{header}").map_err(|e| e.to_string())?;
        writeln!(keyframes, "{header}").map_err(|e| e.to_string())?;
        Ok(Self { trajectory, keyframes, nav, imu_err, realtime_count: 0, keyframe_count: 0 })
    }

    pub fn realtime(&mut self, frame: &LocalFrame, s: &NavState) -> Result<(), String> {
        tum::write_pose(&mut self.trajectory, s.t, &s.p_wb, &s.q_wb).map_err(|e| e.to_string())?;
        nav::write_state(&mut self.nav, frame, s).map_err(|e| e.to_string())?;
        self.realtime_count += 1;
        Ok(())
    }

    pub fn keyframe(&mut self, n: &Node) -> Result<(), String> {
        let s = n.nav();
        tum::write_pose(&mut self.keyframes, s.t, &s.p_wb, &s.q_wb).map_err(|e| e.to_string())?;
        crate::io::imu_err::write(&mut self.imu_err, s.t, &s.bg, &s.ba).map_err(|e| e.to_string())?;
        self.keyframe_count += 1;
        Ok(())
    }

    /// `extrinsic.txt` as IC-GVINS writes it (`t tx ty tz roll pitch yaw[deg] td`) and
    /// `landmarks.txt` (`id x y z`, world frame): the calibration over time and the final map.
    pub fn visual(
        dir: &Path,
        calibration: &[(f64, crate::geometry::Extrinsic, f64)],
        points: &[(u64, crate::geometry::Vec3)],
    ) -> Result<(), String> {
        let mut e = create(dir, "extrinsic.txt")?;
        let mut l = create(dir, "landmarks.txt")?;
        let mut put = || -> std::io::Result<()> {
            writeln!(e, "# t tx ty tz [m] roll pitch yaw [deg] td [s]: camera in the body frame (P_b = R_bc P_c + t_bc)")?;
            for (t, ex, td) in calibration {
                let a = crate::geometry::euler_zyx(&ex.q_bc);
                writeln!(
                    e,
                    "{t:.6} {:.5} {:.5} {:.5} {:.4} {:.4} {:.4} {td:.6}",
                    ex.t_bc.x,
                    ex.t_bc.y,
                    ex.t_bc.z,
                    a.x.to_degrees(),
                    a.y.to_degrees(),
                    a.z.to_degrees()
                )?;
            }
            writeln!(l, "# id x y z [m]: landmarks in the world frame (local NED at the origin)")?;
            for (id, p) in points {
                writeln!(l, "{id} {:.4} {:.4} {:.4}", p.x, p.y, p.z)?;
            }
            e.flush()?;
            l.flush()
        };
        put().map_err(|e| format!("cannot write extrinsic.txt / landmarks.txt: {e}"))
    }

    pub fn flush(&mut self) -> Result<(), String> {
        for w in [&mut self.trajectory, &mut self.keyframes, &mut self.nav, &mut self.imu_err] {
            w.flush().map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}
