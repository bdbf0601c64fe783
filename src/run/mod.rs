//! What drives the tracker ([`crate::track`]) over a sequence or a stream: the frame loops of
//! the file paths ([`sequence`]: offline, and online as `Tracker::step` runs), the live
//! [`Tracker`] for embedding, the output policy chosen once per run ([`outputs`]: late decisions in a [`latency`] window,
//! [`gaps`] filling, tracklet [`link`]ing, box placement by the [`smooth`]ers), one sequence
//! into one results file ([`job`]) and what a run cost ([`profile`], `--profile`).

pub mod camera_path;
pub mod driver;
pub mod fill_evidence;
pub mod gaps;
pub mod input;
pub mod job;
pub mod latency;
pub mod link;
pub mod options;
pub mod outputs;
pub mod overlap;
pub mod profile;
pub mod sequence;
pub mod smooth;
pub mod tracker;

pub use driver::Run;
pub use sequence::{track_detections, track_online, track_sequence, TrackSummary};
pub use tracker::Tracker;
