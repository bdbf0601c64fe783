//! A plane-to-plane homography in pixel coordinates, `p' ~ H p`.

use nalgebra::{Matrix3, Vector3};

/// Row-major 3x3 homography. Kept normalized with `h22 = 1` where possible so long products of
/// matrices stay finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

/// Smallest |w| accepted when projecting a point; below it the point is at or behind the
/// horizon of the target view.
pub const MIN_W: f64 = 1e-9;

impl Homography {
    /// The identity.
    pub fn identity() -> Self {
        Self(Matrix3::identity())
    }

    /// From rows of the 3x3 matrix.
    pub fn from_rows(r: [[f64; 3]; 3]) -> Self {
        Self(Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        ))
    }

    /// Row-major 9 values.
    pub fn to_row_major(&self) -> [f64; 9] {
        let m = &self.0;
        [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
        ]
    }

    /// From the nine entries in row-major order.
    pub fn from_row_major(v: &[f64; 9]) -> Self {
        Self(Matrix3::from_row_slice(v))
    }

    /// Scaled so that `h22 = 1`; when `h22` is (nearly) zero, scaled to unit Frobenius norm.
    pub fn normalized(&self) -> Self {
        let h22 = self.0[(2, 2)];
        if h22.abs() > 1e-12 {
            Self(self.0 / h22)
        } else {
            let n = self.0.norm();
            if n > 0.0 {
                Self(self.0 / n)
            } else {
                *self
            }
        }
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }

    /// The inverse; `None` when singular or not finite.
    pub fn inverse(&self) -> Option<Self> {
        self.0
            .try_inverse()
            .map(|m| Self(m).normalized())
            .filter(|h| h.is_finite())
    }

    /// The composition of frame-to-frame steps, oldest first: for `steps` = H(a -> a+1), ...,
    /// H(b-1 -> b), the homography H(a -> b) (the identity for no steps). The one way a window
    /// of per-frame homographies is walked (late decisions, gap filling): step by step, in
    /// order, so every caller gets the same bits.
    pub fn composed<'a>(steps: impl IntoIterator<Item = &'a Homography>) -> Self {
        steps
            .into_iter()
            .fold(Homography::identity(), |h, step| step.after(&h))
    }

    /// `self` after `first`: maps through `first`, then through `self`.
    pub fn after(&self, first: &Homography) -> Self {
        Self(self.0 * first.0).normalized()
    }

    /// Projects a point; `None` when it lands at or behind the target view's horizon. For a
    /// frame-to-frame homography normalized with `h22 = 1` (pixel (0, 0) seen in both frames),
    /// points in front of both cameras have `w > 0`, so `w <= MIN_W` means "behind".
    pub fn apply(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let v = self.0 * Vector3::new(x, y, 1.0);
        if v.z <= MIN_W {
            return None;
        }
        let p = (v.x / v.z, v.y / v.z);
        (p.0.is_finite() && p.1.is_finite()).then_some(p)
    }

    /// Mean distance (pixels) between where `self` and `other` put a 20 x 16 grid of cell
    /// centres over a `width` x `height` frame, each distance capped at 1000 px (a point that
    /// maps to infinity counts as the cap): the grid error the FHE tables and benches report.
    pub fn grid_error(&self, other: &Homography, width: f64, height: f64) -> f64 {
        let mut s = 0.0;
        for i in 0..20 {
            for j in 0..16 {
                let (x, y) = (
                    (i as f64 + 0.5) * width / 20.0,
                    (j as f64 + 0.5) * height / 16.0,
                );
                let p = self.apply(x, y).unwrap_or((1e9, 1e9));
                let q = other.apply(x, y).unwrap_or((0.0, 0.0));
                s += ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt().min(1e3);
            }
        }
        s / 320.0
    }
}
