//! Camera messages of a bag, decoded on their own thread and handed over through a bounded channel
//! in bag order: the replay holds a few images, never the whole camera stream.
use crate::io::bag::BagReader;
use crate::io::ros_convert;
use crate::vision::GrayImage;
use crossbeam_channel::{bounded, Receiver};
use std::path::PathBuf;
use std::thread::JoinHandle;

/// Images decoded ahead of the estimator.
const QUEUE: usize = 8;

pub struct CameraMsg {
    /// Header stamp (camera clock); the record time when the message could not be decoded.
    pub t: f64,
    pub image: Result<GrayImage, String>,
}

pub struct CameraFeed {
    pub rx: Option<Receiver<CameraMsg>>,
    reader: Option<JoinHandle<Result<Option<String>, String>>>,
    /// Live (a ROS subscriber feeds the channel): never wait for an image.
    live: bool,
}

impl CameraFeed {
    pub fn spawn(bag: PathBuf, topic: String) -> Self {
        let (tx, rx) = bounded(QUEUE);
        let reader = std::thread::Builder::new()
            .name("camera-reader".into())
            .spawn(move || {
                BagReader::stream(&bag, &[topic.as_str()], |m| {
                    let msg = match ros_convert::image(&m.msg_type, &m.data) {
                        Ok((t, image)) => CameraMsg { t, image: Ok(image) },
                        Err(e) => CameraMsg { t: m.time, image: Err(e) },
                    };
                    // The receiver is gone when the replay stopped early: stop reading.
                    tx.send(msg).is_ok()
                })
            })
            .ok();
        Self { rx: Some(rx), reader, live: false }
    }

    /// Images pushed by someone else (the ROS node's subscriber); `recv` does not wait.
    pub fn live(rx: Receiver<CameraMsg>) -> Self {
        Self { rx: Some(rx), reader: None, live: true }
    }

    /// The next camera message in bag order; None at the end.
    pub fn recv(&self) -> Option<CameraMsg> {
        let rx = self.rx.as_ref()?;
        if self.live {
            rx.try_recv().ok()
        } else {
            rx.recv().ok()
        }
    }

    /// Stops the reader and waits for it; its warning (a damaged bag) or error.
    pub fn finish(&mut self) -> Result<Option<String>, String> {
        self.rx = None;
        match self.reader.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err("the camera reader thread panicked".into()),
            None if self.live => Ok(None),
            None => Err("the camera reader thread could not be started".into()),
        }
    }
}
