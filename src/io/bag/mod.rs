//! ROS 1 bags (format 2.0): a writer needing no ROS install, and a reader for replay built on the
//! `rosbag` crate (uncompressed, bz2 and lz4 chunks), which falls back to reading record by record
//! when the bag has no index.
pub mod reader;
mod unindexed;
pub mod writer;

pub use reader::BagReader;
pub use writer::BagWriter;

/// One message of a bag as the readers hand it over.
#[derive(Clone, Debug)]
pub struct BagMessage {
    pub topic: String,
    pub msg_type: String,
    /// Record (receive) time, s.
    pub time: f64,
    pub data: Vec<u8>,
}
