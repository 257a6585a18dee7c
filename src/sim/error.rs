//! Why a sequence could not be simulated: its spec (a field named), or the files it reads and writes.
use crate::config::ConfigError;
use crate::io::IoError;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario spec: an unknown field, a value out of range, a track too short; one line.
    #[error("{0}")]
    Spec(String),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Config(#[from] ConfigError),
}

impl From<&str> for SimError {
    fn from(why: &str) -> Self {
        SimError::Spec(why.to_string())
    }
}

impl From<String> for SimError {
    fn from(why: String) -> Self {
        SimError::Spec(why)
    }
}
