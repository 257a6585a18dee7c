//! The IC-GVINS nav output: `0 t lat[deg] lon[deg] h[m] vN vE vD[m/s] roll pitch yaw[deg]` per
//! IMU sample (the leading 0 is IC-GVINS's GPS week column, which we do not invent).
use crate::geo::LocalFrame;
use crate::geometry::{euler_zyx, Quat};
use crate::imu::NavState;
use std::io::Write;

pub fn write_state(w: &mut impl Write, frame: &LocalFrame, s: &NavState) -> std::io::Result<()> {
    let g = frame.to_geodetic(&s.p_wb);
    let r_wn = frame.r_wn(&s.p_wb);
    let v = r_wn.transpose() * s.v_wb;
    // Attitude relative to the local NED at the current point.
    let q_nb = Quat::from_matrix(&r_wn.transpose()) * s.q_wb;
    let e = euler_zyx(&q_nb);
    writeln!(
        w,
        "0 {:.9} {:.11} {:.11} {:.4} {:.5} {:.5} {:.5} {:.6} {:.6} {:.6}",
        s.t,
        g.lat.to_degrees(),
        g.lon.to_degrees(),
        g.h,
        v.x,
        v.y,
        v.z,
        e.x.to_degrees(),
        e.y.to_degrees(),
        e.z.to_degrees()
    )
}
