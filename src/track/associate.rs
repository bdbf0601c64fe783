//! One association step: a similarity block (tracks x detections) in, the accepted matches and
//! the rows and columns left unmatched out — the shape of ByteTrack's `linear_assignment`.

use crate::assign::linear_sum_assignment;

/// The outcome of one assignment.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Assignment {
    /// Accepted (row, column) pairs, in the solver's order.
    pub matches: Vec<(usize, usize)>,
    /// Rows with no accepted match, ascending.
    pub unmatched_rows: Vec<usize>,
    /// Columns with no accepted match, ascending.
    pub unmatched_cols: Vec<usize>,
}

/// Largest rows + columns solved densely: its (rows + cols)^2 cost matrix of f64 is then at most
/// 288 MB. Beyond it [`associate`] solves the same problem on the acceptable pairs alone.
pub const MAX_ASSIGNMENT_SIDE: usize = 6000;

/// Assigns rows to columns of the row-major `similarity` block (`rows` x `cols`) so the total
/// cost 1 - similarity is least, never accepting a pair below `min_similarity`.
pub fn associate(
    similarity: &[f32],
    rows: usize,
    cols: usize,
    min_similarity: f32,
) -> crate::Result<Assignment> {
    if rows.min(cols) > 0 && rows + cols > MAX_ASSIGNMENT_SIDE {
        let lists: Vec<Vec<(usize, f32)>> = similarity
            .chunks(cols)
            .map(|row| {
                row.iter()
                    .copied()
                    .enumerate()
                    .filter(|p| p.1 > 0.0)
                    .collect()
            })
            .collect();
        let (rs, cs): (Vec<usize>, Vec<usize>) = ((0..rows).collect(), (0..cols).collect());
        return associate_sparse(&lists, &rs, &cs, min_similarity);
    }
    let cost: Vec<f32> = similarity.iter().map(|s| 1.0 - s).collect();
    let matches = assign_with_limit(&cost, rows, cols, 1.0 - min_similarity);
    Ok(assignment(matches, rows, cols))
}

/// Assignment with a cost limit (as lapjv's `cost_limit`): a row or column may stay unmatched
/// at half the limit, so no pair above the limit is forced. Returns accepted (row, col) pairs.
pub fn assign_with_limit(
    cost: &[f32],
    rows: usize,
    cols: usize,
    limit: f32,
) -> Vec<(usize, usize)> {
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    let n = rows + cols;
    let big = 1e6f64;
    let mut c = vec![0f64; n * n];
    for r in 0..n {
        for k in 0..n {
            c[r * n + k] = if r < rows && k < cols {
                let v = cost[r * cols + k] as f64;
                if v <= limit as f64 {
                    v
                } else {
                    big
                }
            } else if r < rows {
                if k - cols == r {
                    limit as f64 / 2.0
                } else {
                    big
                }
            } else if k < cols {
                if r - rows == k {
                    limit as f64 / 2.0
                } else {
                    big
                }
            } else {
                0.0
            };
        }
    }
    linear_sum_assignment(&c, n, n)
        .into_iter()
        .filter(|&(r, k)| r < rows && k < cols && cost[r * cols + k] <= limit)
        .collect()
}

/// [`associate`] on a sparse similarity: only pairs allowed by `min_similarity` are edges,
/// solved by the sparse solver ([`crate::assign::assign_sparse_with_limit`]) in time and memory
/// proportional to them, with no size limit. The optimum is the dense one.
pub fn associate_sparse(
    sim: &[Vec<(usize, f32)>],
    rows: &[usize],
    cols: &[usize],
    min_similarity: f32,
) -> crate::Result<Assignment> {
    let limit = 1.0 - min_similarity;
    let max_pos = cols.iter().copied().max().map_or(0, |m| m + 1);
    let mut col_local = vec![usize::MAX; max_pos];
    for (c, &pos) in cols.iter().enumerate() {
        col_local[pos] = c;
    }
    let (nr, nc) = (rows.len(), cols.len());
    let pairs: Vec<Vec<(usize, f64)>> = rows
        .iter()
        .map(|&i| {
            sim[i]
                .iter()
                .filter_map(|&(pos, s)| {
                    let c = *col_local.get(pos).filter(|&&c| c != usize::MAX)?;
                    // The dense path's test and cost, in the same f32 arithmetic.
                    let cost = 1.0 - s;
                    (cost <= limit).then_some((c, cost as f64))
                })
                .collect()
        })
        .collect();
    let matches = crate::assign::assign_sparse_with_limit(nr, nc, &pairs, limit as f64);
    Ok(assignment(matches, nr, nc))
}

/// The matches with the rows and columns they leave unmatched.
fn assignment(matches: Vec<(usize, usize)>, nr: usize, nc: usize) -> Assignment {
    let mut row_used = vec![false; nr];
    let mut col_used = vec![false; nc];
    for &(r, c) in &matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    Assignment {
        matches,
        unmatched_rows: (0..nr).filter(|&r| !row_used[r]).collect(),
        unmatched_cols: (0..nc).filter(|&c| !col_used[c]).collect(),
    }
}
