//! The error of the file and message adapters: which file, and what went wrong with it.
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error("cannot open {}: {source}", path.display())]
    Open { path: PathBuf, source: std::io::Error },
    #[error("cannot read {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot create {}: {source}", path.display())]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    /// The file is there, but what it holds is not what it should be.
    #[error("{}: {why}", path.display())]
    Content { path: PathBuf, why: String },
    /// A config written by a converter that would not load.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// A message (bag record, ROS message, image) that does not decode.
    #[error("{0}")]
    Decode(String),
}

impl IoError {
    pub fn open(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        IoError::Open { path: path.as_ref().to_path_buf(), source }
    }
    pub fn read(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        IoError::Read { path: path.as_ref().to_path_buf(), source }
    }
    pub fn create(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        IoError::Create { path: path.as_ref().to_path_buf(), source }
    }
    pub fn write(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        IoError::Write { path: path.as_ref().to_path_buf(), source }
    }
    pub fn content(path: impl AsRef<Path>, why: impl std::fmt::Display) -> Self {
        IoError::Content { path: path.as_ref().to_path_buf(), why: why.to_string() }
    }
    pub fn decode(why: impl std::fmt::Display) -> Self {
        IoError::Decode(why.to_string())
    }
}
