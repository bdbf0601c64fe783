//! Offline gap filling: a track's missing frames between two matches are filled by
//! interpolating its box in stabilized coordinates (camera motion removed). The online
//! [`super::Tracker`] cannot look back and does not use it.

use crate::detection::TrackRow;
use crate::geometry::boxes::project_ltwh;
use crate::geometry::{BoxLTWH, Homography};

/// Fills gaps of at most `max_gap` frames inside each track (with `earned`, and at most
/// [`crate::track::config::EARNED_FRAMES_PER_MATCH`] times the number of its rows that are detections,
/// score above 0: a track earns its gaps): both ends are projected into the
/// missing frame through the homographies and blended linearly (camera motion removed, so the
/// blend follows the object, not the camera). Boxes whose centre falls outside the frame are not
/// added.
pub fn interpolate_gaps(
    mut rows: Vec<TrackRow>,
    to_prev: &[Homography],
    max_gap: usize,
    earned: bool,
    width: f64,
    height: f64,
) -> Vec<TrackRow> {
    rows.sort_by_key(|r| (r.id, r.frame));
    let mut hits: std::collections::HashMap<u32, usize> = Default::default();
    for r in &rows {
        *hits.entry(r.id).or_default() += usize::from(r.score > 0.0);
    }
    let mut out = Vec::with_capacity(rows.len());
    // H(a -> b) for a < b from the per-frame homographies.
    let forward = |a: usize, b: usize| Homography::composed(&to_prev[a + 1..=b]);
    for i in 0..rows.len() {
        out.push(rows[i]);
        if i + 1 == rows.len() || rows[i + 1].id != rows[i].id {
            continue;
        }
        let (a, b) = (rows[i], rows[i + 1]);
        let (fa, fb) = (a.frame as usize - 1, b.frame as usize - 1);
        let gap = fb - fa;
        let max_gap = if earned {
            max_gap.min(crate::track::config::EARNED_FRAMES_PER_MATCH * hits[&a.id])
        } else {
            max_gap
        };
        if gap < 2 || gap > max_gap + 1 {
            continue;
        }
        for u in fa + 1..fb {
            let ha = forward(fa, u);
            let Some(hb) = forward(u, fb).inverse() else {
                continue;
            };
            let (Some(pa), Some(pb)) = (project_ltwh(&ha, &a.bbox), project_ltwh(&hb, &b.bbox))
            else {
                continue;
            };
            let s = (u - fa) as f64 / gap as f64;
            if let Some(q) = blend_in_view(&pa, &pb, s, (width, height)) {
                out.push(filled_row(&q, u, &a, &b));
            }
        }
    }
    out
}

/// The blend `pa + (pb - pa) * w` of two boxes (left, top, right, bottom) carried into the
/// same frame of a `frame` = (width, height) image; `None` when it has no area or its centre
/// is outside the image (an object that left the view is not put back into it).
pub(super) fn blend_in_view(
    pa: &[f64; 4],
    pb: &[f64; 4],
    w: f64,
    frame: (f64, f64),
) -> Option<[f64; 4]> {
    let q: [f64; 4] = std::array::from_fn(|k| pa[k] + (pb[k] - pa[k]) * w);
    let (cx, cy) = (0.5 * (q[0] + q[2]), 0.5 * (q[1] + q[3]));
    let inside = cx >= 0.0 && cy >= 0.0 && cx < frame.0 && cy < frame.1;
    (inside && q[2] > q[0] && q[3] > q[1]).then_some(q)
}

/// The row filled in for frame `u` (0-based) between track rows `a` and `b`: box `q` (left,
/// top, right, bottom, in frame u), the lower of the two scores, `a`'s id and class.
pub(super) fn filled_row(q: &[f64; 4], u: usize, a: &TrackRow, b: &TrackRow) -> TrackRow {
    TrackRow {
        frame: u as u32 + 1,
        id: a.id,
        bbox: BoxLTWH {
            left: q[0],
            top: q[1],
            width: q[2] - q[0],
            height: q[3] - q[1],
        },
        score: a.score.min(b.score),
        class: a.class,
    }
}
