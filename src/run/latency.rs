//! Deciding late on a live stream (`--latency N`, [`super::Tracker::with_latency`]): frame t's
//! tracks are given out when frame t+N has been tracked. By then a track that was missed in
//! frame t and found again within the N frames is known to have been there: its coasted
//! (predicted) box, or its missing box, is replaced by the interpolation between the boxes
//! before and after, in stabilized coordinates as the offline gap filling does. N = 0 gives
//! every frame out as it was tracked, unchanged.

use std::collections::{HashMap, VecDeque};

use super::smooth::TrackSmoother;
use crate::detection::TrackRow;
use crate::geometry::boxes::clipped;
use crate::geometry::boxes::project_ltwh;
use crate::geometry::{BoxLTWH, Homography};
use crate::track::kalman::Noise;
use crate::track::lifecycle::Track;

/// How many frames back a track's last matched box is kept for filling, beyond the latency:
/// enough for the coasting of a lost track (`coast_frames`, 15 by default) and then some.
const REACH: usize = 64;

/// One frame's tracks waiting in the window: each row with whether it was coasted (predicted,
/// no detection matched).
struct Pending {
    index: usize,
    rows: Vec<(TrackRow, bool)>,
}

/// The frames of the last N steps, held back until they are decided.
pub struct LatencyWindow {
    latency: usize,
    max_gap: usize,
    /// The image (width, height): a filled box whose centre falls outside it is not added.
    frame: (f64, f64),
    pending: VecDeque<Pending>,
    /// H(t-1 -> t) of the frames in reach, oldest first, with the index of the first.
    to_prev: VecDeque<Homography>,
    first_index: usize,
    /// Each track's last matched box given out, and its frame.
    last_matched: HashMap<u32, (usize, TrackRow)>,
    /// Each track's matched boxes still held in the window, in frame order (kept as frames
    /// come and go, so finding a track's next box costs no scan of the window).
    ahead: HashMap<u32, VecDeque<(usize, TrackRow)>>,
    /// With box placement (`filtered_boxes`): the filter's noise, and each track's forward
    /// pass over its frames in the window (a fixed-lag smoother: frame u is decided with the
    /// backward pass from the newest detection).
    placement: Option<Noise>,
    smoothers: HashMap<u32, TrackSmoother>,
}

impl LatencyWindow {
    /// A window of `latency` frames that fills gaps of at most `max_gap` frames (the offline
    /// gap filling's `interpolate_gaps`) in `frame` = (width, height) images.
    pub fn new(latency: usize, max_gap: usize, frame: (f64, f64)) -> Self {
        Self {
            latency,
            max_gap,
            frame,
            pending: VecDeque::new(),
            to_prev: VecDeque::new(),
            first_index: 0,
            last_matched: HashMap::new(),
            ahead: HashMap::new(),
            placement: None,
            smoothers: HashMap::new(),
        }
    }

    /// The same window placing boxes with a fixed-lag smoother of this noise (`None`: the
    /// detections' boxes, gaps filled by interpolation).
    pub fn with_placement(mut self, noise: Option<Noise>) -> Self {
        self.placement = noise;
        self
    }

    fn image(&self) -> (f32, f32) {
        (self.frame.0 as f32, self.frame.1 as f32)
    }

    /// Track `id`'s smoother stepped to frame `index` with its detection `b` there: the frames
    /// since its last detection predicted only; a gap longer than `max_gap` (or out of reach)
    /// starts a new one.
    fn observe(&mut self, id: u32, index: usize, b: &BoxLTWH, noise: Noise) {
        let image = Some(self.image());
        let (max_gap, first) = (self.max_gap, self.first_index);
        let b = b.to_ltrb();
        let continued = self
            .smoothers
            .get(&id)
            .map(|s| s.last_frame())
            .filter(|&last| last < index && index - last - 1 <= max_gap && last + 1 >= first);
        match continued {
            Some(last) => {
                let hs: Vec<Homography> = (last + 1..=index)
                    .map(|k| self.to_prev[k - first])
                    .collect();
                let s = self.smoothers.get_mut(&id).expect("continued");
                for (k, h) in hs.iter().enumerate() {
                    let here = k + 1 == hs.len();
                    s.step(h, here.then_some(&b), image);
                }
            }
            None => {
                self.smoothers
                    .insert(id, TrackSmoother::new(index, &b, noise));
            }
        }
    }

    /// Track `id`'s smoothed box in frame `u`, where its smoother reaches (clipped).
    fn smoothed(&self, id: u32, u: usize) -> Option<crate::geometry::Ltrb> {
        let s = self.smoothers.get(&id)?;
        let b = s.smoothed_at(u)?;
        Some(clipped(&b, self.image()))
    }

    /// The frames held back.
    pub fn latency(&self) -> usize {
        self.latency
    }

    /// Adds frame `index` (0-based, one after the other) with `to_prev` = H(index-1 -> index)
    /// and its tracks; returns the frame that leaves the window, decided (none in the first N
    /// steps).
    pub fn push(
        &mut self,
        index: usize,
        to_prev: Homography,
        tracks: &[Track],
    ) -> Option<Vec<TrackRow>> {
        if self.to_prev.is_empty() {
            self.first_index = index;
        }
        self.to_prev.push_back(to_prev);
        let rows: Vec<(TrackRow, bool)> = tracks
            .iter()
            .map(|t| (t.row(index), t.detection.is_none()))
            .collect();
        for (r, coasted) in &rows {
            if !coasted {
                self.ahead.entry(r.id).or_default().push_back((index, *r));
                if let Some(noise) = self.placement {
                    self.observe(r.id, index, &r.bbox, noise);
                }
            }
        }
        self.pending.push_back(Pending { index, rows });
        if self.pending.len() > self.latency {
            self.pending.pop_front().map(|p| self.decide(p))
        } else {
            None
        }
    }

    /// The frames still held back, decided with what is known (the end of the stream).
    pub fn finish(&mut self) -> Vec<Vec<TrackRow>> {
        let mut out = Vec::new();
        while let Some(p) = self.pending.pop_front() {
            out.push(self.decide(p));
        }
        out
    }

    /// H(a -> b), a <= b, both in reach.
    fn between(&self, a: usize, b: usize) -> Homography {
        Homography::composed((a + 1..=b).map(|k| &self.to_prev[k - self.first_index]))
    }

    /// The next matched row of track `id` in the window after the frame being decided.
    fn next_matched(&self, id: u32) -> Option<(usize, TrackRow)> {
        self.ahead.get(&id).and_then(|q| q.front()).copied()
    }

    /// Track `id`'s box in frame `u` from its matched boxes before (frame e) and after (s):
    /// both carried into frame u and blended linearly; `None` when there is no box after in
    /// the window, no box before in reach, or the blend leaves the image or has no area.
    fn fill(&self, id: u32, u: usize) -> Option<TrackRow> {
        let &(e, a) = self.last_matched.get(&id)?;
        let (s, b) = self.next_matched(id)?;
        if s - e - 1 > self.max_gap {
            return None;
        }
        if self.placement.is_some() {
            let q = self.smoothed(id, u)?;
            let (cx, cy) = (0.5 * (q[0] + q[2]) as f64, 0.5 * (q[1] + q[3]) as f64);
            let inside = cx >= 0.0 && cy >= 0.0 && cx < self.frame.0 && cy < self.frame.1;
            let q = q.map(|v| v as f64);
            return inside.then(|| super::gaps::filled_row(&q, u, &a, &b));
        }
        let pa = project_ltwh(&self.between(e, u), &a.bbox)?;
        let pb = project_ltwh(&self.between(u, s).inverse()?, &b.bbox)?;
        let w = (u - e) as f64 / (s - e) as f64;
        let q = super::gaps::blend_in_view(&pa, &pb, w, self.frame)?;
        Some(super::gaps::filled_row(&q, u, &a, &b))
    }

    fn decide(&mut self, p: Pending) -> Vec<TrackRow> {
        let u = p.index;
        // This frame's matched boxes leave the window (each is the front of its track's).
        for (r, coasted) in &p.rows {
            if !coasted {
                if let Some(q) = self.ahead.get_mut(&r.id) {
                    q.pop_front();
                    if q.is_empty() {
                        self.ahead.remove(&r.id);
                    }
                }
            }
        }
        let mut out = Vec::with_capacity(p.rows.len());
        let mut present = std::collections::HashSet::new();
        for (r, coasted) in &p.rows {
            present.insert(r.id);
            out.push(if *coasted {
                self.fill(r.id, u).unwrap_or(*r)
            } else {
                match self.smoothed(r.id, u) {
                    Some(b) => TrackRow {
                        bbox: BoxLTWH::from_ltrb(&b),
                        ..*r
                    },
                    None => *r,
                }
            });
        }
        // Tracks missing from this frame altogether but found again within the window.
        let mut missing: Vec<u32> = self
            .last_matched
            .iter()
            .filter(|(id, (e, _))| *e < u && !present.contains(id))
            .map(|(id, _)| *id)
            .collect();
        missing.sort_unstable();
        for id in missing {
            if let Some(r) = self.fill(id, u) {
                out.push(r);
            }
        }
        for (r, coasted) in &p.rows {
            if !coasted {
                self.last_matched.insert(r.id, (u, *r));
            }
        }
        // The smoothers need nothing before the next frame to decide; one whose track cannot
        // be continued (its gap would be too long) is dropped.
        let max_gap = self.max_gap;
        self.smoothers.retain(|_, s| {
            s.forget_before(u + 1);
            s.last_frame() + max_gap + 1 >= u
        });
        // Forget what is out of reach: boxes and homographies older than the latency + REACH.
        let oldest = u.saturating_sub(self.latency + REACH);
        self.last_matched.retain(|_, (e, _)| *e >= oldest);
        while self.first_index < oldest && !self.to_prev.is_empty() {
            self.to_prev.pop_front();
            self.first_index += 1;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detection::Detection;
    use crate::geometry::BoxLTWH;

    /// Track 7 walking 5 px a frame, matched in frames 0-5 and 8-11, absent in 6 and 7.
    fn tracks_at(t: usize) -> Vec<Track> {
        if (6..=7).contains(&t) || t > 11 {
            return Vec::new();
        }
        let x = 100.0 + 5.0 * t as f32;
        let det = Detection {
            frame: t as u32 + 1,
            bbox: BoxLTWH {
                left: x as f64,
                top: 50.0,
                width: 20.0,
                height: 30.0,
            },
            score: 0.9,
            class: 1,
        };
        let mut tr = Track::tentative(&det, [x, 50.0, x + 20.0, 80.0], t);
        tr.id = 7;
        tr.detection = Some(0);
        vec![tr]
    }

    fn run(latency: usize) -> Vec<TrackRow> {
        let mut w = LatencyWindow::new(latency, 30, (640.0, 480.0));
        let mut out = Vec::new();
        for t in 0..12 {
            out.extend(
                w.push(t, Homography::identity(), &tracks_at(t))
                    .into_iter()
                    .flatten(),
            );
        }
        out.extend(w.finish().into_iter().flatten());
        out
    }

    #[test]
    fn a_gap_shorter_than_the_latency_is_filled_and_none_is_filled_live() {
        let live = run(0);
        assert_eq!(live.len(), 10);
        assert!(live.iter().all(|r| r.frame != 7 && r.frame != 8));
        let late = run(3);
        assert_eq!(late.len(), 12, "frames 7 and 8 (1-based) filled");
        for r in &late {
            let want = 100.0 + 5.0 * (r.frame as f64 - 1.0);
            assert!((r.bbox.left - want).abs() < 1e-4, "{r:?}");
        }
        // Latency 1: frame 7 (0-based 6) is given out before the track is seen again.
        let short = run(1);
        assert!(short.iter().all(|r| r.frame != 7) && short.iter().any(|r| r.frame == 8));
    }
}
