//! One job, "track this sequence into this results file", as every front end runs it (the
//! `homview track` command and Python's `track_sequence`): the detections located and read by
//! the one input rule ([`super::input`]), tracked offline or live, the results written
//! atomically, and what it cost.

use std::path::PathBuf;

use super::profile::SequenceProfile;
use super::{track_detections, track_online, TrackSummary};
use crate::detection::TrackRow;
use crate::gpu::Compute;
use crate::io::detections::{DetFormat, FrameSpace};
use crate::io::{Replace, Sequence};
use crate::track::TrackOptions;

/// One sequence to track into one results file.
pub struct TrackJob<'a> {
    /// The sequence.
    pub seq: &'a Sequence,
    /// Its detections and their format (see [`super::input::locate_detections`]).
    pub detections: (PathBuf, DetFormat),
    /// Keep only detections of these classes.
    pub classes: Option<&'a [i32]>,
    /// The results file.
    pub out: PathBuf,
    /// Whether an existing results file may be replaced.
    pub replace: Replace,
    /// The live path (`Tracker::step` frame by frame) instead of offline.
    pub online: bool,
}

/// What a job produced.
pub struct JobResult {
    /// The rows written.
    pub rows: Vec<TrackRow>,
    /// What the run cost.
    pub summary: TrackSummary,
    /// The format the detections were read as.
    pub format: DetFormat,
    /// Lines for the user: why that format was chosen, the video's timing.
    pub notes: Vec<String>,
    /// The profile entry of the sequence (`--profile`).
    pub profile: SequenceProfile,
}

/// Tracks `job.seq` with `opts` (the tracker's frame-rate scaling applied here) and writes
/// the results file; `progress` gets (frames done, frames in all).
pub fn track_to_file(
    compute: &Compute,
    job: &TrackJob<'_>,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::Result<JobResult> {
    // Counters of this sequence alone; the device, its kernels and its pool are shared.
    let compute = &compute.scoped();
    let seq = job.seq;
    let opts = opts.for_frame_rate(seq.frame_rate);
    let space = FrameSpace {
        frames: seq.len() as u32,
        width: seq.width,
        height: seq.height,
    };
    let (path, format) = &job.detections;
    let read = super::input::read_detections(path, *format, space, job.classes)?;
    let mut notes = read.chosen.into_iter().collect::<Vec<_>>();
    if let Some(note) = seq.video.as_ref().and_then(|(_, info)| info.timing_note()) {
        notes.push(format!("{}: {note}", seq.dir.display()));
    }
    let (rows, summary) = if job.online {
        track_online(compute, seq, read.rows, read.notes, &opts, progress)?
    } else {
        track_detections(compute, seq, read.rows, read.notes, &opts, progress)?
    };
    crate::io::write_mot_results_as(&job.out, &rows, job.replace)?;
    let profile = SequenceProfile::new(&summary, compute);
    Ok(JobResult {
        rows,
        summary,
        format: read.format,
        notes,
        profile,
    })
}
