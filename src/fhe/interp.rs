//! Ways to get H(t <- k1) for a frame between key frames k1 < t < k2 from the key homography
//! H(k2 <- k1) (all map pixels of k1 to pixels of the later frame, h22 = 1).

use nalgebra::Matrix3;

use crate::geometry::Homography;

/// The paper's form (equations 1-10): the x row of `H - I` scaled by `a1`, the y row by `a2`,
/// the perspective row by their mean. `a1 = a2 = s` is plain linear interpolation.
pub fn scale_rows(hk: &Homography, a1: f64, a2: f64) -> Homography {
    let m = hk.normalized().0;
    let i = Matrix3::identity();
    let mut d = m - i;
    for c in 0..3 {
        d[(0, c)] *= a1;
        d[(1, c)] *= a2;
        d[(2, c)] *= 0.5 * (a1 + a2);
    }
    Homography(i + d).normalized()
}

/// Matrix exponential by scaling and squaring with a Taylor series.
pub fn expm(a: &Matrix3<f64>) -> Matrix3<f64> {
    let norm = a.abs().row_sum().max();
    let k = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let x = a / 2f64.powi(k);
    let mut term = Matrix3::identity();
    let mut sum = Matrix3::identity();
    for n in 1..18 {
        term = term * x / n as f64;
        sum += term;
    }
    for _ in 0..k {
        sum = sum * sum;
    }
    sum
}

/// Matrix logarithm by inverse scaling and squaring: square roots (Denman-Beavers) until near
/// the identity, then the series of log(I + X). `None` when it does not converge (a matrix with
/// negative real eigenvalues has no real logarithm).
pub fn logm(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let i = Matrix3::identity();
    let mut y = *m;
    let mut k = 0;
    while (y - i).abs().row_sum().max() > 0.1 {
        if k > 30 {
            return None;
        }
        // Denman-Beavers square root.
        let mut a = y;
        let mut z = i;
        for _ in 0..40 {
            let ai = a.try_inverse()?;
            let zi = z.try_inverse()?;
            let na = (a + zi) * 0.5;
            let nz = (z + ai) * 0.5;
            let done = (na - a).abs().max() < 1e-14;
            a = na;
            z = nz;
            if done {
                break;
            }
        }
        y = a;
        k += 1;
    }
    let x = y - i;
    let mut term = x;
    let mut sum = Matrix3::zeros();
    for n in 1..30 {
        let sign = if n % 2 == 1 { 1.0 } else { -1.0 };
        sum += term * (sign / n as f64);
        term *= x;
    }
    let out = sum * 2f64.powi(k);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Geodesic interpolation: `exp(s log H)` on the determinant-normalized homography.
pub fn geodesic(hk: &Homography, s: f64) -> Option<Homography> {
    let m = hk.0;
    let det = m.determinant();
    if !(det > 0.0) {
        return None;
    }
    let mn = m / det.cbrt();
    let l = logm(&mn)?;
    let out = Homography(expm(&(l * s))).normalized();
    out.is_finite().then_some(out)
}

/// The paper's scale factors from measured displacements: alpha1 (alpha2) is the mean |x|
/// (|y|) displacement of the tracked points from k1 to t over that from k1 to k2
/// (equation 11; `moved[i]` is where `key[i]` is at t, `target[i]` where it is at k2).
pub fn paper_alphas(
    key: &[(f64, f64)],
    moved: &[(f64, f64)],
    target: &[(f64, f64)],
) -> Option<(f64, f64)> {
    if key.is_empty() {
        return None;
    }
    let n = key.len() as f64;
    let mut num = (0.0, 0.0);
    let mut den = (0.0, 0.0);
    for ((k, m), t) in key.iter().zip(moved).zip(target) {
        num.0 += (m.0 - k.0).abs() / n;
        num.1 += (m.1 - k.1).abs() / n;
        den.0 += (t.0 - k.0).abs() / n;
        den.1 += (t.1 - k.1).abs() / n;
    }
    // A key motion of under a tenth of a pixel carries no scale: take the other axis's factor.
    let a1 = (den.0 > 0.1).then(|| num.0 / den.0);
    let a2 = (den.1 > 0.1).then(|| num.1 / den.1);
    match (a1, a2) {
        (Some(a), Some(b)) => Some((a, b)),
        (Some(a), None) => Some((a, a)),
        (None, Some(b)) => Some((b, b)),
        (None, None) => None,
    }
}
