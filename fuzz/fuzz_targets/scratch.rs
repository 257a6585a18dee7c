// Every reader takes a path, as users hand files over: each input goes to a per-process file in
// /dev/shm (memory, not disk) and the reader opens it.
use std::path::PathBuf;

pub fn file(data: &[u8], ext: &str) -> PathBuf {
    let dir = if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
    let p = dir.join(format!("icgvins-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&p, data).expect("fuzz scratch file");
    p
}
