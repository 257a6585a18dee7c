//! Where a run's images come from: a bag's camera messages, decoded on their own thread and handed
//! over through a bounded channel in bag order (a replay holds a few images, never the whole camera
//! stream), or images pushed as they arrive (the ROS node), held in a short queue.
use super::error::RunError;
use crate::io::bag::BagReader;
use crate::io::ros_convert;
use crate::io::IoError;
use crate::vision::GrayImage;
use crossbeam_channel::{bounded, Receiver};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::thread::JoinHandle;

/// Images decoded ahead of the estimator.
const QUEUE: usize = 8;
/// Pushed images waiting for the IMU to reach their time: a camera ahead of the IMU by more than
/// this many frames loses its oldest (counted as dropped).
const PUSHED_QUEUE: usize = 4;

pub struct CameraMsg {
    /// Header stamp (camera clock); the record time when the message could not be decoded.
    pub t: f64,
    pub image: Result<GrayImage, String>,
}

pub enum CameraFeed {
    /// `live`: `recv` does not wait for the reader (the INS thread goes on; the image, when it
    /// comes, is a late one).
    Bag {
        rx: Option<Receiver<CameraMsg>>,
        reader: Option<JoinHandle<Result<Option<String>, IoError>>>,
        live: bool,
    },
    Pushed {
        queue: VecDeque<CameraMsg>,
        dropped: usize,
    },
}

impl CameraFeed {
    /// `live`: the reader steps back for the INS thread (`thread_priority`).
    pub fn spawn(bag: PathBuf, topic: String, live: bool) -> Self {
        let (tx, rx) = bounded(QUEUE);
        let reader = std::thread::Builder::new()
            .name("camera-reader".into())
            .spawn(move || {
                crate::thread_priority::step_back(crate::thread_priority::Worker::Pipeline, live);
                BagReader::stream(&bag, &[topic.as_str()], |m| {
                    let msg = match ros_convert::image(&m.msg_type, &m.data) {
                        Ok((t, image)) => CameraMsg { t, image: Ok(image) },
                        Err(e) => CameraMsg { t: m.time, image: Err(e.to_string()) },
                    };
                    // The receiver is gone when the replay stopped early: stop reading.
                    tx.send(msg).is_ok()
                })
            })
            .ok();
        CameraFeed::Bag { rx: Some(rx), reader, live }
    }

    /// Images pushed by someone else (the ROS node); `recv` does not wait.
    pub fn pushed() -> Self {
        CameraFeed::Pushed { queue: VecDeque::new(), dropped: 0 }
    }

    /// Adds a pushed image; the oldest goes when the queue is full.
    pub fn push(&mut self, msg: CameraMsg) {
        if let CameraFeed::Pushed { queue, dropped } = self {
            if queue.len() >= PUSHED_QUEUE {
                queue.pop_front();
                *dropped += 1;
            }
            queue.push_back(msg);
        }
    }

    /// Live, at the end: the images already read that the INS passed without taking (the reader
    /// was behind); counted as dropped.
    pub fn unread_before(&mut self, t: f64) -> usize {
        match self {
            CameraFeed::Bag { rx: Some(rx), live: true, .. } => rx.try_iter().filter(|m| m.t <= t).count(),
            _ => 0,
        }
    }

    /// Images dropped before the front end saw them (a full pushed queue).
    pub fn dropped(&self) -> usize {
        match self {
            CameraFeed::Pushed { dropped, .. } => *dropped,
            CameraFeed::Bag { .. } => 0,
        }
    }

    /// The next camera message (in bag order, waiting for the reader); None at the end, or when no
    /// pushed image is waiting.
    pub fn recv(&mut self) -> Option<CameraMsg> {
        match self {
            CameraFeed::Bag { rx, live: false, .. } => rx.as_ref()?.recv().ok(),
            CameraFeed::Bag { rx, live: true, .. } => rx.as_ref()?.try_recv().ok(),
            CameraFeed::Pushed { queue, .. } => queue.pop_front(),
        }
    }

    /// Stops the reader and waits for it; its warning (a damaged bag) or error.
    pub fn finish(&mut self) -> Result<Option<String>, RunError> {
        match self {
            CameraFeed::Bag { rx, reader, .. } => {
                *rx = None;
                match reader.take().map(|h| h.join()) {
                    Some(Ok(r)) => Ok(r?),
                    Some(Err(_)) => Err(RunError::Thread("the camera reader thread panicked".into())),
                    None => Err(RunError::Thread("the camera reader thread could not be started".into())),
                }
            }
            CameraFeed::Pushed { .. } => Ok(None),
        }
    }
}
