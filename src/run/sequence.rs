//! Tracking a whole sequence folder offline (what `homview track` runs): its detections,
//! frames decoded on a prefetch thread, the pipeline with look-ahead FHE, then gap filling.

use std::time::Instant;

use crate::detection::{Detection, TrackRow};
use crate::fhe::FrameDiag;
use crate::geometry::Homography;
use crate::gpu::Compute;
use crate::io::{IoError, Sequence};
use crate::track::pipeline::TrackOptions;

/// What a tracking run cost.
#[derive(Clone, Debug, Default)]
pub struct TrackSummary {
    /// Frames tracked.
    pub frames: usize,
    /// Wall-clock seconds, decoding included.
    pub seconds: f64,
    /// Frames whose homography is a stand-in (neither the image nor the boxes gave one).
    pub fallbacks: usize,
    /// Frames whose camera motion came from the boxes (`track.box_motion`: the image's was a
    /// stand-in, or there are no frames).
    pub from_boxes: usize,
    /// Milliseconds per frame waiting for decoded frames.
    pub ms_decode: f64,
    /// With the camera stage on its own thread: milliseconds per frame association waited
    /// for the camera (the camera is the slower stage) and the camera waited for association
    /// (association is); `None` when the stages took turns.
    pub ms_stage_wait: Option<(f64, f64)>,
    /// Milliseconds per frame on homographies (HE + FHE).
    pub ms_homography: f64,
    /// Milliseconds per frame on the HMF matrix.
    pub ms_hmf: f64,
    /// Milliseconds per frame on assignment.
    pub ms_assign: f64,
    /// Milliseconds per frame on appearance descriptors (VCIL).
    pub ms_appearance: f64,
    /// Milliseconds per frame on the camera motion from the boxes (`track.box_motion`).
    pub ms_boxes: f64,
    /// Identities given out.
    pub tracks: u32,
    /// Tracks joined to an earlier one across a gap (offline tracklet linking, `[link]`).
    pub links: usize,
    /// Offline: whole tracks left out for too few matches (`track.min_track_hits`, or
    /// `min_track_hits_weak` for a detector measured to make duplicates).
    pub tracks_left_out: usize,
    /// Offline: frames whose camera motion from the boxes was refit and smoothed before the
    /// boxes were placed (`track.camera_path`).
    pub camera_path: super::camera_path::CameraPathChanges,
    /// What was dropped or corrected in the input (zero-size boxes, clamped scores), one line
    /// per file.
    pub input_notes: Vec<String>,
    /// The detector's share of duplicate boxes when they were left out (`track.duplicates`).
    pub duplicates_left_out: Option<f64>,
    /// The detector's share of distinct boxes with a shifted copy beside them, when births
    /// beside matched boxes were held back (`track.birth_overlap_weak`).
    pub shifted_copies_held_back: Option<f64>,
    /// The birth threshold when the calibration to the detector raised it (`track.birth`).
    pub births_raised_to: Option<f32>,
    /// The lost age coasting stopped at when the lost tracks found again showed its box
    /// missing beyond it (`track.coast_evidence`); `None` when it was not cut.
    pub coasting_cut_to: Option<usize>,
    /// Offline: the longest gap filled when the interpolation, tried on detections left out
    /// of their tracks, missed beyond it (`track.coast_evidence`); `None` when not cut.
    pub gaps_cut_to: Option<usize>,
    /// H(t-1 -> t) of every frame as the tracker used it (for rendering trails and mosaics).
    pub homographies: Vec<Homography>,
    /// Where each of [`Self::homographies`] came from (`None` without homographies,
    /// `--no-hmf`): the camera stage's own source, or [`crate::fhe::Source::Boxes`] where the
    /// boxes' motion replaced it.
    pub sources: Vec<Option<crate::fhe::Source>>,
    /// How well the key homographies explained the background around the detections.
    pub footprint: crate::fhe::FootprintSummary,
}

impl TrackSummary {
    /// Adds one frame's stage times (milliseconds, summed until the run ends and they become means per frame) and where
    /// its homography came from: every frame loop keeps its accounts here.
    pub fn add_frame(
        &mut self,
        times: &crate::track::pipeline::FrameTimes,
        diag: Option<&FrameDiag>,
    ) {
        if diag.is_some_and(|d| d.source.is_fallback()) {
            self.fallbacks += 1;
        }
        if diag.is_some_and(|d| d.source.is_boxes()) {
            self.from_boxes += 1;
        }
        if let Some(f) = diag.and_then(|d| d.footprint.as_ref()) {
            self.footprint.add(f);
        }
        self.ms_homography += times.homography;
        self.ms_appearance += times.appearance;
        self.ms_boxes += times.boxes;
        self.ms_hmf += times.hmf;
        self.ms_assign += times.assign;
    }

    /// The summed stage times (and `ms_decode`, the milliseconds spent waiting for decoded
    /// frames in all, and the stages' waits for each other) as means per frame over
    /// `self.frames`.
    fn per_frame(&mut self, ms_decode: f64, waits: Option<super::overlap::StageWaits>) {
        let nf = self.frames.max(1) as f64;
        self.ms_decode = ms_decode / nf;
        self.ms_stage_wait =
            waits.map(|w| (w.association_for_camera / nf, w.camera_for_association / nf));
        self.ms_homography /= nf;
        self.ms_hmf /= nf;
        self.ms_assign /= nf;
        self.ms_appearance /= nf;
        self.ms_boxes /= nf;
    }

    /// Frames per second, end to end.
    pub fn fps(&self) -> f64 {
        self.frames as f64 / self.seconds.max(1e-9)
    }
}

/// Tracks one sequence folder with its own `det/det.txt` detections (MOTChallenge columns);
/// see [`track_detections`] for detections from anywhere else.
pub fn track_sequence(
    compute: &Compute,
    seq: &Sequence,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
    let det_path = seq.det_path.as_ref().ok_or_else(|| {
        IoError::invalid(
            &seq.dir,
            "no det/det.txt: HomView tracks given detections (--det)",
        )
    })?;
    let read = crate::io::read_detections(det_path, Some(seq.len() as u32))?;
    let notes = read.report(det_path);
    track_detections(compute, seq, read.rows, notes, opts, progress)
}

/// The detections of each frame (0-based); a frame number outside the sequence is an error.
fn by_frame(seq: &Sequence, detections: Vec<Detection>) -> crate::Result<Vec<Vec<Detection>>> {
    let n = seq.len();
    let mut dets: Vec<Vec<Detection>> = vec![Vec::new(); n];
    for d in detections {
        let slot = (d.frame as usize)
            .checked_sub(1)
            .filter(|&i| i < n)
            .ok_or_else(|| {
                crate::Error::Input(format!(
                    "{}: a detection in frame {}, the sequence has frames 1 to {n}",
                    seq.name, d.frame
                ))
            })?;
        dets[slot].push(d);
    }
    Ok(dets)
}

/// Tracks one sequence with the given detections (every frame number within the sequence):
/// frames decoded on a prefetch thread, offline FHE, HMF association, gap filling. Returns
/// MOTChallenge result rows sorted by frame and identity; `input_notes` go into the summary.
/// `progress` is called with (frames done, frames in all).
pub fn track_detections(
    compute: &Compute,
    seq: &Sequence,
    detections: Vec<Detection>,
    input_notes: Vec<String>,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
    let (w, h) = (seq.width as usize, seq.height as usize);
    let opts = &frameless_aware(opts, seq);
    let run = super::driver::Run::offline(compute, opts, w, h, seq.len());
    track_file(run, seq, detections, input_notes, opts, progress)
}

/// Tracks one sequence online (online FHE, no look-ahead; each frame decided `opts.latency`
/// frames late) — exactly the rows a ground station calling [`super::Tracker::step`] frame by
/// frame gets, with the camera stage of the next frame overlapping association as on a live
/// stream.
pub fn track_online(
    compute: &Compute,
    seq: &Sequence,
    detections: Vec<Detection>,
    input_notes: Vec<String>,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
    let (w, h) = (seq.width as usize, seq.height as usize);
    let opts = &frameless_aware(opts, seq);
    let run = super::driver::Run::online_file(compute, opts, w, h, seq.len());
    track_file(run, seq, detections, input_notes, opts, progress)
}

/// `opts`, told when the sequence has no frames ([`TrackOptions::frameless`]).
fn frameless_aware(opts: &TrackOptions, seq: &Sequence) -> TrackOptions {
    let mut o = opts.clone();
    o.frameless |= seq.is_frameless();
    o
}

/// One file through `run` (offline or online; see [`super::overlap::drive`]): decoding on a
/// prefetch thread, with homographies the camera stage on its own thread while this one
/// associates.
fn track_file(
    mut run: super::driver::Run<'_>,
    seq: &Sequence,
    detections: Vec<Detection>,
    input_notes: Vec<String>,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
    let start = Instant::now();
    let n = seq.len();
    let dets = by_frame(seq, detections)?;
    // Offline the whole file is known: the detector is measured before the first frame.
    if !run.is_online() {
        run.pipeline_mut()
            .measure_detector(dets.iter().map(Vec::as_slice));
    }
    // Frames are decoded only when something looks at them.
    let mut frames = run.pipeline().needs_frames().then(|| seq.prefetch(8));
    let mut dets = dets.into_iter().enumerate();
    let mut next = || {
        let (i, detections) = dets.next()?;
        let rgba = match &mut frames {
            Some(frames) => match next_frame(seq, frames, i) {
                Ok(frame) => frame.rgba.into_packed(),
                Err(e) => return Some(Err(e)),
            },
            None => Vec::new(),
        };
        Some(Ok(super::overlap::CameraFrame {
            skipped: 0,
            rgba,
            detections,
            meta: (),
        }))
    };
    let mut done = |run: &mut super::driver::Run<'_>, (), associated: crate::Result<()>| {
        associated?;
        progress(run.frames_done(), n);
        Ok(true)
    };
    let overlapped = run.pipeline().has_camera();
    let waits = super::overlap::drive(&mut run, &mut next, &mut done)?;
    let duplicates = run.pipeline().duplicates_left_out();
    let births = run.pipeline().births_raised_to();
    let coasting = run.pipeline().coasting_cut_to();
    let shifted = run.pipeline().shifted_copies_held_back();
    let (rows, mut summary) = run.finish(opts)?;
    summary.duplicates_left_out = duplicates;
    summary.shifted_copies_held_back = shifted;
    summary.births_raised_to = births;
    summary.coasting_cut_to = coasting;
    progress(n, n);
    summary.input_notes = input_notes;
    summary.seconds = start.elapsed().as_secs_f64();
    summary.per_frame(waits.camera_for_input, overlapped.then_some(waits));
    Ok((rows, summary))
}

/// The next decoded frame (index `i`, for the message) or why there is none.
fn next_frame(
    seq: &Sequence,
    frames: &mut crate::io::FramePrefetcher,
    i: usize,
) -> crate::Result<crate::io::LoadedFrame> {
    Ok(frames.next().ok_or_else(|| {
        IoError::invalid(&seq.dir, format!("frame {}: the decoder stopped", i + 1))
    })??)
}
