//! The one input rule for detections from files: where they are (`--det`, Python's `det=`,
//! a sequence's own `det/det.txt`, a folder of `<name>.txt`), how they are read (every format,
//! named or sniffed), which classes are kept, and what the reader dropped or corrected (said to
//! the user). The file paths (`homview track`, Python's `track_sequence`) and live streams read
//! through it, and external embeddings are found the same way. Detections given in memory
//! (`Tracker::step`, Python's `update`, streamed lines) follow one rule too,
//! [`crate::Detection::problem`].

use std::path::{Path, PathBuf};

use crate::appearance::embeddings::Embeddings;
use crate::detection::Detection;
use crate::io::detections::{read_any, DetFormat, FrameSpace};
use crate::io::Sequence;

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
    locate_named(&seq.name, det, format, single)
}

/// The detections of the sequence or stream `name` in `det` (`--det`): a file when one is
/// tracked (`single`), else `<name>.txt`, `<name>.json` or `<name>/` in the folder (or, for
/// one, the folder itself when it holds YOLO labels).
pub fn locate_named(
    name: &str,
    det: &Path,
    format: DetFormat,
    single: bool,
) -> Result<(PathBuf, DetFormat), String> {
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

/// Detections read by the rule.
pub struct ReadDetections {
    /// The detections kept (those of the classes asked for).
    pub rows: Vec<Detection>,
    /// The format they were read as.
    pub format: DetFormat,
    /// Why that format was chosen, when it was sniffed: a line for the user.
    pub chosen: Option<String>,
    /// What the reader dropped or corrected, one line per kind (file and line numbers in it).
    pub notes: Vec<String>,
}

/// Reads the detections at `path` in `format` (`Auto` sniffs it) for frames of `space`,
/// keeping only `classes` when given.
pub fn read_detections(
    path: &Path,
    format: DetFormat,
    space: FrameSpace,
    classes: Option<&[i32]>,
) -> crate::Result<ReadDetections> {
    let (read, format, why) = read_any(path, format, space, classes)?;
    let chosen = why.map(|why| {
        format!(
            "{}: detections read as {} ({why})",
            path.display(),
            format.name()
        )
    });
    let mut notes = read.report(path);
    notes.extend(outside_note(path, &read.rows, space));
    Ok(ReadDetections {
        rows: read.rows,
        format,
        chosen,
        notes,
    })
}

/// A line for the user when detections lie wholly outside the `space.width` x `space.height`
/// frame (a wrong `--size`, width and height swapped, or boxes of another resolution): they
/// are tracked as given, but the user should know.
fn outside_note(path: &Path, rows: &[Detection], space: FrameSpace) -> Option<String> {
    if space.width == 0 || space.height == 0 {
        return None; // the frame size is not known yet (a live stream before its first frame)
    }
    let (w, h) = (space.width as f64, space.height as f64);
    let outside: Vec<u32> = rows
        .iter()
        .filter(|d| {
            let b = &d.bbox;
            b.left >= w || b.top >= h || b.left + b.width <= 0.0 || b.top + b.height <= 0.0
        })
        .map(|d| d.frame)
        .collect();
    // The first few frames that have such detections, each once.
    let mut frames = outside.clone();
    frames.sort_unstable();
    frames.dedup();
    let first: Vec<String> = frames.iter().take(3).map(|f| f.to_string()).collect();
    (!outside.is_empty()).then(|| {
        format!(
            "{}: {} of {} detections lie wholly outside the {}x{} frame (frames {}{}): is the \
             frame size right? They are tracked as given",
            path.display(),
            outside.len(),
            rows.len(),
            space.width,
            space.height,
            first.join(", "),
            if frames.len() > 3 { ", ..." } else { "" }
        )
    })
}

/// Whether reading `format` at `path` needs the frame size first (YOLO's coordinates are
/// normalised to the image): a live stream reads those once its first frame came.
pub fn needs_frame_size(path: &Path, format: DetFormat) -> crate::Result<bool> {
    let format = match format {
        DetFormat::Auto => crate::io::detections::sniff(path)?.0,
        f => f,
    };
    Ok(format == DetFormat::Yolo)
}

/// The external embeddings of the sequence or stream `name`: `spec` itself, or `<name>.txt`
/// in it when it is a folder.
pub fn read_embeddings(spec: &Path, name: &str) -> crate::Result<Embeddings> {
    let file = if spec.is_dir() {
        spec.join(format!("{name}.txt"))
    } else {
        spec.to_path_buf()
    };
    Ok(Embeddings::read(&file)?)
}
