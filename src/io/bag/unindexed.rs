//! Reading a bag without its index, record by record in file order: what a recorder leaves when it
//! is killed (`rosbag record`'s `.bag.active`, whose header still says `index_pos=0`) or when the
//! file was cut off. The `rosbag` crate needs the index; `rosbag reindex` needs a ROS install. Chunks
//! (uncompressed, lz4 or bz2) are read up to the last complete message.
use super::BagMessage;
use crate::io::IoError;
use std::collections::HashMap;
use std::io::{BufReader, Read};
use std::path::Path;

const OP_MESSAGE_DATA: u8 = 0x02;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// A record's header fields (`name=value`, each behind its u32 length).
fn fields(header: &[u8]) -> HashMap<&[u8], &[u8]> {
    let mut out = HashMap::new();
    let mut i = 0;
    while i + 4 <= header.len() {
        let len = u32::from_le_bytes([header[i], header[i + 1], header[i + 2], header[i + 3]]) as usize;
        let Some(f) = header.get(i + 4..i + 4 + len) else { break };
        if let Some(eq) = f.iter().position(|&b| b == b'=') {
            out.insert(&f[..eq], &f[eq + 1..]);
        }
        i += 4 + len;
    }
    out
}

fn u32_of(v: Option<&&[u8]>) -> Option<u32> {
    let v = v?;
    (v.len() == 4).then(|| u32::from_le_bytes([v[0], v[1], v[2], v[3]]))
}

/// The next record of `r`: header, data and whether the file ended inside the data (a cut-off
/// chunk still holds complete messages). None at the end of the file or inside a header.
fn next_record(r: &mut impl Read) -> Option<(Vec<u8>, Vec<u8>, bool)> {
    let read_block = |r: &mut dyn Read| -> Option<(Vec<u8>, bool)> {
        let mut len = [0u8; 4];
        r.read_exact(&mut len).ok()?;
        let len = u32::from_le_bytes(len) as u64;
        // No record of a sane bag is near 2 GiB: a garbage length is the end, not an allocation.
        if len > (1 << 31) {
            return None;
        }
        let mut buf = Vec::new();
        r.take(len).read_to_end(&mut buf).ok()?;
        let cut = (buf.len() as u64) < len;
        Some((buf, cut))
    };
    let (header, cut) = read_block(r)?;
    if cut {
        return None;
    }
    let (data, cut) = read_block(r)?;
    Some((header, data, cut))
}

/// A chunk's records, decompressed: what decompresses of a cut-off chunk, at most `size` bytes (the
/// chunk header's own figure, so that a damaged chunk cannot inflate without end). None for an
/// unknown compression.
fn decompress(compression: &[u8], data: Vec<u8>, size: u64) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    let mut read_all = |r: Box<dyn Read + '_>| {
        let mut r = r.take(size);
        // Keep what decoded before an error (the end of a cut-off chunk).
        let mut buf = [0u8; 1 << 16];
        while let Ok(n) = r.read(&mut buf) {
            if n == 0 {
                break;
            }
            out.extend_from_slice(&buf[..n]);
        }
    };
    match compression {
        b"none" => return Some(data),
        b"lz4" => read_all(Box::new(lz4::Decoder::new(&data[..]).ok()?)),
        b"bz2" => read_all(Box::new(bzip2::read::BzDecoder::new(&data[..]))),
        _ => return None,
    }
    Some(out)
}

/// Records inside a chunk's (decompressed) data.
fn chunk_records(data: &[u8]) -> Vec<(&[u8], &[u8])> {
    let mut out = Vec::new();
    let mut i = 0;
    let block = |i: usize| -> Option<(&[u8], usize)> {
        let len = u32::from_le_bytes(data.get(i..i + 4)?.try_into().ok()?) as usize;
        Some((data.get(i + 4..i + 4 + len)?, i + 4 + len))
    };
    while let Some((h, j)) = block(i) {
        let Some((d, k)) = block(j) else { break };
        out.push((h, d));
        i = k;
    }
    out
}

/// Streams the messages on `topics` (all when empty) in file order; returns a warning (starting
/// with `why` the index was not used) when chunks were skipped or the file ends inside a record.
pub fn stream(path: &Path, why: &str, topics: &[&str], mut f: impl FnMut(BagMessage) -> bool) -> Result<Option<String>, IoError> {
    let name = path.display();
    let file = std::fs::File::open(path).map_err(|e| IoError::open(path, e))?;
    let mut r = BufReader::with_capacity(1 << 20, file);
    let mut magic = [0u8; 13];
    r.read_exact(&mut magic).map_err(|e| IoError::read(path, e))?;
    if &magic != b"#ROSBAG V2.0\n" {
        return Err(IoError::content(path, "not a ROS 1 bag (format 2.0)"));
    }
    let mut conns: HashMap<u32, (String, String)> = HashMap::new();
    let (mut chunks, mut unknown, mut n) = (0usize, 0usize, 0usize);
    let mut cut = false;
    while let Some((header, data, cut_here)) = next_record(&mut r) {
        cut = cut_here;
        let h = fields(&header);
        if h.get(&b"op"[..]).copied() != Some(&[OP_CHUNK][..]) {
            continue;
        }
        let size = u32_of(h.get(&b"size"[..])).map(u64::from).unwrap_or(1 << 31);
        let Some(data) = h.get(&b"compression"[..]).and_then(|c| decompress(c, data, size)) else {
            unknown += 1;
            continue;
        };
        chunks += 1;
        for (rh, rd) in chunk_records(&data) {
            let rh = fields(rh);
            match rh.get(&b"op"[..]).and_then(|o| o.first()).copied() {
                Some(OP_CONNECTION) => {
                    let (Some(id), Some(topic)) = (u32_of(rh.get(&b"conn"[..])), rh.get(&b"topic"[..])) else { continue };
                    let ty = fields(rd).get(&b"type"[..]).map(|t| String::from_utf8_lossy(t).into_owned()).unwrap_or_default();
                    conns.insert(id, (String::from_utf8_lossy(topic).into_owned(), ty));
                }
                Some(OP_MESSAGE_DATA) => {
                    let (Some(id), Some(t)) = (u32_of(rh.get(&b"conn"[..])), rh.get(&b"time"[..]).filter(|t| t.len() == 8)) else {
                        continue;
                    };
                    let Some((topic, ty)) = conns.get(&id) else { continue };
                    if topics.is_empty() || topics.contains(&topic.as_str()) {
                        let sec = u32::from_le_bytes([t[0], t[1], t[2], t[3]]);
                        let nsec = u32::from_le_bytes([t[4], t[5], t[6], t[7]]);
                        n += 1;
                        if !f(BagMessage {
                            topic: topic.clone(),
                            msg_type: ty.clone(),
                            time: crate::time::from_sec_nsec(sec.into(), nsec.into()),
                            data: rd.to_vec(),
                        }) {
                            return Ok(None);
                        }
                    }
                }
                _ => {}
            }
        }
    }
    let mut warning = format!("bag {name} {why}: read {n} messages from {chunks} chunks in file order");
    if cut {
        warning += ", the last one cut off";
    }
    if unknown > 0 {
        warning += &format!("; {unknown} chunks of an unknown compression skipped");
    }
    Ok(Some(warning))
}
