//! Host-side geometry: homographies and their algebra. Pure maths, no GPU.

pub mod homography;

pub use homography::Homography;
