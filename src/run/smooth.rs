//! Box placement: a track's boxes as its motion model places them, not as the detector drew
//! them. A constant-velocity Kalman filter over the track's frames in the stabilized view (the
//! state carried from frame to frame through the homography, so camera motion never enters it)
//! and a Rauch-Tung-Striebel backward pass over it: over a whole track offline
//! ([`smooth_rows`]), over the frames of a latency window online (a fixed-lag smoother, in
//! the latency window). Gaps inside a track are filled from the smoothed states.
//! Position, size and aspect are smoothed together (the state has all four and their rates).

use std::collections::VecDeque;

use crate::detection::TrackRow;
use crate::geometry::boxes::clipped;
use crate::geometry::{BoxLTWH, Homography, Ltrb};
use crate::track::kalman::{smoother_gain, BoxKalman, Cov, Noise, State};
use crate::track::lifecycle::border_extended;

/// One frame of a track's forward pass.
#[derive(Clone, Debug)]
struct Step {
    /// 0-based frame.
    frame: usize,
    /// The filter after this frame (its prediction where nothing was observed).
    filtered: BoxKalman,
    /// Set once the next frame is stepped: the prediction for it and the smoother's gain
    /// C = P M^T P_pred^-1 (M the carry and transition to the next frame).
    next: Option<(State, Cov)>,
}

/// A track's forward filter over consecutive frames, kept for a backward pass.
#[derive(Clone, Debug)]
pub struct TrackSmoother {
    steps: VecDeque<Step>,
}

/// The box of a state's mean.
fn ltrb_of(mean: &State) -> Ltrb {
    let (cx, cy, w, h) = (mean[0], mean[1], mean[2].max(1.0), mean[3].max(1.0));
    [
        (cx - w / 2.0) as f32,
        (cy - h / 2.0) as f32,
        (cx + w / 2.0) as f32,
        (cy + h / 2.0) as f32,
    ]
}

impl TrackSmoother {
    /// A smoother started at box `b` observed in frame `frame`.
    pub fn new(frame: usize, b: &Ltrb, noise: Noise) -> Self {
        let filtered = BoxKalman::with_noise(b, noise);
        let mut steps = VecDeque::new();
        steps.push_back(Step {
            frame,
            filtered,
            next: None,
        });
        Self { steps }
    }

    /// The newest frame stepped.
    pub fn last_frame(&self) -> usize {
        self.steps.back().map_or(0, |s| s.frame)
    }

    /// The oldest frame kept.
    pub fn first_frame(&self) -> usize {
        self.steps.front().map_or(0, |s| s.frame)
    }

    /// Steps to the next frame, `h` = H(last -> next): the state carried and predicted, then
    /// corrected by `observation` (none: predicted only). The observation's sides cut by the
    /// border of a `image` = (width, height) frame are restored from the prediction, the motion
    /// model's rule ([`border_extended`]).
    pub fn step(&mut self, h: &Homography, observation: Option<&Ltrb>, image: Option<(f32, f32)>) {
        let Some(last) = self.steps.back_mut() else {
            return;
        };
        // A state that does not map (behind the camera) stays where it was.
        let (carried, a) = last
            .filtered
            .carried_with_map(h)
            .unwrap_or_else(|| (last.filtered.clone(), Cov::identity()));
        let mut predicted = carried;
        predicted.predict(1);
        let m = BoxKalman::transition(1) * a;
        let gain = smoother_gain(&last.filtered.cov, &m, &predicted.cov).unwrap_or_else(Cov::zeros);
        last.next = Some((predicted.mean, gain));
        let frame = last.frame + 1;
        let mut filtered = predicted;
        if let Some(b) = observation {
            filtered.update(&border_extended(b, &filtered.ltrb(), image));
        }
        self.steps.push_back(Step {
            frame,
            filtered,
            next: None,
        });
    }

    /// The smoothed boxes of frames `from..=last`, oldest first: the backward pass from the
    /// newest frame (given everything stepped). Empty when `from` is not kept.
    pub fn smoothed_from(&self, from: usize) -> Vec<Ltrb> {
        let (first, last) = (self.first_frame(), self.last_frame());
        if from < first || from > last {
            return Vec::new();
        }
        let start = from - first;
        let mut out = Vec::with_capacity(self.steps.len() - start);
        let mut x = self.steps[self.steps.len() - 1].filtered.mean;
        out.push(ltrb_of(&x));
        for k in (start..self.steps.len() - 1).rev() {
            let s = &self.steps[k];
            x = match &s.next {
                Some((predicted, gain)) => s.filtered.mean + gain * (x - predicted),
                None => s.filtered.mean,
            };
            out.push(ltrb_of(&x));
        }
        out.reverse();
        out
    }

    /// The smoothed box of frame `at` alone (the backward pass from the newest frame, as
    /// [`Self::smoothed_from`] gives it, without keeping the other frames); `None` when `at` is
    /// not kept.
    pub fn smoothed_at(&self, at: usize) -> Option<Ltrb> {
        let (first, last) = (self.first_frame(), self.last_frame());
        if at < first || at > last {
            return None;
        }
        let mut x = self.steps[self.steps.len() - 1].filtered.mean;
        for k in (at - first..self.steps.len() - 1).rev() {
            let s = &self.steps[k];
            x = match &s.next {
                Some((predicted, gain)) => s.filtered.mean + gain * (x - predicted),
                None => s.filtered.mean,
            };
        }
        Some(ltrb_of(&x))
    }

    /// Forgets the frames before `frame`, keeping at least the newest (the forward filter).
    pub fn forget_before(&mut self, frame: usize) {
        while self.steps.len() > 1 && self.steps.front().is_some_and(|s| s.frame < frame) {
            self.steps.pop_front();
        }
    }
}

/// Whether a filled-in box belongs in the frame: some of it inside the image (an object that
/// left the view is not put back into it). The smoothed box is the object's whole extent (the
/// border rule restores the sides a detector cuts), so an object half out of view still counts,
/// as the ground truth counts it.
fn in_view(b: &Ltrb, image: (f32, f32)) -> bool {
    let c = clipped(b, image);
    let (cx, cy) = (0.5 * (c[0] + c[2]), 0.5 * (c[1] + c[3]));
    c[2] > c[0] && c[3] > c[1] && cx >= 0.0 && cy >= 0.0 && cx < image.0 && cy < image.1
}

/// A results row for frame `u` (0-based) with box `b`.
fn row_at(u: usize, b: &Ltrb, like: &TrackRow, score: f32) -> TrackRow {
    TrackRow {
        frame: u as u32 + 1,
        bbox: BoxLTWH::from_ltrb(b),
        score,
        ..*like
    }
}

/// Offline box placement over whole tracks: `rows` (any order) with `detected[k]` saying
/// whether row k is a matched detection (else a coasted, predicted box), `to_prev[t]` =
/// H(t-1 -> t). Each track's run of detections with gaps of at most `max_gap` frames (with
/// `earned`, and at most [`EARNED_FRAMES_PER_MATCH`](crate::track::config::EARNED_FRAMES_PER_MATCH) times the number of frames the track was
/// matched in) is
/// filtered forward and smoothed backward; its detected rows take the smoothed box (clipped to
/// the `image`), its frames in between (coasted or missing) the smoothed state where it is in
/// view, scored as the lower of the detections around. A run of one detection keeps its box;
/// coasted rows outside every run stay as they are. Returns rows sorted by (frame, id).
pub fn smooth_rows(
    rows: Vec<TrackRow>,
    detected: &[bool],
    to_prev: &[Homography],
    max_gap: usize,
    earned: bool,
    image: (f32, f32),
    noise: Noise,
) -> Vec<TrackRow> {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by_key(|&k| (rows[k].id, rows[k].frame));
    let mut out = Vec::with_capacity(rows.len());
    for track in order.chunk_by(|&a, &b| rows[a].id == rows[b].id) {
        let obs: Vec<usize> = track
            .iter()
            .copied()
            .filter(|&k| detected.get(k).copied().unwrap_or(true))
            .collect();
        // Runs of detections whose gaps are short enough to fill (with `earned`, no longer than
        // twice the frames the track was matched in).
        let max_gap = if earned {
            max_gap.min(crate::track::config::EARNED_FRAMES_PER_MATCH * obs.len())
        } else {
            max_gap
        };
        let runs: Vec<&[usize]> = obs
            .chunk_by(|&a, &b| (rows[b].frame - rows[a].frame) as usize <= max_gap + 1)
            .collect();
        let spans: Vec<(u32, u32)> = runs
            .iter()
            .map(|r| (rows[r[0]].frame, rows[r[r.len() - 1]].frame))
            .collect();
        for run in runs {
            out.extend(smooth_run(&rows, run, to_prev, image, noise));
        }
        // Coasted rows outside every run (after the last detection, in long gaps).
        for &k in track {
            let f = rows[k].frame;
            let coasted = !detected.get(k).copied().unwrap_or(true);
            if coasted && !spans.iter().any(|&(a, b)| a <= f && f <= b) {
                out.push(rows[k]);
            }
        }
    }
    out.sort_by_key(|r| (r.frame, r.id));
    out
}

/// One run of a track's detections (`run`: indices into `rows`, in frame order).
fn smooth_run(
    rows: &[TrackRow],
    run: &[usize],
    to_prev: &[Homography],
    image: (f32, f32),
    noise: Noise,
) -> Vec<TrackRow> {
    let first = &rows[run[0]];
    if run.len() == 1 {
        return vec![*first];
    }
    let f0 = first.frame as usize - 1;
    let mut smoother = TrackSmoother::new(f0, &first.bbox.to_ltrb(), noise);
    let mut next = 1;
    for u in f0 + 1..rows[run[run.len() - 1]].frame as usize {
        let observation = (rows[run[next]].frame as usize - 1 == u).then(|| {
            next += 1;
            rows[run[next - 1]].bbox.to_ltrb()
        });
        let h = to_prev.get(u).copied().unwrap_or_else(Homography::identity);
        smoother.step(&h, observation.as_ref(), Some(image));
    }
    let boxes = smoother.smoothed_from(f0);
    let mut out = Vec::with_capacity(boxes.len());
    let mut k = 0;
    for (i, b) in boxes.iter().enumerate() {
        let u = f0 + i;
        let here = &rows[run[k]];
        if here.frame as usize - 1 == u {
            out.push(row_at(u, &clipped(b, image), here, here.score));
            k += 1;
        } else if in_view(b, image) {
            let (before, after) = (&rows[run[k - 1]], here);
            let score = before.score.min(after.score);
            out.push(row_at(u, &clipped(b, image), before, score));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: u32, x: f64) -> TrackRow {
        TrackRow {
            frame,
            id: 1,
            bbox: BoxLTWH {
                left: x,
                top: 100.0,
                width: 40.0,
                height: 30.0,
            },
            score: 0.9,
            class: 4,
        }
    }

    fn placement() -> Noise {
        let cfg = crate::track::TrackerConfig {
            filtered_boxes: true,
            ..Default::default()
        };
        cfg.smoother_noise().expect("on")
    }

    #[test]
    fn a_single_detection_is_reported_as_detected_and_a_gap_is_filled() {
        let to_prev = vec![Homography::identity(); 20];
        let noise = placement();
        let one = smooth_rows(
            vec![row(3, 50.0)],
            &[true],
            &to_prev,
            30,
            false,
            (640.0, 480.0),
            noise,
        );
        assert_eq!(one, vec![row(3, 50.0)]);
        // Frames 1-4 and 8-10 seen, 5-7 missing: filled, on the straight path.
        let rows: Vec<TrackRow> = [1, 2, 3, 4, 8, 9, 10]
            .iter()
            .map(|&f| row(f, 10.0 * f as f64))
            .collect();
        let flags = vec![true; rows.len()];
        let out = smooth_rows(rows, &flags, &to_prev, 30, false, (640.0, 480.0), noise);
        assert_eq!(out.len(), 10);
        for r in &out {
            assert!((r.bbox.left - 10.0 * r.frame as f64).abs() < 0.5, "{r:?}");
        }
        // A gap longer than max_gap is not filled.
        let rows = vec![row(1, 10.0), row(2, 20.0), row(9, 90.0)];
        let out = smooth_rows(rows, &[true; 3], &to_prev, 3, false, (640.0, 480.0), noise);
        assert_eq!(out.len(), 3);
    }

    #[test]
    fn a_track_fills_only_the_gaps_it_earned() {
        let to_prev = vec![Homography::identity(); 40];
        let noise = placement();
        let flags = |rows: &[TrackRow]| vec![true; rows.len()];
        // Seen three times around 7 missing frames (more than 2 x 3): not filled when earned.
        let short = vec![row(1, 10.0), row(2, 20.0), row(10, 100.0)];
        let out = smooth_rows(
            short.clone(),
            &flags(&short),
            &to_prev,
            30,
            true,
            (640.0, 480.0),
            noise,
        );
        assert_eq!(out.len(), 3);
        let out = smooth_rows(
            short.clone(),
            &flags(&short),
            &to_prev,
            30,
            false,
            (640.0, 480.0),
            noise,
        );
        assert_eq!(out.len(), 10);
        // Seen four times around the same 7 (at most 2 x 4): filled.
        let long = vec![row(1, 10.0), row(2, 20.0), row(10, 100.0), row(11, 110.0)];
        let out = smooth_rows(
            long.clone(),
            &flags(&long),
            &to_prev,
            30,
            true,
            (640.0, 480.0),
            noise,
        );
        assert_eq!(out.len(), 11);
    }

    #[test]
    fn boxes_are_clipped_to_the_image() {
        let to_prev = vec![Homography::identity(); 10];
        let rows: Vec<TrackRow> = (1..=5).map(|f| row(f, -10.0)).collect();
        let out = smooth_rows(
            rows,
            &[true; 5],
            &to_prev,
            30,
            false,
            (640.0, 480.0),
            placement(),
        );
        assert!(out.iter().all(|r| r.bbox.left >= 0.0 && r.bbox.width > 0.0));
    }
}
