//! Which node a frame or a fix goes to. A 10 Hz receiver and a 20 Hz camera give epochs a fraction
//! of a millisecond apart whenever the estimated time offset is not exactly zero; a node for each
//! would fill the window twice as fast and push the keyframes, and the landmarks anchored in them,
//! out of it (`euroc`: a longer window was then worse, not better). So a measurement just after the
//! newest node joins it, moved back to the node's time.
use crate::time::SAME_TIME_S;

/// A fix this soon after a keyframe joins the keyframe's node, moved back by the antenna's motion
/// over the gap as the INS has it (s).
pub const FIX_JOIN_S: f64 = 0.010;

/// A frame this soon after a node joins it, its features moved back to the node's time through their
/// velocities (s). Those are measured between frames, so the gap must stay short: joining frames
/// 5 ms after the fixes (`robot`'s time offset) made `robot` worse on every seed tried.
pub const FRAME_JOIN_S: f64 = 0.001;

/// What the newest node of the window already holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Anchor {
    pub visual: bool,
    pub gnss: bool,
}

/// Where a keyframe or an observation frame goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FramePlace {
    /// Into the newest node; its features are taken `shift_s` earlier, at the node's time.
    JoinNewest { shift_s: f64 },
    /// Nothing to add: an observation frame at the very time of a timeout node.
    Skip,
    /// A node of its own at the frame's time.
    NewNode,
}

/// `after_node`: the frame's time minus the newest node's (s).
pub fn place_frame(after_node: f64, anchor: Anchor, keyframe: bool) -> FramePlace {
    // Also a frame just before the node: a node inserted while the frame was on its way (a timeout
    // node at an IMU sample the image's time offset puts after it) cannot be rewound past, so the
    // frame joins it or is lost.
    let near = (-FRAME_JOIN_S..=FRAME_JOIN_S).contains(&after_node) && !anchor.visual;
    // Rounding may put the frame a hair before the node: no shift for that.
    let shift_s = if after_node < -SAME_TIME_S { after_node } else { after_node.max(0.0) };
    // An observation frame joins only a fix's node (which stays when the frame leaves it).
    if near && (keyframe || anchor.gnss) {
        FramePlace::JoinNewest { shift_s }
    } else if near && after_node <= SAME_TIME_S {
        FramePlace::Skip
    } else {
        FramePlace::NewNode
    }
}

/// Where a node due now goes (a fix, a frame, or a timeout with neither).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodePlace {
    /// Nothing was integrated since the newest node (a fix at the time a timeout node was just
    /// inserted): the measurement joins that node instead of being lost.
    AttachNewest,
    /// A fix just after a keyframe: it joins the keyframe's node, moved back by the antenna's motion.
    FixJoinsKeyframe,
    NewNode,
}

/// `since_node_s`: the IMU time integrated since the newest node.
pub fn place_node(since_node_s: f64, anchor: Anchor, fix: bool, frame: bool) -> NodePlace {
    if since_node_s <= SAME_TIME_S {
        NodePlace::AttachNewest
    } else if fix && !frame && since_node_s <= FIX_JOIN_S && anchor.visual && !anchor.gnss {
        NodePlace::FixJoinsKeyframe
    } else {
        NodePlace::NewNode
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEYFRAME_NODE: Anchor = Anchor { visual: true, gnss: false };
    const FIX_NODE: Anchor = Anchor { visual: false, gnss: true };
    const TIMEOUT_NODE: Anchor = Anchor { visual: false, gnss: false };

    #[test]
    fn a_frame_just_after_a_fix_joins_its_node_shifted_back() {
        assert_eq!(place_frame(0.0004, FIX_NODE, true), FramePlace::JoinNewest { shift_s: 0.0004 });
        // An observation frame too: the fix's node stays when the frame leaves it.
        assert_eq!(place_frame(0.0004, FIX_NODE, false), FramePlace::JoinNewest { shift_s: 0.0004 });
        // Rounding may put the frame a hair before the node: no negative shift.
        assert_eq!(place_frame(-5e-7, FIX_NODE, true), FramePlace::JoinNewest { shift_s: 0.0 });
    }

    #[test]
    fn a_frame_further_away_or_after_another_frame_gets_its_own_node() {
        assert_eq!(place_frame(0.002, FIX_NODE, true), FramePlace::NewNode);
        assert_eq!(place_frame(-0.002, FIX_NODE, true), FramePlace::NewNode);
        assert_eq!(place_frame(-0.002, TIMEOUT_NODE, true), FramePlace::NewNode);
        // A node that has a frame already takes no second one.
        assert_eq!(place_frame(0.0004, KEYFRAME_NODE, true), FramePlace::NewNode);
    }

    #[test]
    fn an_observation_frame_joins_no_timeout_node() {
        assert_eq!(place_frame(0.0, TIMEOUT_NODE, false), FramePlace::Skip);
        assert_eq!(place_frame(0.0005, TIMEOUT_NODE, false), FramePlace::NewNode);
        assert_eq!(place_frame(0.0005, TIMEOUT_NODE, true), FramePlace::JoinNewest { shift_s: 0.0005 });
    }

    /// A keyframe 0.5 ms before a timeout node the IMU inserted while the image was on its way (the
    /// image's time offset puts its time before that sample's): it joins the node, its features
    /// moved forward to the node's time, instead of being dropped as late.
    #[test]
    fn a_keyframe_just_before_a_node_without_a_frame_joins_it() {
        assert_eq!(place_frame(-0.0005, TIMEOUT_NODE, true), FramePlace::JoinNewest { shift_s: -0.0005 });
        assert_eq!(place_frame(-0.0005, FIX_NODE, false), FramePlace::JoinNewest { shift_s: -0.0005 });
        assert_eq!(place_frame(-0.0005, TIMEOUT_NODE, false), FramePlace::Skip);
        assert_eq!(place_frame(-0.0005, KEYFRAME_NODE, true), FramePlace::NewNode);
    }

    #[test]
    fn a_fix_just_after_a_keyframe_joins_it_once() {
        assert_eq!(place_node(0.008, KEYFRAME_NODE, true, false), NodePlace::FixJoinsKeyframe);
        assert_eq!(place_node(0.012, KEYFRAME_NODE, true, false), NodePlace::NewNode);
        assert_eq!(place_node(0.008, Anchor { visual: true, gnss: true }, true, false), NodePlace::NewNode);
        assert_eq!(place_node(0.008, FIX_NODE, true, false), NodePlace::NewNode);
        // A keyframe due with the fix is a node of its own.
        assert_eq!(place_node(0.008, KEYFRAME_NODE, true, true), NodePlace::NewNode);
    }

    #[test]
    fn nothing_integrated_attaches_to_the_newest_node() {
        assert_eq!(place_node(0.0, TIMEOUT_NODE, true, false), NodePlace::AttachNewest);
        assert_eq!(place_node(5e-7, KEYFRAME_NODE, false, true), NodePlace::AttachNewest);
        assert_eq!(place_node(0.5, TIMEOUT_NODE, false, false), NodePlace::NewNode);
    }
}
