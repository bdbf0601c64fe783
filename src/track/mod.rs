//! The tracker of one frame: HMF association in ByteTrack's two stages, the track lifecycle,
//! the motion model, and the per-frame [`pipeline`] (FHE, VCIL and the core) every entry point
//! drives. What drives a whole sequence or stream (the loops, the output policies, the
//! summaries) is in [`crate::run`], above this module.
//!
//! Layout: [`config`] (every setting), [`appearance_trust`] (how alike the objects look), [`lifecycle`] (a track and its states), [`associate`]
//! (one assignment step), [`broad`] (the broad phase), [`calibrate`] (births fitted to the detector's scores), [`kalman`] (the motion model), [`core`]
//! (the stages of one frame), `detector_measure` (what the core measures of its detector), [`evidence`] (how far a box without a detection is believed), `frame_input` (one frame's input to the stages), `similarity`
//! (their dense and sparse similarity, motion and appearance terms), [`pipeline`] (FHE, VCIL
//! and the core for one frame), [`snapshot`] (a failed live step rolled back).

pub mod appearance_trust;
pub mod associate;
pub mod box_motion;
pub mod broad;
pub mod calibrate;
pub mod config;
pub mod core;
mod detector_measure;
pub mod duplicates;
pub mod evidence;
pub mod fit;
mod frame_input;
pub mod kalman;
pub mod lifecycle;
mod lost;
mod motion_choice;
pub mod pipeline;
mod similarity;
pub mod snapshot;

pub use config::{Birth, Duplicates, LinkConfig, TrackerConfig};
pub use core::TrackerCore;
pub use lifecycle::{Track, TrackState};
pub use motion_choice::IMAGE_FAILED_SHARE;
pub use pipeline::{FrameResult, Pipeline, TrackOptions};
