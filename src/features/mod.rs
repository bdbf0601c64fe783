//! Key-frame homography estimation, image side: the gray pyramid and (later) FAST corners,
//! rotated BRIEF descriptors and Hamming matching. Each kernel has its CPU twin here.

pub mod pyramid;

pub use pyramid::{GpuPyramid, GrayImage, Pyramid, PyramidLayout};
