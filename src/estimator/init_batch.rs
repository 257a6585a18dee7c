//! The initialization's GNSS/INS batch as a window (seed III.B): nodes at the start of the motion and
//! at every fix since, joined by preintegrations of the samples between them, the first node held by
//! the initialization's prior.
use super::factors::LinearPrior;
use super::initialization::InitResult;
use super::state::{Key, Node};
use super::window::{SlidingWindow, WindowConfig};
use crate::imu::ins::{EarthModel, NavState};
use crate::imu::{ImuErrorModel, ImuSample, Preintegration};
use crate::solver::BlockKind;
use crate::time::SAME_TIME_S;
use nalgebra::{DMatrix, DVector};

/// The batch window; None when it has no node.
pub fn batch_window(res: &InitResult, earth: &EarthModel, noise: ImuErrorModel, window_cfg: &WindowConfig) -> Option<SlidingWindow> {
    let mut window = SlidingWindow::new(window_cfg.clone());
    let mut samples = res.samples.iter().peekable();
    let mut before: Option<ImuSample> = None;
    let mut prev_state: Option<NavState> = None;
    for (state, fix) in &res.nodes {
        let state = *state;
        let pre = prev_state.map(|p| {
            let mut pre = Preintegration::at_node(&p, earth, noise, before);
            while let Some(s) = samples.next_if(|s| s.t <= state.t + SAME_TIME_S) {
                if s.t > p.t + SAME_TIME_S {
                    pre.add(s);
                    before = Some(*s);
                }
            }
            pre
        });
        if pre.as_ref().map(|p| p.dt <= 0.0).unwrap_or(false) {
            continue;
        }
        window.push(&state, pre, *fix);
        prev_state = Some(state);
    }
    let first = window.nodes().next().cloned()?;
    let mut first_res = res.clone();
    first_res.state = first.nav();
    window.add_prior(initial_prior(&first_res, &first), vec![Key::Pose(first.id), Key::SpeedBias(first.id)]);
    Some(window)
}

/// The first node's prior: position, world-frame attitude (tilt and yaw), velocity and biases.
fn initial_prior(res: &InitResult, node: &Node) -> LinearPrior {
    let r_wb = res.state.q_wb.to_rotation_matrix().into_inner();
    // Attitude errors in the world frame: dtheta_w = R_wb dtheta_b.
    let mut j = DMatrix::<f64>::zeros(15, 15);
    for i in 0..3 {
        j[(i, i)] = 1.0 / res.std_p[i];
    }
    let att = nalgebra::Matrix3::from_diagonal(&res.std_att_w.map(|s| 1.0 / s)) * r_wb;
    j.view_mut((3, 3), (3, 3)).copy_from(&att);
    for i in 6..9 {
        j[(i, i)] = 1.0 / res.std_v;
    }
    for i in 9..12 {
        j[(i, i)] = 1.0 / res.std_bg;
    }
    for i in 12..15 {
        j[(i, i)] = 1.0 / res.std_ba;
    }
    LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(9)], vec![node.pose.to_vec(), node.sb.to_vec()], DVector::zeros(15), j)
}
