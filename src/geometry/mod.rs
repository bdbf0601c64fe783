//! Host-side geometry: homographies and their algebra. Pure maths, no GPU.

pub mod boxes;
pub mod dlt;
pub mod homography;
pub mod ransac;
pub mod refine;
pub mod similarity;
pub mod validity;

pub use boxes::{project_bounds, project_ltrb, BoxLTWH, Ltrb};
pub use homography::Homography;
