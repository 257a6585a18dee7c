//! Bag reader for replay: every message of the wanted topics, in time order, with its type, from
//! uncompressed, bz2 or lz4 chunks. A damaged chunk is skipped with a warning; a damaged record
//! between chunks ends the reading, keeping what was read before it.
use super::BagMessage;
use crate::io::IoError;
use rosbag::{ChunkRecord, MessageRecord, RosBag};
use std::collections::HashMap;
use std::path::Path;

pub struct BagReader;

/// Why the header's `index_pos` cannot be used, if it cannot: the `rosbag` crate slices the file there
/// without checking it, so a truncated or unindexed bag (a recorder that was killed) or a damaged
/// header would panic in it; such a bag is read record by record instead (`unindexed`).
fn index_problem(path: &Path) -> Result<Option<String>, IoError> {
    use std::io::Read;
    let len = std::fs::metadata(path).map_err(|e| IoError::open(path, e))?.len();
    let mut head = vec![0u8; 4096 + 13];
    let mut f = std::fs::File::open(path).map_err(|e| IoError::open(path, e))?;
    let n = f.read(&mut head).map_err(|e| IoError::read(path, e))?;
    let head = &head[..n];
    if !head.starts_with(b"#ROSBAG V2.0\n") || head.len() < 17 {
        return Err(IoError::content(path, "not a ROS 1 bag (format 2.0)"));
    }
    let hlen = u32::from_le_bytes([head[13], head[14], head[15], head[16]]) as usize;
    let fields = head.get(17..17 + hlen).ok_or_else(|| IoError::content(path, "bag header truncated"))?;
    let mut i = 0;
    let mut index_pos = None;
    while i + 4 <= fields.len() {
        let flen = u32::from_le_bytes([fields[i], fields[i + 1], fields[i + 2], fields[i + 3]]) as usize;
        let Some(f) = fields.get(i + 4..i + 4 + flen) else { break };
        if let Some(v) = f.strip_prefix(b"index_pos=") {
            if v.len() == 8 {
                let mut b = [0u8; 8];
                b.copy_from_slice(v);
                index_pos = Some(u64::from_le_bytes(b));
            }
        }
        i += 4 + flen;
    }
    // The index comes after the bag header record (its header, then its data: the padding): one
    // that points into the header would have the crate slice backwards.
    let data_len = head.get(17 + hlen..21 + hlen).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
    let header_end = data_len.map(|d| 13 + 4 + hlen as u64 + 4 + d).unwrap_or(u64::MAX);
    Ok(match index_pos {
        // What a recorder writes first and fixes when it closes the bag.
        Some(0) => Some("has no index (index_pos 0: a recording that was not closed)".to_string()),
        Some(p) if p >= len => {
            Some(format!("points to an index past its end (index_pos {p} in {len} bytes: a cut-off file or a damaged header)"))
        }
        Some(p) if p < header_end => Some(format!("points to an index inside its own header (index_pos {p}: a damaged header)")),
        Some(_) => None,
        None => Some("has a damaged header (no index_pos)".to_string()),
    })
}

impl BagReader {
    /// All messages on `topics` (all topics when empty), sorted by record time; plus a warning when
    /// the bag is damaged after some point.
    pub fn read(path: &Path, topics: &[&str]) -> Result<(Vec<BagMessage>, Option<String>), IoError> {
        let mut out = Vec::new();
        let warning = Self::stream(path, topics, |m| {
            out.push(m);
            true
        })?;
        out.sort_by(|a, b| a.time.total_cmp(&b.time));
        Ok((out, warning))
    }

    /// Calls `f` with each message of `topics` (all when empty) in the bag's chunk order, without
    /// holding the bag in memory (a camera bag is gigabytes); `f` returns false to stop. Returns a
    /// warning when the bag is damaged.
    pub fn stream(path: &Path, topics: &[&str], mut f: impl FnMut(BagMessage) -> bool) -> Result<Option<String>, IoError> {
        if let Some(why) = index_problem(path)? {
            return super::unindexed::stream(path, &why, topics, f);
        }
        let bag = RosBag::new(path).map_err(|e| IoError::open(path, e))?;
        let mut conns: HashMap<u32, (String, String)> = HashMap::new();
        let mut warning = None;
        let mut damaged = 0;
        let mut n = 0usize;
        'chunks: for rec in bag.chunk_records() {
            let chunk = match rec {
                Ok(ChunkRecord::Chunk(c)) => c,
                Ok(ChunkRecord::IndexData(_)) => continue,
                Err(e) => {
                    warning = Some(format!("bag {} is damaged ({e}); read {n} messages before it", path.display()));
                    break;
                }
            };
            for m in chunk.messages() {
                match m {
                    Ok(MessageRecord::Connection(c)) => {
                        conns.insert(c.id, (c.topic.to_string(), c.tp.to_string()));
                    }
                    Ok(MessageRecord::MessageData(d)) => {
                        let Some((topic, ty)) = conns.get(&d.conn_id) else { continue };
                        if topics.is_empty() || topics.contains(&topic.as_str()) {
                            let time = crate::time::from_ns(d.time);
                            n += 1;
                            if !f(BagMessage { topic: topic.clone(), msg_type: ty.clone(), time, data: d.data.to_vec() }) {
                                return Ok(warning);
                            }
                        }
                    }
                    Err(e) => {
                        damaged += 1;
                        warning = Some(format!("bag {}: {damaged} damaged chunk(s) skipped (last: {e})", path.display()));
                        continue 'chunks;
                    }
                }
            }
        }
        Ok(warning)
    }
}
