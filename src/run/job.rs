//! One job, "track this sequence into this results file", as every front end runs it (the
//! `homview track` command and Python's `track_sequence`): the detections located and read by
//! one rule, tracked offline or live, the results written atomically, and what it cost.

use std::path::{Path, PathBuf};

use super::profile::SequenceProfile;
use super::{track_detections, track_online, TrackSummary};
use crate::detection::TrackRow;
use crate::gpu::Compute;
use crate::io::detections::{read_any, DetFormat, FrameSpace};
use crate::io::{Replace, Sequence};
use crate::track::TrackOptions;

/// Where the detections of `seq` are and in which format: `det` (`--det`, Python's `det=`),
/// else the sequence's own `det/det.txt`; `single` when one sequence is tracked. A folder given for one sequence is read as YOLO labels only when it holds
/// label files (`N.txt` or `<stem>_N.txt`).
pub fn locate_detections(
    seq: &Sequence,
    det: Option<&Path>,
    format: DetFormat,
    single: bool,
) -> Result<(PathBuf, DetFormat), String> {
    let Some(det) = det else {
        // A sequence's own det/det.txt is MOTChallenge's file: its columns, never sniffed.
        let format = if format == DetFormat::Auto {
            DetFormat::Mot
        } else {
            format
        };
        return match (&seq.det_path, &seq.video) {
            (Some(p), _) => Ok((p.clone(), format)),
            (None, Some(_)) => Err(
                "a video brings no detections: give them with --det FILE (MOTChallenge, \
                 VisDrone or UAVDT columns, COCO JSON, or a folder of YOLO labels)"
                    .into(),
            ),
            (None, None) => {
                Err("no det/det.txt in this sequence folder: give detections with --det (det= in Python)".into())
            }
        };
    };
    if !det.exists() {
        return Err(format!("--det {}: not found", det.display()));
    }
    // Anything but a folder is read as a file (a FIFO or device is then refused by the reader).
    if !det.is_dir() {
        return if single {
            Ok((det.to_path_buf(), format))
        } else {
            Err(format!(
                "--det {} is one file, but several sequences are tracked: give a folder of \
                 <seq>.txt files",
                det.display()
            ))
        };
    }
    let name = &seq.name;
    let candidates = [
        det.join(format!("{name}.txt")),
        det.join(format!("{name}.json")),
        det.join(name),
    ];
    if let Some(p) = candidates.into_iter().find(|p| p.exists()) {
        return Ok((p, format));
    }
    if single && (format == DetFormat::Yolo || holds_yolo_labels(det)) {
        return Ok((det.to_path_buf(), format));
    }
    Err(format!(
        "--det {}: no {name}.txt, {name}.json or {name}/ for this sequence, nor YOLO labels \
         (N.txt or {name}_N.txt)",
        det.display()
    ))
}

/// Whether `dir` holds YOLO label files: `000001.txt` (labels named after image frames) or
/// `<stem>_1.txt` (ultralytics' labels of video `<stem>.mp4`, also when the sequence has another
/// name). Another sequence's `<seq>.txt` is not one.
pub fn holds_yolo_labels(dir: &Path) -> bool {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return false;
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    rd.flatten().any(|e| {
        let p = e.path();
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        p.extension().and_then(|e| e.to_str()) == Some("txt")
            && (digits(stem) || stem.rsplit_once('_').is_some_and(|(_, n)| digits(n)))
    })
}

/// One sequence to track into one results file.
pub struct TrackJob<'a> {
    /// The sequence.
    pub seq: &'a Sequence,
    /// Its detections and their format (see [`locate_detections`]).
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
    let (read, chosen, why) = read_any(path, *format, space, job.classes)?;
    let mut notes = Vec::new();
    if let Some(why) = why {
        notes.push(format!(
            "{}: detections read as {} ({why})",
            path.display(),
            chosen.name()
        ));
    }
    if let Some(note) = seq.video.as_ref().and_then(|(_, info)| info.timing_note()) {
        notes.push(format!("{}: {note}", seq.dir.display()));
    }
    let input_notes = read.report(path);
    let (rows, summary) = if job.online {
        track_online(compute, seq, read.rows, input_notes, &opts, progress)?
    } else {
        track_detections(compute, seq, read.rows, input_notes, &opts, progress)?
    };
    crate::io::write_mot_results_as(&job.out, &rows, job.replace)?;
    let profile = SequenceProfile::new(&summary, compute);
    Ok(JobResult {
        rows,
        summary,
        format: chosen,
        notes,
        profile,
    })
}
