//! Camera motion between frames: key-frame homography estimation ([`keyframe`]) and, later, the
//! fast derivation for every other frame.

pub mod keyframe;

pub use keyframe::{Estimate, HeConfig, KeyframeEstimator};
