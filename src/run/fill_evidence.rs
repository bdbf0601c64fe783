//! Offline: how long a gap this sequence's tracks can be filled across, measured on the tracks
//! themselves before any gap is filled (`track.coast_evidence`). A detected box of a track is
//! left out and interpolated from the track's detected boxes around it (in stabilized
//! coordinates, as the filling does), at several spans; whether the interpolation hits the box
//! left out (IoU at least 0.5), by the span, is the evidence ([`HitRecord`]).

use crate::detection::TrackRow;
use crate::geometry::boxes::project_ltwh;
use crate::geometry::Homography;
use crate::hmf::iou;
use crate::track::evidence::{HitRecord, MEASURED_AGES};

/// At most this many detected boxes are left out per sequence (evenly spread over the tracks'
/// rows), so that a crowd of 2,000 costs no more than a street.
const MAX_LEFT_OUT: usize = 4000;

/// Half-spans (frames on each side of the box left out) tried for each box: the detected boxes
/// nearest beyond them are the gap's ends.
const HALF_SPANS: [usize; 5] = [1, 2, 4, 8, 15];

/// The longest gap (missing frames, at most `configured`) that the interpolation is measured
/// to fill with a hit at least [`crate::track::evidence::MIN_HIT_RATE`] of the time.
/// `rows[k]` is a detection where `detected[k]`; `to_prev[t]` = H(t-1 -> t), 0-based frames.
pub fn fill_horizon(
    rows: &[TrackRow],
    detected: &[bool],
    to_prev: &[Homography],
    configured: usize,
) -> (usize, HitRecord) {
    let record = left_out_record(rows, detected, to_prev);
    // A gap of g missing frames spans g + 1 frames from end to end: the record's age.
    let horizon = record.horizon(configured + 1).saturating_sub(1);
    (horizon.min(configured), record)
}

/// The interpolation's hits on left-out detections, by the frames from one end to the other.
fn left_out_record(rows: &[TrackRow], detected: &[bool], to_prev: &[Homography]) -> HitRecord {
    let mut record = HitRecord::default();
    // Each track's detected rows, in frame order (frames 0-based).
    let mut seen: Vec<(u32, usize, usize)> = rows
        .iter()
        .zip(detected)
        .enumerate()
        .filter(|(_, (_, &d))| d)
        .map(|(k, (r, _))| (r.id, r.frame as usize - 1, k))
        .collect();
    seen.sort_unstable();
    let stride = seen.len().div_ceil(MAX_LEFT_OUT).max(1);
    let in_range = |f: usize| f < to_prev.len();
    // H(a -> b), a < b, from the per-frame homographies.
    let forward = |a: usize, b: usize| Homography::composed(&to_prev[a + 1..=b]);
    for m in (0..seen.len()).step_by(stride) {
        let (id, fm, km) = seen[m];
        let mut last_pair = None;
        for half in HALF_SPANS {
            // The nearest detected rows of the same track at least `half` frames before and
            // after.
            let before = (0..m)
                .rev()
                .take_while(|&i| seen[i].0 == id)
                .find(|&i| seen[i].1 + half <= fm);
            let after = (m + 1..seen.len())
                .take_while(|&i| seen[i].0 == id)
                .find(|&i| seen[i].1 >= fm + half);
            let (Some(a), Some(b)) = (before, after) else {
                break;
            };
            let (fa, fb) = (seen[a].1, seen[b].1);
            if fb - fa > MEASURED_AGES || !in_range(fb) {
                break;
            }
            if last_pair == Some((a, b)) {
                continue;
            }
            last_pair = Some((a, b));
            let Some(hb) = forward(fm, fb).inverse() else {
                continue;
            };
            let (ra, rb) = (&rows[seen[a].2], &rows[seen[b].2]);
            let (Some(pa), Some(pb)) = (
                project_ltwh(&forward(fa, fm), &ra.bbox),
                project_ltwh(&hb, &rb.bbox),
            ) else {
                continue;
            };
            let s = (fm - fa) as f64 / (fb - fa) as f64;
            let q: [f32; 4] = std::array::from_fn(|k| (pa[k] + (pb[k] - pa[k]) * s) as f32);
            let t = &rows[km].bbox;
            let truth = [t.left, t.top, t.right(), t.bottom()].map(|v| v as f32);
            record.add(fb - fa, iou(&q, &truth) >= 0.5);
        }
    }
    record
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BoxLTWH;

    fn row(frame: u32, id: u32, left: f64) -> TrackRow {
        TrackRow {
            frame,
            id,
            bbox: BoxLTWH {
                left,
                top: 100.0,
                width: 20.0,
                height: 20.0,
            },
            score: 0.9,
            class: 1,
        }
    }

    /// Tracks seen every third frame: moving at a steady 3 px a frame, the interpolation hits
    /// and every gap stays fillable; zig-zagging 40 px (two box widths) from one detection to
    /// the next, it misses and no gap is filled; with the camera panning 5 px a frame, the
    /// steady tracks (steady on the ground, so moving in the image) still hit.
    #[test]
    fn gaps_are_filled_only_as_far_as_the_interpolation_hits() {
        let frames = 90;
        let run = |zigzag: bool, pan: f64| {
            let mut rows = Vec::new();
            for id in 1..=6u32 {
                for f in (0..frames).step_by(3) {
                    let ground = if zigzag {
                        200.0 + if (f / 3) % 2 == 0 { 0.0 } else { 40.0 }
                    } else {
                        100.0 + 3.0 * f as f64
                    };
                    rows.push(row(
                        f as u32 + 1,
                        id,
                        ground + 30.0 * id as f64 - pan * f as f64,
                    ));
                }
            }
            let detected = vec![true; rows.len()];
            let step = nalgebra::Matrix3::new(1.0, 0.0, -pan, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
            let to_prev = vec![Homography(step); frames];
            fill_horizon(&rows, &detected, &to_prev, 30)
        };
        let (steady, record) = run(false, 0.0);
        assert_eq!(steady, 30);
        assert!(record.totals().0 >= 100, "{:?}", record.totals());
        assert_eq!(record.totals().0, record.totals().1);
        assert_eq!(run(false, 5.0).0, 30);
        let (zigzag, record) = run(true, 0.0);
        assert_eq!(zigzag, 0, "{record:?}");
    }
}
