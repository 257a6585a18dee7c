//! Why a run stopped: its config, its input, or the run itself (a thread that could not start or
//! panicked, a mode the input cannot serve).
use crate::config::ConfigError;
use crate::io::IoError;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Io(#[from] IoError),
    /// What was asked does not fit the input (a camera mode without images, a bag without IMU).
    #[error("{0}")]
    Input(String),
    /// A thread of the run could not start, or panicked.
    #[error("{0}")]
    Thread(String),
    /// The ROS node: the master is not reachable, a topic cannot be subscribed.
    #[error("{0}")]
    Ros(String),
}
