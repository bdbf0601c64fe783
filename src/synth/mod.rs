//! Synthetic moving-camera sequences with exact ground truth (`homview synth`).
//!
//! A textured ground plane (tiles of real aerial photographs plus roads) is seen by a pinhole
//! camera on a scripted flight. Cars, vans, trucks, buses and pedestrians move on the ground as
//! 3D boxes; their image boxes come from projecting the box corners, nearer objects occlude
//! farther ones, and the detector is simulated from the truth with jitter, misses, low scores and
//! false positives. Everything is deterministic for a seed. This module knows nothing of the
//! tracker.

mod annotations;
pub mod buildings;
pub mod camera;
mod config;
pub mod detector;
pub mod endless;
pub mod flight;
pub mod objects;
pub mod render;
pub mod texture;
pub mod traffic;
mod writer;

pub use camera::{Camera, Pose};
pub use config::{SynthConfig, SynthSummary, WeakScores};
pub use flight::Preset;
pub use texture::Ground;
pub use writer::{generate, generate_with_progress, SYNTH_MARKER};
