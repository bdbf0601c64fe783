//! Cost-limited assignment on a sparse graph: the acceptable (row, column) pairs only, so time
//! and memory grow with the pairs, not with the number of rows and columns squared or cubed.
//!
//! The problem is the one [`crate::track::associate::assign_with_limit`] solves densely: every
//! row and every column may stay unmatched at half the cost limit `L`, so a pair is taken only
//! when it costs less than leaving both ends unmatched. As lap's `lapmod` does, it is written as a
//! perfect matching on an extended graph: rows are the real rows and one dummy row per column,
//! columns the real columns and one dummy column per row; real row r - dummy column r and dummy
//! row c - real column c cost L/2, and each real pair (r, c) is mirrored by a zero-cost pair
//! (dummy row c, dummy column r). The mirror pairs let the dummies pair up exactly where the real
//! rows and columns do, so the optimum is the dense one (whose dummy block is complete), with
//! about twice the pairs.
//!
//! The solver is the shortest-augmenting-path method of the dense one (Crouse's form of Jonker
//! and Volgenant, [`super::linear_sum_assignment`]) with each search a Dijkstra over the pairs
//! of the rows it reaches, on a heap, touching only those: in a crowd where most tracks find
//! their own detection free, a search reads one row's pairs.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

const NONE: usize = usize::MAX;

/// A heap entry: reduced distance, whether the column is matched (free ones first on ties, as
/// the dense solver prefers), the column.
#[derive(Clone, Copy, PartialEq)]
struct Entry(f64, bool, usize);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap.
        other
            .0
            .total_cmp(&self.0)
            .then(other.1.cmp(&self.1))
            .then(other.2.cmp(&self.2))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The extended graph in compressed rows: row `i`'s pairs are `cols[start[i]..start[i + 1]]`
/// with `costs` alike.
struct Graph {
    start: Vec<usize>,
    cols: Vec<usize>,
    costs: Vec<f64>,
}

impl Graph {
    fn extended(nr: usize, nc: usize, pairs: &[Vec<(usize, f64)>], limit: f64) -> Self {
        let half = limit / 2.0;
        let mut by_col: Vec<Vec<usize>> = vec![Vec::new(); nc];
        for (r, list) in pairs.iter().enumerate() {
            for &(c, _) in list {
                by_col[c].push(r);
            }
        }
        let edges: usize = pairs.iter().map(Vec::len).sum();
        let mut g = Graph {
            start: Vec::with_capacity(nr + nc + 1),
            cols: Vec::with_capacity(2 * edges + nr + nc),
            costs: Vec::with_capacity(2 * edges + nr + nc),
        };
        g.start.push(0);
        for (r, list) in pairs.iter().enumerate() {
            for &(c, cost) in list {
                g.cols.push(c);
                g.costs.push(cost);
            }
            g.cols.push(nc + r);
            g.costs.push(half);
            g.start.push(g.cols.len());
        }
        for (c, rows) in by_col.iter().enumerate() {
            g.cols.push(c);
            g.costs.push(half);
            for &r in rows {
                g.cols.push(nc + r);
                g.costs.push(0.0);
            }
            g.start.push(g.cols.len());
        }
        g
    }

    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, b) = (self.start[i], self.start[i + 1]);
        self.cols[a..b]
            .iter()
            .copied()
            .zip(self.costs[a..b].iter().copied())
    }
}

/// Minimum-cost assignment of `nr` rows to `nc` columns where `pairs[r]` lists row r's
/// acceptable columns with their costs (each at most `limit`, no column twice); a row or column
/// may stay unmatched at `limit / 2`. Returns the matched (row, column) pairs by row.
pub fn assign_sparse_with_limit(
    nr: usize,
    nc: usize,
    pairs: &[Vec<(usize, f64)>],
    limit: f64,
) -> Vec<(usize, usize)> {
    assert_eq!(pairs.len(), nr, "one pair list per row");
    if nr == 0 || nc == 0 || pairs.iter().all(Vec::is_empty) {
        return Vec::new();
    }
    let g = Graph::extended(nr, nc, pairs, limit);
    let n = nr + nc;
    let mut u = vec![0.0f64; n];
    let mut v = vec![0.0f64; n];
    let mut shortest = vec![f64::INFINITY; n];
    let mut path = vec![NONE; n];
    let mut col4row = vec![NONE; n];
    let mut row4col = vec![NONE; n];
    let mut scanned = vec![false; n];
    let (mut touched, mut rows_seen, mut cols_seen) = (Vec::new(), Vec::new(), Vec::new());
    let mut heap = BinaryHeap::new();
    for cur_row in 0..n {
        let mut min_val = 0.0f64;
        let mut i = cur_row;
        let sink = loop {
            rows_seen.push(i);
            for (j, cost) in g.row(i) {
                if scanned[j] {
                    continue;
                }
                let r = min_val + cost - u[i] - v[j];
                if r < shortest[j] {
                    if shortest[j] == f64::INFINITY {
                        touched.push(j);
                    }
                    path[j] = i;
                    shortest[j] = r;
                    heap.push(Entry(r, row4col[j] != NONE, j));
                }
            }
            // The nearest column not yet scanned (stale heap entries skipped). The extended
            // graph has a perfect matching, so a free column is always reachable.
            let j = loop {
                match heap.pop() {
                    Some(Entry(d, _, j)) if !scanned[j] && d == shortest[j] => break Some(j),
                    Some(_) => continue,
                    None => break None,
                }
            };
            let Some(j) = j else {
                debug_assert!(false, "no augmenting path in the extended graph");
                break NONE;
            };
            min_val = shortest[j];
            scanned[j] = true;
            cols_seen.push(j);
            if row4col[j] == NONE {
                break j;
            }
            i = row4col[j];
        };
        if sink == NONE {
            break;
        }
        // The dual update of the dense solver, over what this search reached.
        u[cur_row] += min_val;
        for &i in &rows_seen {
            if i != cur_row {
                u[i] += min_val - shortest[col4row[i]];
            }
        }
        for &j in &cols_seen {
            v[j] -= min_val - shortest[j];
        }
        super::augment(&path, &mut row4col, &mut col4row, sink, cur_row);
        for &j in &touched {
            shortest[j] = f64::INFINITY;
            scanned[j] = false;
        }
        touched.clear();
        rows_seen.clear();
        cols_seen.clear();
        heap.clear();
    }
    (0..nr)
        .filter(|&r| col4row[r] < nc)
        .map(|r| (r, col4row[r]))
        .collect()
}
