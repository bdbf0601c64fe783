//! Camera motion between frames. Key frames every `h` frames get a full estimate (HE,
//! [`keyframe`]); every other frame gets H(t <- k1) derived from the key homography and the
//! measured displacement of the key frame's inlier points (FHE: `measure.rs` with [`guided`]),
//! and the tracker's H(t-1 -> t) follows by composition ([`chain`] for any two frames).
//!
//! Layout: [`config`] (settings), [`engine`] (the frame-by-frame engine and what offline and
//! online share), `offline.rs` and `online.rs` (the two state machines), `measure.rs` (guided
//! search and fit), [`interp`] (the paper's alpha scaling, time and geodesic interpolation),
//! [`frame`] (what comes out per frame), [`sequence`] (a whole sequence folder).

pub mod chain;
pub mod config;
pub mod engine;
pub mod frame;
pub mod ground;
pub mod guided;
pub mod interp;
pub mod keyframe;
mod measure;
mod offline;
mod online;
pub mod sequence;

pub use chain::HomographyChain;
pub use config::{FheConfig, Interp, Mode};
pub use engine::{FheCheckpoint, FheEngine};
pub use frame::{Emitted, FrameDiag, Source};
pub use ground::{FootprintSummary, FootprintSupport};
pub use keyframe::{Estimate, HeConfig, KeyframeEstimator};
pub use sequence::{run_sequence, FheError, FheStats, SequenceFhe};
