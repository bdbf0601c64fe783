//! Camera motion between frames: key-frame homography estimation ([`keyframe`]) and, later, the
//! fast derivation for every other frame.

pub mod chain;
pub mod guided;
pub mod interp;
pub mod keyframe;
pub mod runner;

pub use chain::HomographyChain;
pub use keyframe::{Estimate, HeConfig, KeyframeEstimator};
pub use runner::{
    run_sequence, Emitted, FheConfig, FheEngine, FheError, FrameDiag, Interp, Mode, SequenceFhe,
    Source,
};
