//! Key-frame homography estimation, image side: the gray pyramid and (later) FAST corners,
//! rotated BRIEF descriptors and Hamming matching. Each kernel has its CPU twin here.

pub mod brief;
pub mod extractor;
pub mod fast;
pub mod matcher;
pub mod pyramid;

pub use extractor::{extract_cpu, FeatureConfig, Features, GpuFeatures, Keypoint};
pub use pyramid::{GpuPyramid, GrayImage, Pyramid, PyramidLayout};
