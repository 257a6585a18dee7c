//! Where a run's images come from: a bag's camera messages, decoded on their own thread and handed
//! over through a bounded channel in bag order (a replay holds a few images, never the whole camera
//! stream), or images pushed as they arrive (the ROS node), held in a short queue. With a stereo
//! pair's second topic the reader pairs the two by their exact header stamp (one trigger): a cam0
//! image without its partner goes on alone, a cam1 image without one is counted and dropped.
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
    /// Stereo: the pair's cam1 image at the same stamp (None: none came with it, or mono).
    pub image1: Option<Result<GrayImage, String>>,
    /// Stereo: cam1 images without a cam0 partner dropped since the message before.
    pub lone1: usize,
}

impl CameraMsg {
    pub fn mono(t: f64, image: Result<GrayImage, String>) -> Self {
        Self { t, image, image1: None, lone1: 0 }
    }
}

/// cam1 images held for a cam0 partner that has not come yet (the two topics interleave in a bag by
/// record time, which a driver's stamps need not follow exactly).
const PAIR_WAIT: usize = 4;

/// Pairs the two cameras' messages by stamp as they are read (a bag's or a live node's).
#[derive(Default)]
pub struct Pairing {
    /// A cam0 message waiting for its cam1 partner.
    cam0: Option<CameraMsg>,
    cam1: VecDeque<(f64, Result<GrayImage, String>)>,
    lone1: usize,
}

impl Pairing {
    /// Takes one decoded message of either camera; returns the cam0 messages now complete.
    pub fn push(&mut self, second: bool, t: f64, image: Result<GrayImage, String>) -> Vec<CameraMsg> {
        let mut out = Vec::new();
        if second {
            match self.cam0.take() {
                Some(mut m) if m.t == t => {
                    m.image1 = Some(image);
                    // cam1 images older than this pair have no partner coming (cam0 is in order).
                    let before = self.cam1.len();
                    self.cam1.retain(|(t1, _)| *t1 > t);
                    self.lone1 += before - self.cam1.len();
                    out.push(self.stamp_lone(m));
                }
                other => {
                    self.cam0 = other;
                    if self.cam1.len() >= PAIR_WAIT {
                        self.cam1.pop_front();
                        self.lone1 += 1;
                    }
                    self.cam1.push_back((t, image));
                }
            }
            return out;
        }
        // A newer cam0 image: the one waiting has no partner coming.
        out.extend(self.cam0.take().map(|m| self.stamp_lone(m)));
        let mut m = CameraMsg::mono(t, image);
        if let Some(k) = self.cam1.iter().position(|(t1, _)| *t1 == t) {
            // cam1 images older than the partner found have none.
            self.lone1 += k;
            m.image1 = self.cam1.drain(..=k).next_back().map(|(_, img1)| img1);
            out.push(self.stamp_lone(m));
        } else {
            self.cam0 = Some(m);
        }
        out
    }

    fn stamp_lone(&mut self, mut m: CameraMsg) -> CameraMsg {
        m.lone1 = std::mem::take(&mut self.lone1);
        m
    }

    /// At the end: what still waits.
    pub fn finish(&mut self) -> Option<CameraMsg> {
        self.lone1 += self.cam1.len();
        self.cam1.clear();
        self.cam0.take().map(|m| self.stamp_lone(m))
    }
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
    /// `topic1`: a stereo pair's second camera, paired with `topic` by stamp.
    pub fn spawn(bag: PathBuf, topic: String, topic1: Option<String>, live: bool) -> Self {
        let (tx, rx) = bounded(QUEUE);
        let reader = std::thread::Builder::new()
            .name("camera-reader".into())
            .spawn(move || {
                crate::thread_priority::step_back(crate::thread_priority::Worker::Pipeline, live);
                let mut topics = vec![topic.as_str()];
                topics.extend(topic1.as_deref());
                let mut pairing = topic1.as_ref().map(|_| Pairing::default());
                let r = BagReader::stream(&bag, &topics, |m| {
                    let (t, image) = match ros_convert::image(&m.msg_type, &m.data) {
                        Ok((t, image)) => (t, Ok(image)),
                        Err(e) => (m.time, Err(e.to_string())),
                    };
                    let msgs = match pairing.as_mut() {
                        Some(p) => p.push(m.topic != topic, t, image),
                        None => vec![CameraMsg::mono(t, image)],
                    };
                    // The receiver is gone when the replay stopped early: stop reading.
                    msgs.into_iter().all(|msg| tx.send(msg).is_ok())
                });
                if let Some(last) = pairing.as_mut().and_then(|p| p.finish()) {
                    // Ignored when the replay has stopped: nobody waits for it.
                    let _ = tx.send(last);
                }
                r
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

#[cfg(test)]
mod tests {
    use super::*;

    fn img(v: u8) -> Result<GrayImage, String> {
        GrayImage::new(2, 2, vec![v; 4]).map_err(|e| e.to_string())
    }

    /// (t, cam1's grey level or None, cam1 images dropped before it) of each message out.
    fn run(input: &[(bool, f64)]) -> Vec<(f64, Option<u8>, usize)> {
        let mut p = Pairing::default();
        let mut out = Vec::new();
        for &(second, t) in input {
            out.extend(p.push(second, t, img(if second { 1 } else { 0 })));
        }
        out.extend(p.finish());
        out.iter().map(|m| (m.t, m.image1.as_ref().map(|i| i.as_ref().map(|g| g.data[0]).unwrap_or(99)), m.lone1)).collect()
    }

    #[test]
    fn pairs_by_exact_stamp_in_either_order() {
        assert_eq!(run(&[(false, 1.0), (true, 1.0), (true, 2.0), (false, 2.0)]), vec![(1.0, Some(1), 0), (2.0, Some(1), 0)]);
    }

    #[test]
    fn a_lone_cam0_goes_mono_and_a_lone_cam1_is_counted() {
        // cam1 of 1.0 lost, cam0 of 2.0 lost (its cam1 dropped with it), 3.0 paired, 4.0 alone at the end.
        let out = run(&[(false, 1.0), (true, 2.0), (false, 3.0), (true, 3.0), (false, 4.0)]);
        assert_eq!(out, vec![(1.0, None, 0), (3.0, Some(1), 1), (4.0, None, 0)]);
        // A cam1 stream far ahead: only the last few wait for a partner.
        let mut input: Vec<(bool, f64)> = (0..10).map(|k| (true, k as f64)).collect();
        input.push((false, 9.0));
        assert_eq!(run(&input), vec![(9.0, Some(1), 9)]);
    }
}
