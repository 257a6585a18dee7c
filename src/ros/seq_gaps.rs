//! Messages lost before they reached the node, found from the publishers' numbering (`header.seq`).
//!
//! rosrust's subscriber drops a message when its 8-message connection queue is full (`tcpros_in`
//! says why; measured, with the node stopped for 200 ms every 0.3 s: 2249 of a bag's 8001 IMU
//! messages dropped at that line, 5752 + 2249 = 8001). The IMU and GNSS now come through the
//! node's own reader, which does not drop; what can still be lost (a publisher's queue that
//! overflowed while the node was stalled, a bag recorded with gaps) shows as a skip in the
//! numbering of a publisher that numbers its messages (every driver through roscpp or rospy, and
//! `rosbag play` of what they recorded), and is counted beside what arrived.

use std::collections::HashMap;

/// One topic's publishers, each by its caller id: the last number seen and whether it numbers its
/// messages at all (a publisher that leaves `seq` at 0 shows nothing).
#[derive(Default)]
pub struct SeqGaps {
    publishers: HashMap<String, Numbering>,
}

struct Numbering {
    last: u32,
    /// Seen two messages numbered one apart: the publisher numbers its messages.
    counts: bool,
}

impl SeqGaps {
    /// The message numbered `seq` from `publisher` arrived: how many of its numbers were skipped
    /// since the last one. A number that goes back (the publisher restarted, a bag played again,
    /// the count wrapped) starts the publisher afresh and counts nothing.
    pub fn arrived(&mut self, publisher: &str, seq: u32) -> u32 {
        let Some(n) = self.publishers.get_mut(publisher) else {
            self.publishers.insert(publisher.to_string(), Numbering { last: seq, counts: false });
            return 0;
        };
        let skipped = if seq > n.last {
            let missing = seq - n.last - 1;
            if missing == 0 {
                n.counts = true;
            }
            // Until the publisher has shown that it counts one by one, a step is not a loss.
            if n.counts {
                missing
            } else {
                0
            }
        } else {
            n.counts = false;
            0
        };
        n.last = seq;
        skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_skip_in_the_numbering_counts_the_messages_missing() {
        let mut g = SeqGaps::default();
        let got: Vec<u32> = [10, 11, 12, 15, 16, 20].iter().map(|&s| g.arrived("/play", s)).collect();
        assert_eq!(got, vec![0, 0, 0, 2, 0, 3]);
    }

    #[test]
    fn a_publisher_without_numbering_or_restarting_counts_nothing() {
        let mut g = SeqGaps::default();
        // seq left at 0 by the publisher.
        assert!((0..5).all(|_| g.arrived("/driver", 0) == 0));
        // Numbered in steps of 10 (not one by one): no evidence of a loss.
        assert!([0, 10, 20, 30].iter().all(|&s| g.arrived("/sparse", s) == 0));
        // A restart: back to 0, then counting again from there.
        let mut r = SeqGaps::default();
        let got: Vec<u32> = [500, 501, 0, 5, 6, 8].iter().map(|&s| r.arrived("/play", s)).collect();
        assert_eq!(got, vec![0, 0, 0, 0, 0, 1]);
    }

    #[test]
    fn two_publishers_on_one_topic_are_counted_apart() {
        let mut g = SeqGaps::default();
        let got: Vec<u32> =
            [("/a", 1), ("/b", 100), ("/a", 2), ("/b", 101), ("/a", 3), ("/b", 104)].iter().map(|&(p, s)| g.arrived(p, s)).collect();
        assert_eq!(got, vec![0, 0, 0, 0, 0, 2]);
    }
}
