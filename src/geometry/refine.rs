//! Levenberg-Marquardt refinement of a homography on its inliers, minimizing the forward
//! transfer error in pixels (the DLT minimizes an algebraic error, which weights points unevenly).

use nalgebra::{Matrix3, SMatrix, SVector};

use super::dlt::{normalizer, Point};
use super::Homography;

fn cost(h: &[f64; 8], src: &[Point], dst: &[Point]) -> f64 {
    src.iter()
        .zip(dst)
        .map(|(p, q)| {
            let w = h[6] * p.0 + h[7] * p.1 + 1.0;
            let u = (h[0] * p.0 + h[1] * p.1 + h[2]) / w;
            let v = (h[3] * p.0 + h[4] * p.1 + h[5]) / w;
            (u - q.0).powi(2) + (v - q.1).powi(2)
        })
        .sum()
}

/// Refines `h` on correspondences (normally RANSAC's inliers). Returns the input when it cannot
/// improve it, so the result is never worse than `h` in summed squared transfer error.
pub fn refine(h: &Homography, src: &[Point], dst: &[Point], iterations: usize) -> Homography {
    if src.len() < 5 {
        return *h;
    }
    // Work in normalized coordinates for conditioning; the cost there is a uniform scaling of the
    // pixel cost (the dst normalizer is a similarity).
    let (Some(ts), Some(td)) = (normalizer(src), normalizer(dst)) else {
        return *h;
    };
    let Some(ts_inv) = ts.try_inverse() else {
        return *h;
    };
    let norm = |m: &Matrix3<f64>, p: &Point| {
        let w = m[(2, 0)] * p.0 + m[(2, 1)] * p.1 + m[(2, 2)];
        (
            (m[(0, 0)] * p.0 + m[(0, 1)] * p.1 + m[(0, 2)]) / w,
            (m[(1, 0)] * p.0 + m[(1, 1)] * p.1 + m[(1, 2)]) / w,
        )
    };
    let s: Vec<Point> = src.iter().map(|p| norm(&ts, p)).collect();
    let d: Vec<Point> = dst.iter().map(|p| norm(&td, p)).collect();
    let hn = td * h.0 * ts_inv;
    if hn[(2, 2)].abs() < 1e-12 {
        return *h;
    }
    let hn = hn / hn[(2, 2)];
    let mut x = [
        hn[(0, 0)],
        hn[(0, 1)],
        hn[(0, 2)],
        hn[(1, 0)],
        hn[(1, 1)],
        hn[(1, 2)],
        hn[(2, 0)],
        hn[(2, 1)],
    ];
    let mut c = cost(&x, &s, &d);
    let start = c;
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        let mut jtj = SMatrix::<f64, 8, 8>::zeros();
        let mut jtr = SVector::<f64, 8>::zeros();
        for (p, q) in s.iter().zip(&d) {
            let w = x[6] * p.0 + x[7] * p.1 + 1.0;
            let u = (x[0] * p.0 + x[1] * p.1 + x[2]) / w;
            let v = (x[3] * p.0 + x[4] * p.1 + x[5]) / w;
            let ju = SVector::<f64, 8>::from_row_slice(&[
                p.0 / w,
                p.1 / w,
                1.0 / w,
                0.0,
                0.0,
                0.0,
                -u * p.0 / w,
                -u * p.1 / w,
            ]);
            let jv = SVector::<f64, 8>::from_row_slice(&[
                0.0,
                0.0,
                0.0,
                p.0 / w,
                p.1 / w,
                1.0 / w,
                -v * p.0 / w,
                -v * p.1 / w,
            ]);
            jtj += ju * ju.transpose() + jv * jv.transpose();
            jtr += ju * (u - q.0) + jv * (v - q.1);
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj;
            for k in 0..8 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = a.lu().solve(&(-jtr)) else {
                break;
            };
            let mut y = x;
            for k in 0..8 {
                y[k] += step[k];
            }
            let cy = cost(&y, &s, &d);
            if cy.is_finite() && cy < c {
                x = y;
                c = cy;
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved || c < 1e-20 {
            break;
        }
    }
    if !(c < start) {
        return *h;
    }
    let hn = Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 1.0);
    let Some(td_inv) = td.try_inverse() else {
        return *h;
    };
    let out = Homography(td_inv * hn * ts).normalized();
    if out.is_finite() {
        out
    } else {
        *h
    }
}
