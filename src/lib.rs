//! HomView: multi-object tracking for video from moving cameras (drones first), an
//! implementation of HomView-MOT. Camera motion between frames is a homography, estimated in
//! full only on key frames and derived for every other frame; boxes are associated after being
//! projected into a common view, and identities are kept with view-centric appearance.
//!
//! # Glossary
//!
//! - **HE**, key-frame homography estimation: FAST corners, rotated BRIEF, Hamming matching on
//!   the GPU, RANSAC and validity gates on the host ([`fhe::keyframe`], [`features`],
//!   [`geometry`]).
//! - **FHE**, fast homography estimation: H(t <- k1) for every frame between two key frames,
//!   from the key homography and the measured motion of the key frame's inliers ([`fhe`]).
//! - **HMF**, homographic matching filter: a track's box projected into the detection's frame
//!   and back, the exact IoU of the projected quadrilateral averaged both ways ([`hmf`]).
//! - **VCIL**, view-centric identity learning: appearance descriptors on view-rectified crops,
//!   kept per track in view slots and compared by attention ([`appearance`]).
//!
//! # Module map
//!
//! Dependencies run one way: the entry points in [`track`] drive one frame through [`fhe`],
//! [`hmf`] and [`appearance`]; those use [`features`], [`geometry`] and [`gpu`].
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`gpu`] | adapter and device, the kernel harness, buffers, timestamps (knows no stage) |
//! | [`features`] | HE image side: pyramid, FAST + selection, smoothing + rBRIEF, matching |
//! | [`geometry`] | pure host maths: boxes, homographies, DLT, RANSAC, refinement, gates |
//! | [`fhe`] | key-frame estimation, guided matching, the offline and online FHE engine |
//! | [`hmf`] | the HMF matrix (GPU kernel and CPU twin) |
//! | [`appearance`] | VCIL descriptors (GPU kernel and CPU twin), view slots, external embeddings |
//! | [`track`] | association, the track lifecycle, the Kalman motion model ([`track::kalman`]), the per-frame pipeline |
//! | [`run`] | what drives it: [`run::Tracker`] (live, frame by frame), [`run::track_sequence`] (a sequence folder), the output policies (late decisions, gap filling, linking, box placement), `--profile` |
//! | [`assign`] | linear assignment (SciPy's shortest-augmenting-path variant) |
//! | [`eval`] | HOTA, CLEAR and Identity metrics as TrackEval defines them (knows neither GPU nor tracker) |
//! | [`io`] | sequence folders, detection and result files, frame prefetching (knows no tracking) |
//! | [`synth`] | synthetic moving-camera sequences with exact ground truth (knows no tracker) |
//! | [`render`] | overlays of tracks on frames |
//! | [`Engine`] | one device and its kernels shared by many [`run::Tracker`]s on any threads |
//! | [`Config`] | every setting, one TOML table per stage |
//! | [`Detection`], [`TrackRow`] | the tracker's records in and out |
//!
//! Every GPU kernel (`shaders/*.wgsl`) has a CPU twin with the same inputs and outputs; the
//! twins are the `Backend::Cpu` path and the reference the kernel tests compare against.

pub mod appearance;
pub mod assign;
mod config;
pub mod detection;
mod engine;
mod error;
pub mod eval;
pub mod features;
pub mod fhe;
pub mod geometry;
pub mod gpu;
pub mod hmf;
pub mod io;
pub mod render;
pub mod run;
pub mod synth;
pub mod track;
pub mod tune;

pub use config::Config;
pub use detection::{Detection, TrackRow};
pub use engine::Engine;
pub use error::{Error, Result};
