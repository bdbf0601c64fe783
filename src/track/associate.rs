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

/// [`associate`] on a sparse similarity: only pairs allowed by `min_similarity` are edges; the
/// bipartite graph splits into connected components, each solved by the dense solver on its
/// own rows and columns. The optimum is the dense one (no allowed edge joins two components).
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
    // Union-find over rows (0..nr) and columns (nr..nr + nc).
    let (nr, nc) = (rows.len(), cols.len());
    let mut parent: Vec<usize> = (0..nr + nc).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut edges: Vec<(usize, usize, f32)> = Vec::new();
    for (r, &i) in rows.iter().enumerate() {
        for &(pos, s) in &sim[i] {
            let Some(&c) = col_local.get(pos).filter(|&&c| c != usize::MAX) else {
                continue;
            };
            // The dense path's test, in the same f32 arithmetic.
            if 1.0 - s <= limit {
                edges.push((r, c, s));
                let (a, b) = (root(&mut parent, r), root(&mut parent, nr + c));
                parent[a] = b;
            }
        }
    }
    let mut components: std::collections::BTreeMap<usize, (Vec<usize>, Vec<usize>)> =
        Default::default();
    for r in 0..nr {
        let k = root(&mut parent, r);
        components.entry(k).or_default().0.push(r);
    }
    for c in 0..nc {
        let k = root(&mut parent, nr + c);
        components.entry(k).or_default().1.push(c);
    }
    // Similarities of every listed pair (also those below the limit: the dense block has them).
    let mut known: std::collections::HashMap<(usize, usize), f32> = Default::default();
    for (r, &i) in rows.iter().enumerate() {
        for &(pos, s) in &sim[i] {
            if let Some(&c) = col_local.get(pos).filter(|&&c| c != usize::MAX) {
                known.insert((r, c), s);
            }
        }
    }
    let _ = edges;
    let mut matches = Vec::new();
    for (rs, cs) in components.values() {
        if rs.is_empty() || cs.is_empty() {
            continue;
        }
        let mut block = Vec::with_capacity(rs.len() * cs.len());
        for &r in rs {
            for &c in cs {
                block.push(known.get(&(r, c)).copied().unwrap_or(0.0));
            }
        }
        let a = associate(&block, rs.len(), cs.len(), min_similarity)?;
        matches.extend(a.matches.iter().map(|&(r, c)| (rs[r], cs[c])));
    }
    // The dense solver reports matches by row.
    matches.sort_unstable();
    let mut row_used = vec![false; nr];
    let mut col_used = vec![false; nc];
    for &(r, c) in &matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    Ok(Assignment {
        matches,
        unmatched_rows: (0..nr).filter(|&r| !row_used[r]).collect(),
        unmatched_cols: (0..nc).filter(|&c| !col_used[c]).collect(),
    })
}
