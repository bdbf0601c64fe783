//! What lets the evaluation scale with the boxes instead of their square: per frame only the
//! pairs of boxes that overlap (IoU > 0; every other pair has similarity 0 and adds nothing
//! to any metric), and matchings solved on those pairs. A frame or id table small enough
//! ([`DENSE_LIMIT`] entries) is solved densely exactly as TrackEval does, so ties break as
//! SciPy breaks them; a larger one by the sparse shortest-augmenting-path solver, which finds a
//! matching of the same total score (the same one when the optimum is unique).

use crate::assign::{assign_sparse_with_limit, maximize};
use crate::geometry::BoxLTWH;

use super::data::box_iou;

/// Most entries of a table solved densely (8 MB of f64): every frame of a MOTChallenge or
/// VisDrone sequence is far below it.
pub const DENSE_LIMIT: usize = 1 << 20;

/// A scored pair: (row, column, score).
pub type Entry = (u32, u32, f64);

/// The pairs of `gt` and `tracker` boxes whose IoU ([`box_iou`]) is above 0, sorted by
/// (gt, tracker): all pairs looked at when there are few, else the candidates that share a
/// cell of a grid sized to the boxes.
pub fn overlapping_pairs(gt: &[BoxLTWH], tracker: &[BoxLTWH]) -> Vec<Entry> {
    let mut out = Vec::new();
    if gt.is_empty() || tracker.is_empty() {
        return out;
    }
    let keep = |out: &mut Vec<Entry>, g: usize, t: usize| {
        let s = box_iou(&gt[g], &tracker[t]);
        if s > 0.0 {
            out.push((g as u32, t as u32, s));
        }
    };
    if gt.len() * tracker.len() <= 4096 {
        for g in 0..gt.len() {
            for t in 0..tracker.len() {
                keep(&mut out, g, t);
            }
        }
        return out;
    }
    let grid = Grid::new(tracker);
    let mut candidates = Vec::new();
    for (g, b) in gt.iter().enumerate() {
        candidates.clear();
        grid.candidates(b, &mut candidates);
        candidates.sort_unstable();
        candidates.dedup();
        for &t in &candidates {
            keep(&mut out, g, t as usize);
        }
    }
    out
}

/// Tracker boxes bucketed by the cells of a uniform grid they touch (cell: twice the median
/// box size), for finding the boxes near a box.
struct Grid {
    origin: (f64, f64),
    cell: f64,
    cols: usize,
    rows: usize,
    /// Box indices per cell, row-major.
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(boxes: &[BoxLTWH]) -> Self {
        let mut sizes: Vec<f64> = boxes
            .iter()
            .map(|b| b.width.max(b.height))
            .filter(|s| s.is_finite() && *s > 0.0)
            .collect();
        sizes.sort_by(f64::total_cmp);
        let median = sizes.get(sizes.len() / 2).copied().unwrap_or(1.0);
        let left = boxes.iter().map(|b| b.left).fold(f64::INFINITY, f64::min);
        let top = boxes.iter().map(|b| b.top).fold(f64::INFINITY, f64::min);
        let right = boxes
            .iter()
            .map(|b| b.right())
            .fold(f64::NEG_INFINITY, f64::max);
        let bottom = boxes
            .iter()
            .map(|b| b.bottom())
            .fold(f64::NEG_INFINITY, f64::max);
        // At most ~4 cells a box on average, and never more cells than a few per box.
        let span = (right - left).max(bottom - top).max(1.0);
        let cell = (2.0 * median).max(span / (4.0 * (boxes.len() as f64).sqrt().max(1.0)));
        let cols = (((right - left) / cell).floor() as usize + 1).min(1 << 12);
        let rows = (((bottom - top) / cell).floor() as usize + 1).min(1 << 12);
        let mut grid = Self {
            origin: (left, top),
            cell,
            cols,
            rows,
            cells: vec![Vec::new(); cols * rows],
        };
        for (i, b) in boxes.iter().enumerate() {
            let (c0, c1, r0, r1) = grid.span(b);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    grid.cells[r * cols + c].push(i as u32);
                }
            }
        }
        grid
    }

    /// The cells `b` touches (clamped to the grid): columns c0..=c1, rows r0..=r1.
    fn span(&self, b: &BoxLTWH) -> (usize, usize, usize, usize) {
        let at = |v: f64, o: f64, n: usize| -> usize {
            let k = ((v - o) / self.cell).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(n - 1)
            }
        };
        (
            at(b.left, self.origin.0, self.cols),
            at(b.right(), self.origin.0, self.cols),
            at(b.top, self.origin.1, self.rows),
            at(b.bottom(), self.origin.1, self.rows),
        )
    }

    /// Every box sharing a cell with `b` (with repeats).
    fn candidates(&self, b: &BoxLTWH, out: &mut Vec<u32>) {
        let (c0, c1, r0, r1) = self.span(b);
        for r in r0..=r1 {
            for c in c0..=c1 {
                out.extend_from_slice(&self.cells[r * self.cols + c]);
            }
        }
    }
}

/// A maximum-score matching of `rows` x `cols` whose only non-zero scores are `entries` (no
/// pair twice): the matched pairs with a score above `f64::EPSILON`, sorted by row. Solved
/// densely (SciPy's order, as TrackEval) when `rows * cols <= dense_limit`, else on the pairs.
pub fn max_score_matching(
    rows: usize,
    cols: usize,
    entries: &[Entry],
    dense_limit: usize,
) -> Vec<(usize, usize)> {
    if rows == 0 || cols == 0 || entries.is_empty() {
        return Vec::new();
    }
    if rows.saturating_mul(cols) <= dense_limit {
        let mut score = vec![0.0; rows * cols];
        for &(r, c, s) in entries {
            score[r as usize * cols + c as usize] = s;
        }
        return maximize(&score, rows, cols)
            .into_iter()
            .filter(|&(r, c)| score[r * cols + c] > f64::EPSILON)
            .collect();
    }
    // On the pairs: a pair costs `limit - score`, leaving both ends unmatched `limit`, so the
    // minimum cost is the maximum score.
    let top = entries.iter().map(|e| e.2).fold(0.0f64, f64::max);
    let limit = top + 1.0;
    let mut per_row: Vec<Vec<(usize, f64)>> = vec![Vec::new(); rows];
    for &(r, c, s) in entries {
        if s > f64::EPSILON {
            per_row[r as usize].push((c as usize, limit - s));
        }
    }
    let mut pairs = assign_sparse_with_limit(rows, cols, &per_row, limit);
    pairs.sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_boxes(n: usize, seed: u64, extent: f64) -> Vec<BoxLTWH> {
        let mut s = seed;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| BoxLTWH {
                left: next() * extent,
                top: next() * extent,
                width: 2.0 + next() * 20.0,
                height: 2.0 + next() * 20.0,
            })
            .collect()
    }

    #[test]
    fn the_grid_finds_every_overlapping_pair_that_the_full_scan_finds() {
        for (n, seed, extent) in [(90, 1, 120.0), (300, 2, 250.0), (1500, 3, 550.0)] {
            let gt = random_boxes(n, seed, extent);
            let tr = random_boxes(n + 7, seed + 100, extent);
            let mut full = Vec::new();
            for g in 0..gt.len() {
                for t in 0..tr.len() {
                    let s = box_iou(&gt[g], &tr[t]);
                    if s > 0.0 {
                        full.push((g as u32, t as u32, s));
                    }
                }
            }
            assert!(full.len() > n / 2, "{n}: too few overlaps to tell");
            assert_eq!(overlapping_pairs(&gt, &tr), full, "{n}");
        }
    }

    #[test]
    fn the_sparse_matching_scores_as_the_dense_one() {
        for seed in 1..20u64 {
            let gt = random_boxes(60, seed, 150.0);
            let tr = random_boxes(55, seed + 50, 150.0);
            let entries = overlapping_pairs(&gt, &tr);
            let total = |p: &[(usize, usize)]| -> f64 {
                p.iter()
                    .map(|&(r, c)| {
                        entries
                            .iter()
                            .find(|e| e.0 as usize == r && e.1 as usize == c)
                            .map_or(0.0, |e| e.2)
                    })
                    .sum()
            };
            let dense = max_score_matching(60, 55, &entries, usize::MAX);
            let sparse = max_score_matching(60, 55, &entries, 0);
            assert!(!dense.is_empty());
            assert!((total(&dense) - total(&sparse)).abs() < 1e-9, "seed {seed}");
            // Generic scores have one optimum: the same pairs.
            assert_eq!(dense, sparse, "seed {seed}");
        }
    }
}
