//! ROS 1 bags (format 2.0): a writer needing no ROS install, and a reader for replay built on the
//! `rosbag` crate (uncompressed, bz2 and lz4 chunks), which falls back to reading record by record
//! when the bag has no index.
pub mod reader;
mod unindexed;
pub mod writer;

pub use reader::{BagMessage, BagReader};
pub use writer::BagWriter;
