//! Tracking a whole sequence folder offline (what `homview track` runs): its detections,
//! frames decoded on a prefetch thread, the pipeline with look-ahead FHE, then gap filling.

use std::time::Instant;

use crate::detection::{Detection, TrackRow};
use crate::features::pyramid::pack_rgba;
use crate::fhe::FrameDiag;
use crate::geometry::{BoxLTWH, Homography};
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
    /// Frames whose homography is a stand-in.
    pub fallbacks: usize,
    /// Milliseconds per frame waiting for decoded frames.
    pub ms_decode: f64,
    /// Milliseconds per frame on homographies (HE + FHE).
    pub ms_homography: f64,
    /// Milliseconds per frame on the HMF matrix.
    pub ms_hmf: f64,
    /// Milliseconds per frame on assignment.
    pub ms_assign: f64,
    /// Milliseconds per frame on appearance descriptors (VCIL).
    pub ms_appearance: f64,
    /// Identities given out.
    pub tracks: u32,
    /// Tracks joined to an earlier one across a gap (offline tracklet linking, `[link]`).
    pub links: usize,
    /// What was dropped or corrected in the input (zero-size boxes, clamped scores), one line
    /// per file.
    pub input_notes: Vec<String>,
    /// H(t-1 -> t) of every frame as the tracker used it (for rendering trails and mosaics).
    pub homographies: Vec<Homography>,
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
        if let Some(f) = diag.and_then(|d| d.footprint.as_ref()) {
            self.footprint.add(f);
        }
        self.ms_homography += times.homography;
        self.ms_appearance += times.appearance;
        self.ms_hmf += times.hmf;
        self.ms_assign += times.assign;
    }

    /// The summed stage times (and `ms_decode`, the milliseconds spent waiting for decoded
    /// frames in all) as means per frame over `self.frames`.
    fn per_frame(&mut self, ms_decode: f64) {
        let nf = self.frames.max(1) as f64;
        self.ms_decode = ms_decode / nf;
        self.ms_homography /= nf;
        self.ms_hmf /= nf;
        self.ms_assign /= nf;
        self.ms_appearance /= nf;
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
    let start = Instant::now();
    let n = seq.len();
    let dets = by_frame(seq, detections)?;
    let (w, h) = (seq.width as usize, seq.height as usize);
    let mut run = super::driver::Run::offline(compute, opts, w, h, n);
    let mut ms_decode = 0.0;
    match run.take_camera() {
        // Homographies on their own thread, association on this one: the two overlap (and
        // the decoder runs on a third). Same frames, same order: output identical to serial.
        Some(engine) => {
            ms_decode = overlap_camera_and_association(seq, engine, dets, &mut run, progress)?;
        }
        None => {
            // Frames are decoded only when something looks at them.
            let mut frames = run.pipeline().needs_frames().then(|| seq.prefetch(8));
            for (i, d) in dets.into_iter().enumerate() {
                let rgba = match &mut frames {
                    Some(frames) => {
                        let td = Instant::now();
                        let frame = next_frame(seq, frames, i)?;
                        ms_decode += td.elapsed().as_secs_f64() * 1e3;
                        pack_rgba(&frame.rgba)
                    }
                    None => Vec::new(),
                };
                run.push(rgba, d)?;
                progress(run.frames_done(), n);
            }
        }
    }
    let (rows, mut summary) = run.finish_offline(opts)?;
    progress(n, n);
    summary.input_notes = input_notes;
    summary.seconds = start.elapsed().as_secs_f64();
    summary.per_frame(ms_decode);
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

/// Offline tracking with FHE on a thread of its own: it decodes (through the prefetcher) and
/// measures homographies, sending every frame whose homography is known to this thread, which
/// associates it. Returns the milliseconds per frame FHE waited for the decoder.
fn overlap_camera_and_association(
    seq: &Sequence,
    mut engine: crate::fhe::FheEngine<'_>,
    dets: Vec<Vec<Detection>>,
    run: &mut super::driver::Run<'_>,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<f64> {
    let n = dets.len();
    let boxes: Vec<Vec<BoxLTWH>> = dets
        .iter()
        .map(|d| d.iter().map(|d| d.bbox).collect())
        .collect();
    let mut dets: Vec<Option<Vec<Detection>>> = dets.into_iter().map(Some).collect();
    std::thread::scope(|scope| {
        // A few frames of slack: FHE runs ahead by at most one key-frame interval anyway.
        let (tx, rx) = std::sync::mpsc::sync_channel::<crate::fhe::Emitted>(4);
        let camera = scope.spawn(move || -> crate::Result<f64> {
            let mut frames = seq.prefetch(8);
            let mut ms_decode = 0.0;
            for (i, b) in boxes.into_iter().enumerate() {
                let td = Instant::now();
                let frame = next_frame(seq, &mut frames, i)?;
                ms_decode += td.elapsed().as_secs_f64() * 1e3;
                for e in engine.push(i, pack_rgba(&frame.rgba), b)? {
                    if tx.send(e).is_err() {
                        // Association stopped (its error is reported): stop too.
                        return Ok(ms_decode);
                    }
                }
            }
            for e in engine.finish()? {
                if tx.send(e).is_err() {
                    break;
                }
            }
            Ok(ms_decode)
        });
        let mut associated = Ok(());
        for e in rx {
            let index = e.index;
            let step = match dets.get_mut(index).and_then(Option::take) {
                Some(d) => run
                    .associate_emitted(e, d)
                    .map(|()| progress(run.frames_done(), n)),
                None => Err(crate::Error::Input(format!(
                    "frame {} came out of FHE twice",
                    index + 1
                ))),
            };
            if step.is_err() {
                associated = step;
                break;
            }
        }
        let measured = camera
            .join()
            .map_err(|_| crate::Error::Input("the homography thread panicked".into()))?;
        associated?;
        measured
    })
}

/// Tracks one sequence with the live tracker ([`super::Tracker`], online FHE, no look-ahead,
/// no gap filling) — exactly what a ground station calling `Tracker::step` frame by frame gets.
pub fn track_online(
    compute: &Compute,
    seq: &Sequence,
    detections: Vec<Detection>,
    input_notes: Vec<String>,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
    let start = Instant::now();
    let n = seq.len();
    let dets = by_frame(seq, detections)?;
    let mut tracker =
        super::Tracker::with_options(compute, opts, seq.width as usize, seq.height as usize);
    let mut rows = Vec::new();
    let mut homographies = Vec::with_capacity(n);
    let mut frames = seq.prefetch(8);
    let mut ms_decode = 0.0;
    let mut summary = TrackSummary {
        frames: n,
        input_notes,
        ..Default::default()
    };
    for (i, d) in dets.iter().enumerate() {
        let td = Instant::now();
        let frame = next_frame(seq, &mut frames, i)?;
        ms_decode += td.elapsed().as_secs_f64() * 1e3;
        tracker.step(&frame.rgba, d)?;
        rows.extend_from_slice(tracker.delayed());
        homographies.push(tracker.homography());
        summary.add_frame(&tracker.last_times(), tracker.last_diag().as_ref());
        progress(i + 1, n);
    }
    rows.extend(tracker.finish_delayed().into_iter().flatten());
    rows.sort_by_key(|r| (r.frame, r.id));
    summary.seconds = start.elapsed().as_secs_f64();
    summary.per_frame(ms_decode);
    summary.tracks = rows.iter().map(|r| r.id).max().unwrap_or(0);
    summary.homographies = homographies;
    Ok((rows, summary))
}
