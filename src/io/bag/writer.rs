//! Bag writer: uncompressed chunks of about 768 KiB (rosbag's default), per-chunk index records, and
//! the connection and chunk-info index at the end. Nothing depends on the wall clock, so the same
//! messages always give the same bytes.
use crate::io::ros_msgs::{to_ros_time, MsgType};
use crate::io::IoError;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
const CHUNK_SIZE: usize = 768 * 1024;
const BAG_HEADER_LEN: usize = 4096;

struct Conn {
    topic: String,
    ty: &'static MsgType,
}

struct ChunkInfo {
    pos: u64,
    start: (u32, u32),
    end: (u32, u32),
    counts: BTreeMap<u32, u32>,
}

pub struct BagWriter {
    out: BufWriter<File>,
    pos: u64,
    conns: Vec<Conn>,
    chunk: Vec<u8>,
    /// Per connection: (sec, nsec, offset in chunk) of its messages in the open chunk.
    index: BTreeMap<u32, Vec<(u32, u32, u32)>>,
    conn_in_chunk: Vec<bool>,
    chunk_times: Option<((u32, u32), (u32, u32))>,
    infos: Vec<ChunkInfo>,
    /// For the errors.
    path: std::path::PathBuf,
}

fn field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
    out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(value);
}

fn time_bytes(t: (u32, u32)) -> [u8; 8] {
    let mut b = [0u8; 8];
    b[..4].copy_from_slice(&t.0.to_le_bytes());
    b[4..].copy_from_slice(&t.1.to_le_bytes());
    b
}

fn record(out: &mut Vec<u8>, header: &[u8], data: &[u8]) {
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(header);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

impl BagWriter {
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let file = File::create(path).map_err(|e| IoError::create(path, e))?;
        let mut w = Self {
            out: BufWriter::new(file),
            pos: 0,
            conns: Vec::new(),
            chunk: Vec::new(),
            index: BTreeMap::new(),
            conn_in_chunk: Vec::new(),
            chunk_times: None,
            infos: Vec::new(),
            path: path.to_path_buf(),
        };
        let head = w.bag_header(0, 0, 0);
        w.emit(MAGIC)?;
        w.emit(&head)?;
        Ok(w)
    }

    fn emit(&mut self, b: &[u8]) -> Result<(), IoError> {
        self.out.write_all(b).map_err(|e| IoError::write(&self.path, e))?;
        self.pos += b.len() as u64;
        Ok(())
    }

    fn bag_header(&self, index_pos: u64, conns: u32, chunks: u32) -> Vec<u8> {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x03]);
        field(&mut h, "index_pos", &index_pos.to_le_bytes());
        field(&mut h, "conn_count", &conns.to_le_bytes());
        field(&mut h, "chunk_count", &chunks.to_le_bytes());
        let pad = BAG_HEADER_LEN - h.len() - 8;
        let mut out = Vec::new();
        record(&mut out, &h, &vec![b' '; pad]);
        out
    }

    fn connection_record(&self, id: u32) -> Vec<u8> {
        let c = &self.conns[id as usize];
        let mut h = Vec::new();
        field(&mut h, "op", &[0x07]);
        field(&mut h, "conn", &id.to_le_bytes());
        field(&mut h, "topic", c.topic.as_bytes());
        let mut d = Vec::new();
        field(&mut d, "topic", c.topic.as_bytes());
        field(&mut d, "type", c.ty.name.as_bytes());
        field(&mut d, "md5sum", c.ty.md5.as_bytes());
        field(&mut d, "message_definition", c.ty.definition.as_bytes());
        let mut out = Vec::new();
        record(&mut out, &h, &d);
        out
    }

    /// Registers a topic (idempotent for the same topic and type).
    pub fn connection(&mut self, topic: &str, ty: &'static MsgType) -> u32 {
        if let Some(i) = self.conns.iter().position(|c| c.topic == topic && c.ty.name == ty.name) {
            return i as u32;
        }
        self.conns.push(Conn { topic: topic.to_string(), ty });
        self.conn_in_chunk.push(false);
        (self.conns.len() - 1) as u32
    }

    pub fn write(&mut self, conn: u32, t: f64, data: &[u8]) -> Result<(), IoError> {
        if !self.conn_in_chunk[conn as usize] {
            let rec = self.connection_record(conn);
            self.chunk.extend_from_slice(&rec);
            self.conn_in_chunk[conn as usize] = true;
        }
        let time = to_ros_time(t);
        let offset = self.chunk.len() as u32;
        let mut h = Vec::new();
        field(&mut h, "op", &[0x02]);
        field(&mut h, "conn", &conn.to_le_bytes());
        field(&mut h, "time", &time_bytes(time));
        record(&mut self.chunk, &h, data);
        self.index.entry(conn).or_default().push((time.0, time.1, offset));
        self.chunk_times = Some(match self.chunk_times {
            None => (time, time),
            Some((a, b)) => (a.min(time), b.max(time)),
        });
        if self.chunk.len() >= CHUNK_SIZE {
            self.flush_chunk()?;
        }
        Ok(())
    }

    fn flush_chunk(&mut self) -> Result<(), IoError> {
        let Some((start, end)) = self.chunk_times.take() else { return Ok(()) };
        let pos = self.pos;
        let mut h = Vec::new();
        field(&mut h, "op", &[0x05]);
        field(&mut h, "compression", b"none");
        field(&mut h, "size", &(self.chunk.len() as u32).to_le_bytes());
        let mut out = Vec::new();
        record(&mut out, &h, &self.chunk);
        let mut counts = BTreeMap::new();
        for (conn, entries) in &self.index {
            let mut h = Vec::new();
            field(&mut h, "op", &[0x04]);
            field(&mut h, "ver", &1u32.to_le_bytes());
            field(&mut h, "conn", &conn.to_le_bytes());
            field(&mut h, "count", &(entries.len() as u32).to_le_bytes());
            let mut d = Vec::with_capacity(entries.len() * 12);
            for (s, ns, off) in entries {
                d.extend_from_slice(&s.to_le_bytes());
                d.extend_from_slice(&ns.to_le_bytes());
                d.extend_from_slice(&off.to_le_bytes());
            }
            record(&mut out, &h, &d);
            counts.insert(*conn, entries.len() as u32);
        }
        self.emit(&out)?;
        self.infos.push(ChunkInfo { pos, start, end, counts });
        self.chunk.clear();
        self.index.clear();
        self.conn_in_chunk.iter_mut().for_each(|c| *c = false);
        Ok(())
    }

    /// Writes the last chunk and the index, and completes the bag header.
    pub fn finish(mut self) -> Result<(), IoError> {
        self.flush_chunk()?;
        let index_pos = self.pos;
        let mut out = Vec::new();
        for id in 0..self.conns.len() as u32 {
            out.extend_from_slice(&self.connection_record(id));
        }
        for info in &self.infos {
            let mut h = Vec::new();
            field(&mut h, "op", &[0x06]);
            field(&mut h, "ver", &1u32.to_le_bytes());
            field(&mut h, "chunk_pos", &info.pos.to_le_bytes());
            field(&mut h, "start_time", &time_bytes(info.start));
            field(&mut h, "end_time", &time_bytes(info.end));
            field(&mut h, "count", &(info.counts.len() as u32).to_le_bytes());
            let mut d = Vec::new();
            for (c, n) in &info.counts {
                d.extend_from_slice(&c.to_le_bytes());
                d.extend_from_slice(&n.to_le_bytes());
            }
            record(&mut out, &h, &d);
        }
        self.emit(&out)?;
        let head = self.bag_header(index_pos, self.conns.len() as u32, self.infos.len() as u32);
        self.out.seek(SeekFrom::Start(MAGIC.len() as u64)).map_err(|e| IoError::write(&self.path, e))?;
        self.out.write_all(&head).map_err(|e| IoError::write(&self.path, e))?;
        self.out.flush().map_err(|e| IoError::write(&self.path, e))?;
        Ok(())
    }
}
