//! RANSAC over 4-point hypotheses with an adaptive iteration count, then refits on all inliers.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dlt::{dlt, four_point, Point};
use super::Homography;

/// Settings of RANSAC.
#[derive(Clone, Debug, PartialEq)]
pub struct RansacConfig {
    /// Inlier threshold on the forward transfer error, pixels.
    pub threshold: f64,
    /// Most hypotheses drawn.
    pub max_iterations: usize,
    /// Iterations run even when the adaptive count says fewer suffice.
    pub min_iterations: usize,
    /// Confidence of the adaptive stopping rule.
    pub confidence: f64,
    /// Seed of the sampler (runs are reproducible).
    pub seed: u64,
    /// How many of the best raw hypotheses get local optimization at the end.
    pub local_optimizations: usize,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self {
            threshold: 3.0,
            max_iterations: 4000,
            min_iterations: 200,
            confidence: 0.9999,
            seed: 0x5241_4e53_4143,
            local_optimizations: 16,
        }
    }
}

impl RansacConfig {
    /// Threshold scaled with resolution: `px_at_720p` at a 1280x720 diagonal, at least 1 px.
    pub fn for_size(width: usize, height: usize, px_at_720p: f64) -> Self {
        let diag = ((width * width + height * height) as f64).sqrt();
        Self {
            threshold: (px_at_720p * diag / 1468.6).max(1.0),
            ..Self::default()
        }
    }
}

/// The best model RANSAC found.
#[derive(Clone, Debug)]
pub struct RansacResult {
    /// The refitted homography.
    pub h: Homography,
    /// Which correspondences are inliers.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub count: usize,
    /// Hypotheses drawn.
    pub iterations: usize,
}

/// Squared forward transfer error; infinite when the point maps behind the view.
pub fn transfer_error2(h: &Homography, p: Point, q: Point) -> f64 {
    match h.apply(p.0, p.1) {
        Some(m) => (m.0 - q.0).powi(2) + (m.1 - q.1).powi(2),
        None => f64::INFINITY,
    }
}

fn twice_area(a: Point, b: Point, c: Point) -> f64 {
    ((b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)).abs()
}

/// A sample is degenerate when any three of its points are (nearly) collinear.
fn degenerate(p: &[Point; 4]) -> bool {
    let min_area = 4.0;
    twice_area(p[0], p[1], p[2]) < min_area
        || twice_area(p[0], p[1], p[3]) < min_area
        || twice_area(p[0], p[2], p[3]) < min_area
        || twice_area(p[1], p[2], p[3]) < min_area
}

/// The correspondences where `mask` is set.
fn selected(src: &[Point], dst: &[Point], mask: &[bool]) -> (Vec<Point>, Vec<Point>) {
    src.iter()
        .zip(dst)
        .zip(mask)
        .filter(|(_, &m)| m)
        .map(|((p, q), _)| (*p, *q))
        .unzip()
}

fn inliers_of(h: &Homography, src: &[Point], dst: &[Point], t2: f64) -> (Vec<bool>, usize) {
    let mask: Vec<bool> = src
        .iter()
        .zip(dst)
        .map(|(p, q)| transfer_error2(h, *p, *q) < t2)
        .collect();
    let n = mask.iter().filter(|&&b| b).count();
    (mask, n)
}

/// MSAC score of `h` over the correspondences: the sum of squared transfer errors, each
/// truncated at `t2`, and how many fall below it (the inliers).
fn msac(h: &Homography, src: &[Point], dst: &[Point], t2: f64) -> (f64, usize) {
    let mut cost = 0.0;
    let mut count = 0;
    for (p, q) in src.iter().zip(dst) {
        let e = transfer_error2(h, *p, *q);
        if e < t2 {
            cost += e;
            count += 1;
        } else {
            cost += t2;
        }
    }
    (cost, count)
}

/// A hypothesis with its MSAC cost and inlier count.
type Scored = (Homography, f64, usize);

/// Thresholds of local optimization, as multiples of the inlier threshold: wide first, so a
/// hypothesis from noisy points can reach the basin of the right model.
const POLISH_SCALES: [f64; 5] = [3.0, 2.0, 1.5, 1.0, 1.0];

/// Local optimization of each kept hypothesis `top` (cost, count, model): at each of
/// [`POLISH_SCALES`] refit (DLT) on its inliers at that threshold, kept where MSAC (`msac`)
/// scores the refit better. Returns them in `top`'s order.
///
/// The hypotheses step through the thresholds side by side: a refit depends only on the inlier
/// set it is made from, and kept hypotheses of one model soon share their inliers (on the
/// walking crowd's key frames a third of the refits are distinct), so each distinct set is
/// refitted once, in parallel, and every hypothesis with that set takes it. Each hypothesis
/// makes the choices it makes alone (`polish_each` in the tests, the code before).
fn polish(
    top: Vec<(f64, usize, Homography)>,
    src: &[Point],
    dst: &[Point],
    t2: f64,
) -> Vec<Scored> {
    use rayon::prelude::*;
    let mut polished: Vec<Scored> = top.into_iter().map(|(c, n, h)| (h, c, n)).collect();
    // Every inlier set refitted so far, with its refit (None where the DLT gave none).
    let mut refitted: Vec<(Vec<bool>, Option<Scored>)> = Vec::new();
    for scale in POLISH_SCALES {
        let masks: Vec<Vec<bool>> = polished
            .par_iter()
            .map(|cand| inliers_of(&cand.0, src, dst, t2 * scale * scale).0)
            .collect();
        // Each hypothesis's set among those refitted (new ones appended in hypothesis order).
        let first_new = refitted.len();
        let mut which = Vec::with_capacity(masks.len());
        for mask in masks {
            match refitted.iter().position(|(m, _)| *m == mask) {
                Some(k) => which.push(k),
                None => {
                    which.push(refitted.len());
                    refitted.push((mask, None));
                }
            }
        }
        refitted[first_new..]
            .par_iter_mut()
            .for_each(|(mask, fit)| {
                let (ss, dd) = selected(src, dst, mask);
                *fit = dlt(&ss, &dd).map(|refit| {
                    let (c2, n2) = msac(&refit, src, dst, t2);
                    (refit, c2, n2)
                });
            });
        for (cand, &k) in polished.iter_mut().zip(&which) {
            if let Some((refit, c2, n2)) = refitted[k].1 {
                if c2 < cand.1 {
                    *cand = (refit, c2, n2);
                }
            }
        }
    }
    polished
}

/// Robust homography mapping `src` to `dst`. `None` with fewer than 4 correspondences or when no
/// hypothesis could be formed.
pub fn ransac(src: &[Point], dst: &[Point], cfg: &RansacConfig) -> Option<RansacResult> {
    let n = src.len();
    if n < 4 || dst.len() != n {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let t2 = cfg.threshold * cfg.threshold;
    // MSAC scoring (truncated squared error) picks among hypotheses with similar inlier counts
    // the one that fits best; each new best is locally optimized by a DLT on its inliers
    // (LO-RANSAC), which finds the precise model instead of the first rough one.
    // The best raw hypotheses (by MSAC cost) are kept and each is locally optimized at the end:
    // different basins survive to the optimization, so a polished wrong model cannot shadow a
    // rough hypothesis of the right one.
    let keep = cfg.local_optimizations.max(1);
    let mut top: Vec<(f64, usize, Homography)> = Vec::with_capacity(keep + 1);
    let mut best_count = 0usize;
    let mut needed = cfg.max_iterations;
    let mut it = 0;
    while it < needed.min(cfg.max_iterations) {
        it += 1;
        let mut idx = [0usize; 4];
        for k in 0..4 {
            loop {
                let c = rng.random_range(0..n);
                if !idx[..k].contains(&c) {
                    idx[k] = c;
                    break;
                }
            }
        }
        let s = idx.map(|i| src[i]);
        let d = idx.map(|i| dst[i]);
        if degenerate(&s) || degenerate(&d) {
            continue;
        }
        let Some(h) = four_point(&s, &d) else {
            continue;
        };
        let (cost, count) = msac(&h, src, dst, t2);
        if top.len() < keep || cost < top[top.len() - 1].0 {
            let at = top.partition_point(|t| t.0 <= cost);
            top.insert(at, (cost, count, h));
            top.truncate(keep);
        }
        if count > best_count {
            best_count = count;
            let w = count as f64 / n as f64;
            let denom = (1.0 - w.powi(4)).ln();
            if denom < 0.0 {
                needed =
                    (((1.0 - cfg.confidence).ln() / denom).ceil() as usize).max(cfg.min_iterations);
            }
        }
    }
    // Local optimization of each kept hypothesis (see `polish`).
    let polished = polish(top, src, dst, t2);
    let mut best: Option<(Homography, f64, usize)> = None;
    for cand in polished {
        if best.as_ref().is_none_or(|b| cand.1 < b.1) {
            best = Some(cand);
        }
    }
    let (mut h, _, _) = best?;
    // Refit on all inliers, twice: the refit's own inlier set is a little larger.
    let (mut mask, mut count) = inliers_of(&h, src, dst, t2);
    for _ in 0..3 {
        let (s, d) = selected(src, dst, &mask);
        let Some(refit) = dlt(&s, &d) else { break };
        let (m2, c2) = inliers_of(&refit, src, dst, t2);
        if c2 < count {
            break;
        }
        h = refit;
        mask = m2;
        count = c2;
    }
    // Polish on the final inliers with the geometric (pixel) error.
    let (s, d) = selected(src, dst, &mask);
    let polished = super::refine::refine(&h, &s, &d, 20);
    let (m2, c2) = inliers_of(&polished, src, dst, t2);
    if c2 >= count {
        h = polished;
        mask = m2;
        count = c2;
    }
    Some(RansacResult {
        h,
        inliers: mask,
        count,
        iterations: it,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The local optimization as first written: each hypothesis alone.
    fn polish_each(
        top: Vec<(f64, usize, Homography)>,
        src: &[Point],
        dst: &[Point],
        t2: f64,
    ) -> Vec<Scored> {
        top.into_iter()
            .map(|(cost, count, h)| {
                let mut cand = (h, cost, count);
                for scale in POLISH_SCALES {
                    let (mask, _) = inliers_of(&cand.0, src, dst, t2 * scale * scale);
                    let (ss, dd) = selected(src, dst, &mask);
                    let Some(refit) = dlt(&ss, &dd) else { continue };
                    let (c2, n2) = msac(&refit, src, dst, t2);
                    if c2 < cand.1 {
                        cand = (refit, c2, n2);
                    }
                }
                cand
            })
            .collect()
    }

    /// Correspondences of a random homography with noise and a share of outliers, and kept
    /// hypotheses from random 4-point samples of them (many of one model, as RANSAC keeps).
    #[test]
    fn hypotheses_polished_side_by_side_equal_each_alone() {
        let mut rng = ChaCha8Rng::seed_from_u64(45);
        let mut shared_any = false;
        for case in 0..40 {
            let truth = Homography(nalgebra::Matrix3::new(
                1.0 + rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(-30.0..30.0),
                rng.random_range(-0.05..0.05),
                1.0 + rng.random_range(-0.05..0.05),
                rng.random_range(-30.0..30.0),
                rng.random_range(-1e-4..1e-4),
                rng.random_range(-1e-4..1e-4),
                1.0,
            ));
            let n = [6, 30, 200, 900][case % 4];
            let outliers = [0.0, 0.2, 0.5][case % 3];
            let (mut src, mut dst) = (Vec::new(), Vec::new());
            for _ in 0..n {
                let p = (rng.random_range(0.0..1280.0), rng.random_range(0.0..720.0));
                let q = if rng.random_bool(outliers) {
                    (rng.random_range(0.0..1280.0), rng.random_range(0.0..720.0))
                } else {
                    let m = truth.apply(p.0, p.1).unwrap();
                    (
                        m.0 + rng.random_range(-1.5..1.5),
                        m.1 + rng.random_range(-1.5..1.5),
                    )
                };
                src.push(p);
                dst.push(q);
            }
            let t2 = 9.0;
            let mut top = Vec::new();
            while top.len() < 16 {
                let idx: [usize; 4] = std::array::from_fn(|_| rng.random_range(0..n));
                let (s, d) = (idx.map(|i| src[i]), idx.map(|i| dst[i]));
                if let Some(h) = four_point(&s, &d) {
                    let (c, k) = msac(&h, &src, &dst, t2);
                    top.push((c, k, h));
                }
            }
            // Duplicates too, as the best samples of one model give.
            top[15] = top[0];
            let want = polish_each(top.clone(), &src, &dst, t2);
            let got = polish(top, &src, &dst, t2);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(bits_key(&g.0), bits_key(&w.0), "case {case}");
                assert_eq!((g.1.to_bits(), g.2), (w.1.to_bits(), w.2), "case {case}");
            }
            let mut distinct = want.iter().map(|w| bits_key(&w.0)).collect::<Vec<_>>();
            distinct.sort();
            distinct.dedup();
            shared_any |= distinct.len() < want.len();
        }
        // The cases include hypotheses that end on one model (the sharing is exercised).
        assert!(shared_any);
    }

    /// A homography's entries as bits (equal only when equal to the bit).
    fn bits_key(h: &Homography) -> Vec<u64> {
        h.0.iter().map(|v| v.to_bits()).collect()
    }
}
