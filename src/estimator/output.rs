//! What the navigator hands out: one queue of events in the order they happened, and the run's
//! figures for summary.json.
use super::state::Node;
use super::window::NewestMarginal;
use crate::geometry::{Extrinsic, Vec3};
use crate::imu::NavState;

#[derive(Clone, Debug)]
pub enum NavEvent {
    /// The INS state after an IMU sample: the real-time output.
    State(NavState),
    /// A node that left the window, at its final estimate.
    Final(Node),
    /// After an optimization with reprojection factors: its time, the camera extrinsic and time
    /// offset (s) then.
    /// `stereo`: a pair's `[t_10, q_10]` (`x_c1 = R_10 x_c0 + t_10`, Kalibr's `T_cn_cnm1`).
    Calibration { t: f64, extrinsic: Extrinsic, td: f64, stereo: Option<[f64; 7]> },
    /// A landmark that left the window, at its final position in the world frame.
    MapPoint { id: u64, p_w: Vec3 },
    /// Started without GNSS: the 4-DoF transform from the camera/IMU frame W into the world
    /// (`x_G = Rz(yaw) x_W + t_gw`) at a fix, and the stage it is in (`tgw.txt`).
    FrameTransform { t: f64, yaw: f64, t_gw: Vec3, yaw_std: f64, fixes: usize, stage: FrameStage },
    /// After a window solve (`output_covariance`): the newest node and its marginal covariance.
    Marginal(NewestMarginal),
    /// At the end: every node of the run after the final full-graph solve, oldest first.
    History(Vec<NavState>),
}

/// Seed 002's stages of the frame transform of a start without GNSS.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameStage {
    /// Fitted in closed form to the fixes paired with the INS (`align_4dof`); the fixes are not in
    /// the window.
    Fitting,
    /// A variable of the window, the fixes entering through it (`GnssFrameFactor`); its std is the
    /// window's.
    Estimating,
    /// Fixed: the estimate moved into the GNSS frame.
    Fixed,
}

impl FrameStage {
    pub fn as_str(&self) -> &'static str {
        match self {
            FrameStage::Fitting => "fitting",
            FrameStage::Estimating => "estimating",
            FrameStage::Fixed => "fixed",
        }
    }
}

/// The run's figures (summary.json).
#[derive(Clone, Debug, Default)]
pub struct NavStats {
    /// Each window solve's time, ms.
    pub fgo_ms: Vec<f64>,
    /// Fixes that entered the window.
    pub gnss_used: usize,
    /// The start of the first IMU interval, and the time the initialization completed (s).
    pub first_imu_t: Option<f64>,
    pub init_done_t: Option<f64>,
    pub init_method: Option<&'static str>,
    /// The yaw std (rad) the initialization claimed for the heading it started with.
    pub init_heading_std: Option<f64>,
    /// Landmarks with an observation in each keyframe, after its optimization.
    pub landmarks_per_keyframe: Vec<usize>,
    /// The camera's noise (px) after each optimization with reprojection factors.
    pub reprojection_std_px: Vec<f64>,
    /// The final full-graph solve: nodes, solver seconds, whether usable, bytes the history held.
    pub history: Option<HistoryStats>,
    /// Long GNSS dropouts (`dropout`): what the returns after them did.
    pub dropouts: DropoutStats,
}

#[derive(Clone, Debug, Default, serde::Serialize, PartialEq)]
pub struct DropoutStats {
    /// Position alignments at the first fix kept after a dropout, and the largest (the window's move
    /// onto it, m).
    pub aligned: usize,
    pub largest_alignment_m: f64,
    /// Full-graph solves whose result was taken, and the largest move of the window they made (m).
    pub full_solves: usize,
    pub largest_solve_move_m: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct HistoryStats {
    pub nodes: usize,
    pub iterations: usize,
    pub solve_s: f64,
    pub usable: bool,
    pub reweighted_fixes: usize,
    pub heap_mb: f64,
}
