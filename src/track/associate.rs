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

/// Largest rows + columns of one dense assignment: its (rows + cols)^2 cost matrix of f64 is
/// then at most 288 MB. Beyond it [`associate`] refuses rather than exhaust memory.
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
        return Err(crate::Error::Input(format!(
            "{rows} tracks x {cols} detections in one assignment: the dense solver takes at most \
             {MAX_ASSIGNMENT_SIDE} tracks and detections together (fewer detections per frame, or a \
             higher track.low_score, keep within it)"
        )));
    }
    let cost: Vec<f32> = similarity.iter().map(|s| 1.0 - s).collect();
    let matches = assign_with_limit(&cost, rows, cols, 1.0 - min_similarity);
    let mut row_used = vec![false; rows];
    let mut col_used = vec![false; cols];
    for &(r, c) in &matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    Ok(Assignment {
        matches,
        unmatched_rows: (0..rows).filter(|&r| !row_used[r]).collect(),
        unmatched_cols: (0..cols).filter(|&c| !col_used[c]).collect(),
    })
}

/// Assignment with a cost limit (as lapjv's `cost_limit`): a row or column may stay unmatched
/// at half the limit, so no pair above the limit is forced. Returns accepted (row, col) pairs.
pub fn assign_with_limit(cost: &[f32], rows: usize, cols: usize, limit: f32) -> Vec<(usize, usize)> {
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
