//! What a run does with each frame the pipeline gives out, chosen once per run: the output
//! policy — each frame's rows given out as tracked, held in a latency window and decided late,
//! or kept whole for the smoother over whole tracks — and the run's accounts (stage times,
//! fallbacks, the homographies). The offline file path and the live [`super::Tracker`] (and
//! through it the online file path, live streams and Python) hand their frames to one
//! [`Outputs`]; what differs between them is only which policy they chose.

use super::latency::LatencyWindow;
use super::sequence::TrackSummary;
use crate::detection::TrackRow;
use crate::fhe::{FrameDiag, Source};
use crate::geometry::Homography;
use crate::track::kalman::Noise;
use crate::track::pipeline::FrameTimes;
use crate::track::{Track, TrackOptions};

/// How a run's frames become results rows.
enum Policy {
    /// Each frame's rows given out as tracked (the boxes as reported).
    AsTracked,
    /// Held in a window and decided late (gaps filled, the fixed-lag smoother).
    Late(Box<LatencyWindow>),
    /// Every frame's rows with whether each was a detection, for the smoother over whole
    /// tracks after linking (offline, with box placement).
    Whole,
}

/// A run's output policy and accounts (see the module).
pub struct Outputs {
    policy: Policy,
    /// Keep every frame's rows and homographies (a file path) or only what the last frame
    /// gave out (a live tracker, which runs for days).
    keep: bool,
    rows: Vec<TrackRow>,
    /// With [`Policy::Whole`]: whether each row of `rows` was a detection.
    detected: Vec<bool>,
    /// H(t-1 -> t) of every frame (when `keep`).
    to_prev: Vec<Homography>,
    /// Where each frame's H(t-1 -> t) came from (when `keep`; `None` without homographies).
    sources: Vec<Option<Source>>,
    summary: TrackSummary,
}

impl Outputs {
    fn with(policy: Policy, keep: bool) -> Self {
        Self {
            policy,
            keep,
            rows: Vec::new(),
            detected: Vec::new(),
            to_prev: Vec::new(),
            sources: Vec::new(),
            summary: TrackSummary::default(),
        }
    }

    /// The offline policy for `frames` frames of `size` (width, height): with box placement
    /// every row kept for the smoother; else each frame decided once the `interpolate_gaps`
    /// frames after it are known (a coasted or missing box of a track found again within them
    /// becomes the interpolation, as `--latency` online); with no gap filling, as tracked.
    pub fn offline(opts: &TrackOptions, frames: usize, size: (usize, usize)) -> Self {
        let fill = opts.tracker.interpolate_gaps;
        let policy = if opts.tracker.smoother_noise().is_some() {
            Policy::Whole
        } else if fill > 0 {
            let size = (size.0 as f64, size.1 as f64);
            Policy::Late(Box::new(LatencyWindow::new(fill, fill, size)))
        } else {
            Policy::AsTracked
        };
        let mut o = Self::with(policy, true);
        o.to_prev = vec![Homography::identity(); frames];
        o.summary.frames = frames;
        o
    }

    /// The online policy: each frame given out `latency` frames late (0: as tracked), gaps of
    /// at most `max_gap` frames filled within the window, boxes placed by the fixed-lag
    /// smoother of noise `placement` (`None`: the detections' boxes).
    pub fn online(
        latency: usize,
        max_gap: usize,
        placement: Option<Noise>,
        size: (usize, usize),
    ) -> Self {
        let policy = if latency > 0 {
            let size = (size.0 as f64, size.1 as f64);
            Policy::Late(Box::new(
                LatencyWindow::new(latency, max_gap, size).with_placement(placement),
            ))
        } else {
            Policy::AsTracked
        };
        Self::with(policy, false)
    }

    /// The same policy keeping every frame's rows and homographies, for a file of `frames`
    /// frames tracked online (see [`Self::finish_kept`]).
    pub fn keeping(mut self, frames: usize) -> Self {
        self.keep = true;
        self.to_prev = vec![Homography::identity(); frames];
        self.summary.frames = frames;
        self
    }

    /// Whether the rows given out are the tracks' reported boxes ([`Track::reported`]); else
    /// they are placed here (over whole tracks or a window) from the tracks' detected boxes.
    pub fn reads_reported(&self) -> bool {
        matches!(self.policy, Policy::AsTracked)
    }

    /// Whether frames are held back (a late decision needs every frame).
    pub fn holds_frames(&self) -> bool {
        matches!(self.policy, Policy::Late(_))
    }

    /// Frame `index` as tracked: its homography to the previous frame, what it cost, where the
    /// homography came from, and its tracks.
    pub fn take(
        &mut self,
        index: usize,
        to_prev: Homography,
        times: &FrameTimes,
        diag: Option<&FrameDiag>,
        tracks: &[Track],
    ) {
        self.summary.add_frame(times, diag);
        if self.keep {
            if self.to_prev.len() <= index {
                self.to_prev.resize(index + 1, Homography::identity());
            }
            if self.sources.len() < self.to_prev.len() {
                self.sources.resize(self.to_prev.len(), None);
            }
            self.to_prev[index] = to_prev;
            self.sources[index] = diag.map(|d| d.source);
        } else {
            self.rows.clear();
        }
        match &mut self.policy {
            Policy::AsTracked => self
                .rows
                .extend(tracks.iter().map(|t| t.reported_row(index))),
            Policy::Late(w) => self
                .rows
                .extend(w.push(index, to_prev, tracks).into_iter().flatten()),
            Policy::Whole => {
                self.rows.extend(tracks.iter().map(|t| t.row(index)));
                self.detected
                    .extend(tracks.iter().map(|t| t.detection.is_some()));
            }
        }
    }

    /// The accounts so far: stage times summed over the frames taken, fallbacks, footprint.
    pub fn summary(&self) -> &TrackSummary {
        &self.summary
    }

    /// The rows the last frame gave out (a live tracker's; empty while a window fills).
    pub fn last(&self) -> &[TrackRow] {
        &self.rows
    }

    /// The frames still held back, decided with what is known (the end of the stream).
    pub fn flush(&mut self) -> Vec<Vec<TrackRow>> {
        match &mut self.policy {
            Policy::Late(w) => w.finish(),
            _ => Vec::new(),
        }
    }

    /// The end of an online run over a file ([`Self::keeping`]): the frames still held back
    /// decided with what is known, rows sorted by (frame, id), and the summary with its stage
    /// times still summed (the caller divides) and the homographies.
    pub fn finish_kept(mut self) -> (Vec<TrackRow>, TrackSummary) {
        let held = self.flush();
        let mut rows = std::mem::take(&mut self.rows);
        rows.extend(held.into_iter().flatten());
        rows.sort_by_key(|r| (r.frame, r.id));
        self.summary.tracks = rows.iter().map(|r| r.id).max().unwrap_or(0);
        self.summary.homographies = self.to_prev;
        self.summary.sources = self.sources;
        (rows, self.summary)
    }

    /// The end of an offline run: the frames held back, then the camera path made right
    /// (`track.camera_path`; every frame's when `image_worse`, the image's record against the
    /// boxes, or where the image's motion failed on many frames), tracklet linking, whole
    /// tracks with too few matches left out (`min_track_hits`, or `min_track_hits_weak` where
    /// the detector was measured to make duplicates, `weak_detector`), then the gaps (the
    /// smoother over whole tracks, or the interpolation); rows sorted by (frame, id), and the
    /// summary with its stage times still summed (the caller divides) and the homographies.
    pub fn finish_offline(
        mut self,
        opts: &TrackOptions,
        size: (usize, usize),
        image_worse: bool,
        weak_detector: bool,
    ) -> (Vec<TrackRow>, TrackSummary) {
        let held = self.flush();
        let mut rows = std::mem::take(&mut self.rows);
        rows.extend(held.into_iter().flatten());
        self.summary.tracks = rows.iter().map(|r| r.id).max().unwrap_or(0);
        // The boxes' camera path made right with the whole tracks, before anything below
        // carries boxes through it.
        let t = &opts.tracker;
        if matches!(self.policy, Policy::Whole) && t.hmf && t.box_motion && t.camera_path {
            let (w, h) = size;
            self.summary.camera_path = super::camera_path::place_camera(
                &rows,
                &self.detected,
                &mut self.to_prev,
                &self.sources,
                (w as f64, h as f64),
                image_worse || super::camera_path::image_often_failed(&self.sources),
            );
        }
        // Tracks joined across gaps first, so that their gaps are filled below as any other.
        // (Linking renames rows in place: `detected` still lines up.)
        let (linked, links) = super::link::link_tracklets(rows, &self.to_prev, &opts.link);
        rows = linked;
        self.summary.links = links;
        // Whole tracks (after linking) with too little evidence go (their rows and `detected`
        // together).
        // (A detector measured to make duplicates, `weak_detector`, has its own bar.)
        let min_hits = match opts.tracker.min_track_hits {
            0 if weak_detector => opts.tracker.min_track_hits_weak,
            n => n,
        };
        // ... and, for such a detector, tracks whose detections never scored a confident box.
        let min_score = if weak_detector {
            opts.tracker.confirm_score_weak
        } else {
            0.0
        };
        if (min_hits > 0 || min_score > 0.0) && self.detected.len() == rows.len() {
            // Per track: its matches and its best detection's score.
            let mut evidence: std::collections::HashMap<u32, (usize, f32)> = Default::default();
            for (r, &d) in rows.iter().zip(&self.detected) {
                let e = evidence.entry(r.id).or_default();
                if d {
                    e.0 += 1;
                    e.1 = e.1.max(r.score);
                }
            }
            let real = |&(hits, best): &(usize, f32)| hits >= min_hits && best >= min_score;
            let keep: Vec<bool> = rows.iter().map(|r| real(&evidence[&r.id])).collect();
            self.summary.tracks_left_out = evidence.values().filter(|e| !real(e)).count();
            let mut k = keep.iter();
            rows.retain(|_| *k.next().unwrap_or(&true));
            let mut k = keep.iter();
            self.detected.retain(|_| *k.next().unwrap_or(&true));
        }
        let mut fill = opts.tracker.interpolate_gaps;
        // Gaps filled only as long as the interpolation is measured to hit in this sequence.
        if fill > 0 && opts.tracker.coast_evidence && self.detected.len() == rows.len() {
            let (horizon, _) =
                super::fill_evidence::fill_horizon(&rows, &self.detected, &self.to_prev, fill);
            if horizon < fill {
                self.summary.gaps_cut_to = Some(horizon);
                fill = horizon;
            }
        }
        let (w, h) = size;
        if let (Policy::Whole, Some(noise)) = (&self.policy, opts.tracker.smoother_noise()) {
            let image = (w as f32, h as f32);
            rows = super::smooth::smooth_rows(
                rows,
                &self.detected,
                &self.to_prev,
                fill,
                opts.tracker.earned_gaps,
                image,
                noise,
            );
        } else if fill > 0 {
            rows = super::gaps::interpolate_gaps(
                rows,
                &self.to_prev,
                fill,
                opts.tracker.earned_gaps,
                w as f64,
                h as f64,
            );
        }
        rows.sort_by_key(|r| (r.frame, r.id));
        self.summary.homographies = self.to_prev;
        self.summary.sources = self.sources;
        (rows, self.summary)
    }
}
