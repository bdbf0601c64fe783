//! The tracker: HMF association in ByteTrack's two stages, the track lifecycle, and the
//! sequence runner and embedding API.

pub mod config;
pub mod core;
pub mod runner;

pub use config::TrackerConfig;
pub use core::{Track, TrackState, TrackerCore};
pub use runner::{track_sequence, TrackOptions, TrackSummary, Tracker};
