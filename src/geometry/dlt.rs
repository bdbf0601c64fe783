//! Homography from point correspondences: normalized DLT (Hartley) for any number of points, and
//! a fast exact 4-point solve for RANSAC hypotheses.

use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen};

use super::Homography;

/// A point in pixels.
pub type Point = (f64, f64);

/// Similarity that moves the centroid to the origin and the mean distance to sqrt(2).
pub fn normalizer(pts: &[Point]) -> Option<Matrix3<f64>> {
    let n = pts.len() as f64;
    let (cx, cy) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let mean_d = pts
        .iter()
        .map(|p| ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    if !(mean_d > 1e-12) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_d;
    Some(Matrix3::new(
        s,
        0.0,
        -s * cx,
        0.0,
        s,
        -s * cy,
        0.0,
        0.0,
        1.0,
    ))
}

fn apply(m: &Matrix3<f64>, p: Point) -> Point {
    let w = m[(2, 0)] * p.0 + m[(2, 1)] * p.1 + m[(2, 2)];
    (
        (m[(0, 0)] * p.0 + m[(0, 1)] * p.1 + m[(0, 2)]) / w,
        (m[(1, 0)] * p.0 + m[(1, 1)] * p.1 + m[(1, 2)]) / w,
    )
}

/// Least-squares homography mapping `src[i]` to `dst[i]` (at least 4 points): the eigenvector of
/// AᵀA with the smallest eigenvalue, on Hartley-normalized points. (nalgebra's SVD is thin, so
/// the 9x9 normal matrix is used instead of the 2n x 9 system.)
pub fn dlt(src: &[Point], dst: &[Point]) -> Option<Homography> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let ts = normalizer(src)?;
    let td = normalizer(dst)?;
    let eig = SymmetricEigen::new(normal_matrix(src, dst, &ts, &td));
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let h = eig.eigenvectors.column(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let full = td.try_inverse()? * hn * ts;
    let out = Homography(full).normalized();
    out.is_finite().then_some(out)
}

/// AᵀA of the DLT system on normalized points: per correspondence the two rows
/// r1 = (-x, -y, -1, 0, 0, 0, ux, uy, u) and r2 = (0, 0, 0, -x, -y, -1, vx, vy, v) add
/// r1ᵢr1ⱼ + r2ᵢr2ⱼ to entry (i, j). Only the upper triangle is summed and then mirrored: the
/// products commute exactly, so the matrix is the same to the bit as summing all 81 entries
/// (a test checks it against the outer-product form), at about a third of the work.
fn normal_matrix(
    src: &[Point],
    dst: &[Point],
    ts: &Matrix3<f64>,
    td: &Matrix3<f64>,
) -> SMatrix<f64, 9, 9> {
    let mut a = [[0.0f64; 9]; 9];
    for (p, q) in src.iter().zip(dst) {
        let (x, y) = apply(ts, *p);
        let (u, v) = apply(td, *q);
        let r1 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r2 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for i in 0..9 {
            for j in i..9 {
                a[i][j] += r1[i] * r1[j] + r2[i] * r2[j];
            }
        }
    }
    SMatrix::<f64, 9, 9>::from_fn(|i, j| if i <= j { a[i][j] } else { a[j][i] })
}

/// Exact homography through 4 correspondences with h22 = 1 (an 8x8 solve). `None` when the
/// system is singular (collinear points).
pub fn four_point(src: &[Point; 4], dst: &[Point; 4]) -> Option<Homography> {
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let (x, y) = src[i];
        let (u, v) = dst[i];
        let r = 2 * i;
        a.row_mut(r)
            .copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y]);
        a.row_mut(r + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y]);
        b[r] = u;
        b[r + 1] = v;
    }
    let h = a.lu().solve(&b)?;
    let m = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    let out = Homography(m);
    out.is_finite().then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The normal matrix summed over all 81 entries as outer products (the form it replaced).
    fn outer_product_form(
        src: &[Point],
        dst: &[Point],
        ts: &Matrix3<f64>,
        td: &Matrix3<f64>,
    ) -> SMatrix<f64, 9, 9> {
        let mut ata = SMatrix::<f64, 9, 9>::zeros();
        for (p, q) in src.iter().zip(dst) {
            let (x, y) = apply(ts, *p);
            let (u, v) = apply(td, *q);
            let r1 =
                SVector::<f64, 9>::from_row_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
            let r2 =
                SVector::<f64, 9>::from_row_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
            ata += r1 * r1.transpose() + r2 * r2.transpose();
        }
        ata
    }

    #[test]
    fn normal_matrix_is_the_outer_product_form_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        for n in [4usize, 9, 100, 1000] {
            let src: Vec<Point> = (0..n)
                .map(|_| (rng.random_range(0.0..1280.0), rng.random_range(0.0..720.0)))
                .collect();
            let dst: Vec<Point> = src
                .iter()
                .map(|p| {
                    (
                        p.0 * 0.98 + 0.01 * p.1 + 12.0 + rng.random_range(-2.0..2.0),
                        p.1 * 1.01 - 0.02 * p.0 - 7.0 + rng.random_range(-2.0..2.0),
                    )
                })
                .collect();
            let ts = normalizer(&src).expect("spread points");
            let td = normalizer(&dst).expect("spread points");
            let fast = normal_matrix(&src, &dst, &ts, &td);
            let slow = outer_product_form(&src, &dst, &ts, &td);
            for (a, b) in fast.iter().zip(slow.iter()) {
                assert_eq!(a.to_bits(), b.to_bits(), "{n} points: {a} vs {b}");
            }
        }
    }
}
