//! What FHE hands out per frame: the homography to the previous frame, where it came from, and
//! the frame itself (so the caller needs no second copy).

use crate::geometry::BoxLTWH;
use crate::geometry::Homography;

/// Where a frame's homography came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Source {
    /// The first frame: the identity.
    First,
    /// A key frame with its own estimate.
    Key,
    /// A key frame estimated one frame late because the planned one failed.
    Rekey,
    /// Derived between key frames by the configured interpolation.
    Derived,
    /// Derived, but with too few guided matches for `Fit`/`Alpha`: time interpolation stood in.
    DerivedUnmeasured,
    /// Both key estimates failed: a similarity fitted to the matches stands in.
    FallbackSimilarity,
    /// Both key estimates failed and no similarity could be fitted: the identity.
    FallbackIdentity,
    /// The motion fitted to how the boxes moved ([`crate::track::box_motion`]), where the image
    /// gave a stand-in (any of the fallbacks above), the boxes judged the image's motion wrong
    /// (`track::motion_choice`) or there are no frames; `points` are the boxes that agreed.
    Boxes,
}

impl Source {
    /// True where the homography is a stand-in, not a measurement.
    pub fn is_fallback(&self) -> bool {
        matches!(
            self,
            Source::FallbackSimilarity | Source::FallbackIdentity | Source::DerivedUnmeasured
        )
    }

    /// True for frames with a full estimate of their own (key frames).
    pub fn is_key(&self) -> bool {
        matches!(self, Source::Key | Source::Rekey)
    }

    /// True where the boxes gave the motion ([`Source::Boxes`]).
    pub fn is_boxes(&self) -> bool {
        *self == Source::Boxes
    }

    /// True for frames derived between key frames.
    pub fn is_derived(&self) -> bool {
        matches!(self, Source::Derived | Source::DerivedUnmeasured)
    }
}

/// Diagnostics of one frame's homography.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct FrameDiag {
    /// 1-based frame number.
    pub frame: u32,
    /// Where the homography came from.
    pub source: Source,
    /// Guided matches used (derived frames) or RANSAC inliers (key frames).
    pub points: usize,
    /// Milliseconds spent on this frame's homography.
    pub ms: f64,
    /// Key frames: how well the homography explains the background around the detections'
    /// footprints (`None` on other frames, or without detections).
    pub footprint: Option<super::FootprintSupport>,
    /// The share of footprint matches explained by the key estimate this frame's motion comes
    /// from (offline: the key closing its interval, which the frame is derived towards; online:
    /// set on key frames only); `None` where not judged (too few footprint matches, a fallback).
    pub key_support: Option<f64>,
}

/// A frame whose homography is known: H(t-1 -> t) and what it came with.
pub struct Emitted {
    /// 0-based frame index.
    pub index: usize,
    /// H(t-1 -> t): maps pixels of the previous frame to this one.
    pub to_prev: Homography,
    /// Where it came from and what it cost.
    pub diag: FrameDiag,
    /// The frame, packed RGBA (as pushed).
    pub rgba: Vec<u32>,
    /// The detection boxes pushed with it.
    pub boxes: Vec<BoxLTWH>,
}
