//! Offline tracklet linking (`[link]`): after the frame-by-frame pass, a track that ended and a
//! track that began later are joined when each one's motion, carried across the gap through
//! the homographies, lands on the other. Camera motion is removed exactly (the homographies are
//! known), so the only uncertainty is the object's own motion over the gap. One assignment over
//! every (end, start) pair decides all links at once; the joined track keeps the earlier id,
//! and the gap is filled afterwards as any other gap ([`super::gaps::interpolate_gaps`]).

use crate::assign::assign_sparse_with_limit;
use crate::detection::TrackRow;
use crate::geometry::{BoxLTWH, Homography};
pub use crate::track::config::LinkConfig;

/// The part of a track linking reads: its first and last boxes and its velocity at each end.
struct Tracklet {
    /// The track it comes from, and which piece of it (0: the first).
    id: u32,
    piece: usize,
    class: i32,
    first: (usize, BoxLTWH),
    last: (usize, BoxLTWH),
    /// Centre velocity at the start, pixels per frame in the first frame's coordinates.
    v_first: (f64, f64),
    /// Centre velocity at the end, in the last frame's coordinates.
    v_last: (f64, f64),
}

fn centre(b: &BoxLTWH) -> (f64, f64) {
    (b.left + 0.5 * b.width, b.top + 0.5 * b.height)
}

/// H(0 -> t) for every frame, from `to_prev[t]` = H(t-1 -> t); H(a -> b) is then
/// `cumulative[b] * cumulative[a]^-1`.
struct Chain {
    cumulative: Vec<Homography>,
    inverse: Vec<Homography>,
}

impl Chain {
    fn new(to_prev: &[Homography]) -> Self {
        let mut cumulative = Vec::with_capacity(to_prev.len());
        let mut h = Homography::identity();
        for (t, step) in to_prev.iter().enumerate() {
            if t > 0 {
                h = step.after(&h);
            }
            cumulative.push(h);
        }
        let inverse = cumulative
            .iter()
            .map(|h| h.inverse().unwrap_or_else(Homography::identity))
            .collect();
        Self {
            cumulative,
            inverse,
        }
    }

    /// H(a -> b) (0-based frames).
    fn between(&self, a: usize, b: usize) -> Homography {
        self.cumulative[b].after(&self.inverse[a])
    }
}

/// Velocity of `rows` (one track, sorted by frame) at its start or end, in the coordinates of
/// that end's frame: the displacement to the row `k` rows away, carried into that frame.
fn velocity(rows: &[&TrackRow], chain: &Chain, k: usize, at_end: bool) -> (f64, f64) {
    if rows.len() < 2 {
        return (0.0, 0.0);
    }
    let k = k.min(rows.len() - 1);
    let (near, far) = if at_end {
        (rows[rows.len() - 1], rows[rows.len() - 1 - k])
    } else {
        (rows[0], rows[k])
    };
    let (fn_, ff) = (near.frame as usize - 1, far.frame as usize - 1);
    let c = centre(&far.bbox);
    let Some(p) = chain.between(ff, fn_).apply(c.0, c.1) else {
        return (0.0, 0.0);
    };
    let n = centre(&near.bbox);
    let dt = fn_ as f64 - ff as f64;
    if dt == 0.0 {
        return (0.0, 0.0);
    }
    ((n.0 - p.0) / dt, (n.1 - p.1) / dt)
}

/// How far `from`'s centre, moved by `v` over `gap` frames and carried by `h` into the other
/// frame, lands from `to`'s centre, in `to`'s box diagonals; `None` when it does not map.
fn miss(from: &BoxLTWH, v: (f64, f64), gap: f64, h: &Homography, to: &BoxLTWH) -> Option<f64> {
    let c = centre(from);
    let p = h.apply(c.0 + v.0 * gap, c.1 + v.1 * gap)?;
    let t = centre(to);
    let diag = (to.width * to.width + to.height * to.height)
        .sqrt()
        .max(1.0);
    Some(((p.0 - t.0).powi(2) + (p.1 - t.1).powi(2)).sqrt() / diag)
}

/// Joins tracks of `rows` across gaps (see the module); `to_prev[t]` = H(t-1 -> t). Returns
/// the rows with the later track of each link renamed to the earlier one's id; the number of
/// links is the second value.
pub fn link_tracklets(
    rows: Vec<TrackRow>,
    to_prev: &[Homography],
    cfg: &LinkConfig,
) -> (Vec<TrackRow>, usize) {
    if !cfg.enabled || rows.is_empty() || to_prev.is_empty() {
        return (rows, 0);
    }
    let chain = Chain::new(to_prev);
    let frames = to_prev.len();
    let mut by_id: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    for (k, r) in rows.iter().enumerate() {
        if (r.frame as usize) >= 1 && (r.frame as usize) <= frames {
            by_id.entry(r.id).or_default().push(k);
        }
    }
    // Pieces: each track whole, or cut at its gaps; piece_of[row] names the row's piece.
    let mut tracklets: Vec<Tracklet> = Vec::new();
    let mut piece_of = vec![usize::MAX; rows.len()];
    for (id, mut ks) in by_id {
        ks.sort_by_key(|&k| rows[k].frame);
        let cuts: Vec<&[usize]> = if cfg.split_at_gaps {
            ks.chunk_by(|&a, &b| rows[b].frame == rows[a].frame + 1)
                .collect()
        } else {
            vec![&ks[..]]
        };
        for (piece, part) in cuts.into_iter().enumerate() {
            let rs: Vec<&TrackRow> = part.iter().map(|&k| &rows[k]).collect();
            for &k in part {
                piece_of[k] = tracklets.len();
            }
            let (a, b) = (rs[0], rs[rs.len() - 1]);
            tracklets.push(Tracklet {
                id,
                piece,
                class: a.class,
                first: (a.frame as usize - 1, a.bbox),
                last: (b.frame as usize - 1, b.bbox),
                v_first: velocity(&rs, &chain, cfg.velocity_frames, false),
                v_last: velocity(&rs, &chain, cfg.velocity_frames, true),
            });
        }
    }
    // Candidate links: the end of i before the start of j, within the gap and the gate both
    // ways (i's end carried forward onto j's start, j's start carried back onto i's end).
    let mut starts: Vec<usize> = (0..tracklets.len()).collect();
    starts.sort_by_key(|&j| tracklets[j].first.0);
    let mut pairs: Vec<Vec<(usize, f64)>> = vec![Vec::new(); tracklets.len()];
    for (i, a) in tracklets.iter().enumerate() {
        let (e, end_box) = a.last;
        let from = starts.partition_point(|&j| tracklets[j].first.0 <= e);
        for &j in &starts[from..] {
            let b = &tracklets[j];
            let (s, start_box) = b.first;
            let gap = s - e;
            if gap > cfg.max_gap {
                break;
            }
            if b.class != a.class {
                continue;
            }
            let fwd = chain.between(e, s);
            let bwd = chain.between(s, e);
            let g = gap as f64;
            let (Some(df), Some(db)) = (
                miss(&end_box, a.v_last, g, &fwd, &start_box),
                miss(&start_box, (-b.v_first.0, -b.v_first.1), g, &bwd, &end_box),
            ) else {
                continue;
            };
            let gate = (cfg.gate + cfg.gate_growth * (gap - 1) as f32) as f64;
            let d = 0.5 * (df + db);
            if d >= gate {
                continue;
            }
            // Areas compared in the start's frame.
            let carried = crate::geometry::boxes::project_ltwh(&fwd, &end_box);
            let ratio = carried.map(|q| {
                let area = (q[2] - q[0]) * (q[3] - q[1]);
                let other = start_box.width * start_box.height;
                (area / other).max(other / area)
            });
            if !ratio.is_some_and(|r| r.is_finite() && r <= cfg.max_area_ratio as f64) {
                continue;
            }
            let own = b.id == a.id && b.piece == a.piece + 1;
            let bias = if own { cfg.keep_bias as f64 } else { 1.0 };
            pairs[i].push((j, bias * d / gate));
        }
    }
    let links = assign_sparse_with_limit(tracklets.len(), tracklets.len(), &pairs, 1.0);
    // Chains of pieces: each chain takes the id of its head's track when the head is that
    // track's first piece, else a new id; a link that only continues a piece's own track is
    // not counted.
    let mut next: Vec<Option<usize>> = vec![None; tracklets.len()];
    let mut has_prev = vec![false; tracklets.len()];
    let mut joined = 0;
    for &(i, j) in &links {
        next[i] = Some(j);
        has_prev[j] = true;
        let (a, b) = (&tracklets[i], &tracklets[j]);
        if !(a.id == b.id && b.piece == a.piece + 1) {
            joined += 1;
        }
    }
    let mut fresh = tracklets.iter().map(|t| t.id).max().unwrap_or(0);
    let mut id_of = vec![0u32; tracklets.len()];
    for head in (0..tracklets.len()).filter(|&i| !has_prev[i]) {
        let id = if tracklets[head].piece == 0 {
            tracklets[head].id
        } else {
            fresh += 1;
            fresh
        };
        let mut k = head;
        loop {
            id_of[k] = id;
            match next[k] {
                Some(j) => k = j,
                None => break,
            }
        }
    }
    let out = rows
        .into_iter()
        .zip(piece_of)
        .map(|(mut r, p)| {
            if p != usize::MAX {
                r.id = id_of[p];
            }
            r
        })
        .collect();
    (out, joined)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: u32, id: u32, x: f64) -> TrackRow {
        TrackRow {
            frame,
            id,
            bbox: BoxLTWH {
                left: x,
                top: 100.0,
                width: 20.0,
                height: 40.0,
            },
            score: 0.9,
            class: 1,
        }
    }

    /// The camera pans 3 px a frame; the object walks 2 px a frame in the world.
    fn scene() -> Vec<Homography> {
        (0..60)
            .map(|_| Homography::from_row_major(&[1.0, 0.0, -3.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]))
            .collect()
    }

    #[test]
    fn a_track_split_by_a_gap_is_rejoined_and_a_stranger_is_not() {
        let to_prev = scene();
        let mut rows = Vec::new();
        // In the image the object moves 2 - 3 = -1 px a frame.
        for f in 1..=20 {
            rows.push(row(f, 1, 400.0 - (f as f64 - 1.0)));
        }
        for f in 41..=60 {
            rows.push(row(f, 2, 400.0 - (f as f64 - 1.0)));
        }
        // Another object standing still in the world, starting far away.
        for f in 45..=60 {
            rows.push(row(f, 3, 100.0 - 3.0 * (f as f64 - 45.0)));
        }
        let on = LinkConfig {
            enabled: true,
            ..Default::default()
        };
        let (out, links) = link_tracklets(rows, &to_prev, &on);
        assert_eq!(links, 1);
        let ids: std::collections::BTreeSet<u32> = out.iter().map(|r| r.id).collect();
        assert_eq!(ids, [1, 3].into_iter().collect());
        assert!(out
            .iter()
            .filter(|r| r.frame > 40 && r.bbox.left > 200.0)
            .all(|r| r.id == 1));
    }

    #[test]
    fn a_take_over_after_a_gap_is_undone_when_tracks_are_cut_at_gaps() {
        // A static camera; P walks right, Q left. Both are missed in frames 21-24, and the
        // frame-by-frame pass gave each track the other object afterwards.
        let to_prev = vec![Homography::identity(); 40];
        let p = |f: u32| 100.0 + 4.0 * (f as f64 - 1.0);
        let q = |f: u32| 300.0 - 4.0 * (f as f64 - 1.0);
        let mut rows = Vec::new();
        for f in (1..=20).chain(25..=40) {
            let (one, two) = if f <= 20 { (p(f), q(f)) } else { (q(f), p(f)) };
            rows.push(row(f, 1, one));
            rows.push(row(f, 2, two));
        }
        let cfg = LinkConfig {
            enabled: true,
            split_at_gaps: true,
            ..Default::default()
        };
        let (out, links) = link_tracklets(rows.clone(), &to_prev, &cfg);
        assert_eq!(links, 2, "both pieces after the gap change hands");
        let id_at = |f: u32, x: f64| {
            out.iter()
                .find(|r| r.frame == f && r.bbox.left == x)
                .unwrap()
                .id
        };
        assert_eq!(id_at(40, p(40)), id_at(1, p(1)), "P keeps one identity");
        assert_eq!(id_at(40, q(40)), id_at(1, q(1)), "Q keeps one identity");
        // Without cutting, the frame-by-frame decision stands.
        let whole = LinkConfig {
            split_at_gaps: false,
            ..cfg
        };
        let (kept, links) = link_tracklets(rows.clone(), &to_prev, &whole);
        assert_eq!((kept, links), (rows, 0));
    }

    #[test]
    fn off_leaves_the_rows_alone() {
        let rows = vec![row(1, 1, 10.0), row(5, 2, 10.0)];
        let cfg = LinkConfig {
            enabled: false,
            ..Default::default()
        };
        let (out, links) = link_tracklets(rows.clone(), &scene(), &cfg);
        assert_eq!((out, links), (rows, 0));
    }
}
