//! The tracker: HMF association in ByteTrack's two stages, the track lifecycle, and the two
//! entry points — [`track_sequence`] (offline, a sequence folder) and [`Tracker`] (online, frame
//! by frame) — which share one per-frame [`pipeline`].
//!
//! Layout: [`config`] (every setting), [`lifecycle`] (a track and its states), [`associate`]
//! (one assignment step), [`kalman`] (the motion model), [`core`] (the stages of one frame), `similarity` (its dense
//! and sparse similarity, motion and appearance terms), [`pipeline`] (FHE, VCIL and the
//! core for one frame), [`sequence`] and [`tracker`] (the entry points), [`gaps`] (offline gap
//! filling), [`smooth`] (box placement: the filtered and smoothed boxes), [`snapshot`] (a failed live step rolled back), [`profile`] (what a run cost,
//! `--profile`), [`job`] (one sequence into one results file, for every front end).

pub mod associate;
pub mod broad;
pub mod config;
pub mod core;
mod frame_input;
pub mod gaps;
pub mod job;
pub mod kalman;
pub mod latency;
pub mod lifecycle;
pub mod link;
pub mod pipeline;
pub mod profile;
pub mod sequence;
mod similarity;
pub mod smooth;
pub mod snapshot;
pub mod tracker;

pub use config::TrackerConfig;
pub use core::TrackerCore;
pub use lifecycle::{Track, TrackState};
pub use link::LinkConfig;
pub use pipeline::{FrameResult, Pipeline, TrackOptions};
pub use sequence::{track_detections, track_online, track_sequence, TrackSummary};
pub use tracker::Tracker;
