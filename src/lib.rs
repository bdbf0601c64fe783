//! HomView: multi-object tracking for video from moving cameras.
//!
//! Stages, one folder each: [`gpu`] (runtime and kernel harness), [`features`] (pyramid, corners,
//! descriptors), [`geometry`] (homographies, host maths), [`io`] (sequences and results),
//! [`synth`] (synthetic moving-camera sequences with exact ground truth), [`eval`] (HOTA, CLEAR
//! and Identity metrics as TrackEval defines them), [`assign`] (linear assignment).

pub mod appearance;
pub mod assign;
mod config;
pub mod detection;
mod error;
pub mod eval;
pub mod features;
pub mod fhe;
pub mod geometry;
pub mod gpu;
pub mod hmf;
pub mod io;
pub mod render;
pub mod synth;
pub mod track;

pub use detection::{Detection, TrackRow};
pub use error::{Error, Result};
pub use config::Config;
