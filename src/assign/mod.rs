//! Linear assignment (minimum-cost matching of a rectangular matrix).
//!
//! The shortest-augmenting-path method of Jonker and Volgenant in the form of Crouse (2016), the
//! one SciPy's `linear_sum_assignment` uses. It follows SciPy's order of operations, so ties
//! break the same way, which keeps `eval` identical to TrackEval on degenerate inputs.
//! [`sparse`] solves the tracker's cost-limited assignment on the acceptable pairs alone.

pub mod sparse;
pub use sparse::assign_sparse_with_limit;

/// Minimum-cost assignment of a `rows x cols` row-major cost matrix. Returns `(row, col)` pairs,
/// sorted by row, `min(rows, cols)` of them. Costs must be finite.
pub fn linear_sum_assignment(cost: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    assert_eq!(cost.len(), rows * cols, "cost matrix size");
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    if rows > cols {
        // Solve the transpose, as SciPy does.
        let mut t = vec![0.0; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                t[c * rows + r] = cost[r * cols + c];
            }
        }
        let mut pairs: Vec<(usize, usize)> = solve(&t, cols, rows)
            .into_iter()
            .map(|(c, r)| (r, c))
            .collect();
        pairs.sort_unstable();
        return pairs;
    }
    solve(cost, rows, cols)
}

/// `rows <= cols`.
fn solve(cost: &[f64], nr: usize, nc: usize) -> Vec<(usize, usize)> {
    const NONE: usize = usize::MAX;
    let mut u = vec![0.0f64; nr];
    let mut v = vec![0.0f64; nc];
    let mut shortest = vec![f64::INFINITY; nc];
    let mut path = vec![NONE; nc];
    let mut col4row = vec![NONE; nr];
    let mut row4col = vec![NONE; nc];
    let mut sr = vec![false; nr];
    let mut sc = vec![false; nc];
    let mut remaining = vec![0usize; nc];
    for cur_row in 0..nr {
        // Dijkstra-like search for the shortest augmenting path from cur_row.
        let mut min_val = 0.0f64;
        let mut num_remaining = nc;
        for (it, r) in remaining.iter_mut().enumerate() {
            *r = nc - it - 1;
        }
        sr.iter_mut().for_each(|x| *x = false);
        sc.iter_mut().for_each(|x| *x = false);
        shortest.iter_mut().for_each(|x| *x = f64::INFINITY);
        let mut sink = NONE;
        let mut i = cur_row;
        while sink == NONE {
            let mut index = NONE;
            let mut lowest = f64::INFINITY;
            sr[i] = true;
            for it in 0..num_remaining {
                let j = remaining[it];
                let r = min_val + cost[i * nc + j] - u[i] - v[j];
                if r < shortest[j] {
                    path[j] = i;
                    shortest[j] = r;
                }
                if shortest[j] < lowest || (shortest[j] == lowest && row4col[j] == NONE) {
                    lowest = shortest[j];
                    index = it;
                }
            }
            min_val = lowest;
            if !min_val.is_finite() || index == NONE {
                // Only reachable with non-finite costs; callers never pass them.
                return Vec::new();
            }
            let j = remaining[index];
            if row4col[j] == NONE {
                sink = j;
            } else {
                i = row4col[j];
            }
            sc[j] = true;
            num_remaining -= 1;
            remaining[index] = remaining[num_remaining];
        }
        // Update the dual variables.
        u[cur_row] += min_val;
        for i in 0..nr {
            if sr[i] && i != cur_row {
                u[i] += min_val - shortest[col4row[i]];
            }
        }
        for j in 0..nc {
            if sc[j] {
                v[j] -= min_val - shortest[j];
            }
        }
        // Augment along the path.
        augment(&path, &mut row4col, &mut col4row, sink, cur_row);
    }
    (0..nr).map(|r| (r, col4row[r])).collect()
}

/// Flips the augmenting path ending at column `sink` (found from `cur_row`, `path[j]` the row
/// before column j) into the matching. Shared by the dense and the sparse solver.
pub(super) fn augment(
    path: &[usize],
    row4col: &mut [usize],
    col4row: &mut [usize],
    sink: usize,
    cur_row: usize,
) {
    let mut j = sink;
    loop {
        let i = path[j];
        row4col[j] = i;
        std::mem::swap(&mut col4row[i], &mut j);
        if i == cur_row {
            break;
        }
    }
}

/// Maximum-score assignment (for similarity matrices).
pub fn maximize(score: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let neg: Vec<f64> = score.iter().map(|s| -s).collect();
    linear_sum_assignment(&neg, rows, cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(cost: &[f64], rows: usize, cols: usize) -> f64 {
        // Best sum over injective maps of the smaller side into the larger.
        fn rec(
            cost: &[f64],
            rows: usize,
            cols: usize,
            r: usize,
            used: &mut Vec<bool>,
            transposed: bool,
        ) -> f64 {
            let (n, m) = if transposed {
                (cols, rows)
            } else {
                (rows, cols)
            };
            if r == n {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for c in 0..m {
                if !used[c] {
                    used[c] = true;
                    let x = if transposed {
                        cost[c * cols + r]
                    } else {
                        cost[r * cols + c]
                    };
                    best = best.min(x + rec(cost, rows, cols, r + 1, used, transposed));
                    used[c] = false;
                }
            }
            best
        }
        let transposed = rows > cols;
        let m = if transposed { rows } else { cols };
        rec(cost, rows, cols, 0, &mut vec![false; m], transposed)
    }

    #[test]
    fn matches_brute_force_on_random_matrices() {
        // A fixed seed: the same 400 random matrices on every run.
        let mut state = 0x1234_5678_9abc_def1u64;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..400 {
            let rows = 1 + (rnd() * 6.0) as usize;
            let cols = 1 + (rnd() * 6.0) as usize;
            // Some trials with many ties (small integers), some continuous.
            let cost: Vec<f64> = (0..rows * cols)
                .map(|_| {
                    if trial % 2 == 0 {
                        (rnd() * 4.0).floor()
                    } else {
                        rnd() * 10.0 - 3.0
                    }
                })
                .collect();
            let pairs = linear_sum_assignment(&cost, rows, cols);
            assert_eq!(pairs.len(), rows.min(cols));
            let mut seen_r = vec![false; rows];
            let mut seen_c = vec![false; cols];
            for &(r, c) in &pairs {
                assert!(!seen_r[r] && !seen_c[c], "row or column used twice");
                seen_r[r] = true;
                seen_c[c] = true;
            }
            let got: f64 = pairs.iter().map(|&(r, c)| cost[r * cols + c]).sum();
            let want = brute(&cost, rows, cols);
            assert!(
                (got - want).abs() < 1e-9,
                "{rows}x{cols}: got {got}, optimum {want}, {cost:?}"
            );
        }
    }

    #[test]
    fn empty_and_known() {
        assert!(linear_sum_assignment(&[], 0, 3).is_empty());
        let c = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0];
        assert_eq!(
            linear_sum_assignment(&c, 3, 3),
            vec![(0, 1), (1, 0), (2, 2)]
        );
    }
}
