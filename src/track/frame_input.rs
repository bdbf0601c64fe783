//! What one frame gives the tracking core (`core.rs`) and its similarity stages: the
//! detections taking part, their descriptors, the view — in a file of its own so that the core
//! and the similarity both import it, not each other.

use crate::detection::Detection;
use crate::geometry::Ltrb;

/// Most track x detection pairs of one frame's dense similarity matrix (128 MB of f32).
pub const MAX_PAIRS: usize = 1 << 25;

/// One frame's input as the stages see it.
pub(super) struct FrameInput<'d> {
    pub t: usize,
    pub detections: &'d [Detection],
    /// The detections taking part: (index into `detections`, box), score and size filtered.
    pub all: Vec<(usize, Ltrb)>,
    /// The detections' descriptors; set once the frame's batch ran (after the similarity).
    pub appearance: Option<&'d [Vec<f32>]>,
    /// Whether descriptors come this frame (known before they arrive).
    pub with_appearance: bool,
    pub view: (f32, f32),
}

/// A frame's appearance descriptors as the tracker gets them.
pub enum FrameAppearance<'a> {
    /// None this frame (VCIL off).
    Off,
    /// Known now (the CPU twin, or the user's embeddings).
    Ready(&'a [Vec<f32>]),
    /// Recorded into the frame's batch; they arrive with its one round trip.
    Pending(crate::gpu::Pending<Vec<Vec<f32>>>),
}

impl FrameInput<'_> {
    /// Detection `di`'s descriptor, when there is one.
    pub(super) fn descriptor(&self, di: usize) -> Option<&[f32]> {
        self.appearance.and_then(|a| a.get(di)).map(Vec::as_slice)
    }
}
