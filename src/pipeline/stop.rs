//! A stop asked for from outside (Ctrl-C): the replay ends at the next IMU sample and the session
//! finishes its files as at the end of the data, so an interrupted run leaves complete outputs.
use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks the running replay to stop; true when a stop was asked for already.
pub fn request_stop() -> bool {
    STOP.swap(true, Ordering::SeqCst)
}

pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}
