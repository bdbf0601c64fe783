//! Gates a homography estimate must pass before anyone uses it.

use super::Homography;

/// Why an estimate was rejected.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Rejection {
    /// Fewer matches than the estimate needs.
    TooFewMatches {
        /// Matches found.
        matches: usize,
        /// Matches needed.
        needed: usize,
    },
    /// Fewer RANSAC inliers than needed.
    TooFewInliers {
        /// Inliers found.
        inliers: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// Too small a share of the matches are inliers.
    LowInlierRatio {
        /// Inlier share found.
        ratio: f64,
        /// Inlier share needed.
        needed: f64,
    },
    /// The homography has a non-finite entry.
    NotFinite,
    /// The upper-left 2x2 (local scale/rotation/shear) shrinks or grows area implausibly.
    Determinant(f64),
    /// The upper-left 2x2 is too anisotropic.
    Condition(f64),
    /// Perspective terms too large for a camera moving between two nearby frames.
    Perspective(f64),
    /// The frame's corners map behind the view or to a non-convex quadrilateral.
    FrameNotConvex,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::TooFewMatches { matches, needed } => {
                write!(f, "too few matches ({matches} < {needed})")
            }
            Rejection::TooFewInliers { inliers, needed } => {
                write!(f, "too few inliers ({inliers} < {needed})")
            }
            Rejection::LowInlierRatio { ratio, needed } => {
                write!(f, "inlier ratio {ratio:.2} below {needed:.2}")
            }
            Rejection::NotFinite => write!(f, "non-finite homography"),
            Rejection::Determinant(d) => write!(f, "implausible area change (det {d:.3})"),
            Rejection::Condition(c) => write!(f, "implausible shear (condition {c:.2})"),
            Rejection::Perspective(p) => write!(f, "implausible perspective terms ({p:.3})"),
            Rejection::FrameNotConvex => {
                write!(f, "frame maps to a non-convex or flipped quadrilateral")
            }
        }
    }
}

/// When a homography estimate is rejected.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Gates {
    /// Fewest matches an estimate is tried on.
    pub min_matches: usize,
    /// Fewest RANSAC inliers of an accepted estimate.
    pub min_inliers: usize,
    /// Smallest inlier fraction of the matches.
    pub min_inlier_ratio: f64,
    /// Range of the determinant of the upper 2x2 part (scale change between the frames).
    pub det_range: (f64, f64),
    /// Largest condition number of the upper 2x2 part (shear, anisotropic scale).
    pub max_condition: f64,
    /// Largest size of the perspective terms, scaled by the frame size.
    pub max_perspective: f64,
}

impl Default for Gates {
    fn default() -> Self {
        Self {
            min_matches: 12,
            min_inliers: 12,
            min_inlier_ratio: 0.2,
            det_range: (0.15, 6.0),
            max_condition: 6.0,
            max_perspective: 0.6,
        }
    }
}

impl Gates {
    /// Checks `h` (pixels of a `width` x `height` frame to pixels of another).
    pub fn check(
        &self,
        h: &Homography,
        width: f64,
        height: f64,
        inliers: usize,
        matches: usize,
    ) -> Result<(), Rejection> {
        if matches < self.min_matches {
            return Err(Rejection::TooFewMatches {
                matches,
                needed: self.min_matches,
            });
        }
        if inliers < self.min_inliers {
            return Err(Rejection::TooFewInliers {
                inliers,
                needed: self.min_inliers,
            });
        }
        let ratio = inliers as f64 / matches.max(1) as f64;
        if ratio < self.min_inlier_ratio {
            return Err(Rejection::LowInlierRatio {
                ratio,
                needed: self.min_inlier_ratio,
            });
        }
        if !h.is_finite() {
            return Err(Rejection::NotFinite);
        }
        let m = h.normalized().0;
        let a = nalgebra::Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let det = a.determinant();
        if !(det >= self.det_range.0 && det <= self.det_range.1) {
            return Err(Rejection::Determinant(det));
        }
        let sv = a.singular_values();
        let cond = sv.max() / sv.min().max(1e-12);
        if cond > self.max_condition {
            return Err(Rejection::Condition(cond));
        }
        let persp = m[(2, 0)].abs() * width + m[(2, 1)].abs() * height;
        if persp > self.max_perspective {
            return Err(Rejection::Perspective(persp));
        }
        let corners = [(0.0, 0.0), (width, 0.0), (width, height), (0.0, height)];
        let mut q = [(0.0, 0.0); 4];
        for (k, c) in corners.iter().enumerate() {
            q[k] = h.apply(c.0, c.1).ok_or(Rejection::FrameNotConvex)?;
        }
        let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
            (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
        };
        let signs: Vec<f64> = (0..4)
            .map(|i| cross(q[i], q[(i + 1) % 4], q[(i + 2) % 4]))
            .collect();
        // Same orientation as the source frame: a mirror image is no camera motion.
        if !signs.iter().all(|&s| s > 0.0) {
            return Err(Rejection::FrameNotConvex);
        }
        Ok(())
    }
}
