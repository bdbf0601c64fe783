//! Key-frame homography estimation, image side: the gray pyramid ([`pyramid`]), FAST corners and
//! per-cell selection ([`fast`]), smoothing and rotated BRIEF descriptors ([`brief`]), Hamming
//! matching ([`matcher`], its 2-NN search in [`nearest`]) and the whole extraction in one submission ([`extractor`]). Each
//! kernel's wrapper sits beside its CPU twin.

pub mod brief;
pub mod extractor;
pub mod fast;
pub mod matcher;
pub mod nearest;
pub mod pyramid;

pub use extractor::{extract_cpu, FeatureConfig, Features, GpuFeatures, Keypoint};
pub use pyramid::{GpuPyramid, GrayImage, Pyramid, PyramidLayout};
