//! MOTChallenge sequence folders: `seqinfo.ini`, `img1/`, `det/det.txt`, `gt/gt.txt`, and the
//! MOTChallenge results format.

use std::path::{Path, PathBuf};

use super::error::read_text;
use crate::detection::{Detection, TrackRow};
use crate::geometry::BoxLTWH;
use super::{field, split_lines, IoError, ParseError};

/// One ground-truth line: `frame,id,left,top,width,height,flag,class,visibility`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GtBox {
    /// 1-based frame number.
    pub frame: u32,
    /// Ground-truth identity.
    pub id: u32,
    /// The box, pixels.
    pub bbox: BoxLTWH,
    /// 0 = ignore (MOTChallenge "consider" flag); VisDrone's score column.
    pub flag: i32,
    /// Class (VisDrone numbering; -1 when the file gives none).
    pub class: i32,
    /// Visible fraction of the object.
    pub visibility: f32,
}

/// Rows read from a file, sorted by frame (stably, so out-of-order files are accepted), and the
/// lines that were dropped with the reason.
#[derive(Clone, Debug)]
pub struct Rows<T> {
    /// The rows, sorted by frame.
    pub rows: Vec<T>,
    /// (line, reason) of every line that was dropped.
    pub dropped: Vec<(usize, String)>,
    /// (line, what was changed) of every line that was kept after a correction (a score
    /// clamped into [0, 1]).
    pub warnings: Vec<(usize, String)>,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            rows: Vec::new(),
            dropped: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

impl<T> Rows<T> {
    /// One line summing up the dropped and corrected lines of `file` (none when there are
    /// none): their count and the first few line numbers with the reason.
    pub fn report(&self, file: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for (what, list) in [("dropped", &self.dropped), ("corrected", &self.warnings)] {
            if list.is_empty() {
                continue;
            }
            let first: Vec<String> = list
                .iter()
                .take(5)
                .map(|(l, why)| format!("line {l}: {why}"))
                .collect();
            let more = if list.len() > 5 {
                format!(", and {} more", list.len() - 5)
            } else {
                String::new()
            };
            out.push(format!(
                "{}: {} lines {what} ({}{more})",
                file.display(),
                list.len(),
                first.join("; ")
            ));
        }
        out
    }
}

pub(crate) fn int_field(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &Path,
    line: usize,
) -> Result<i64, ParseError> {
    let v: f64 = field(parts, i, name, file, line)?;
    if !v.is_finite() || v.fract() != 0.0 {
        return Err(ParseError {
            file: file.to_path_buf(),
            line,
            field: name,
            message: format!("expected an integer, got {v}"),
        });
    }
    Ok(v as i64)
}

/// The identity column of annotation formats that mark ignored regions with id -1 (VisDrone,
/// UAVDT): -1 or an integer that fits 32 bits; -1 reads as 0.
pub(crate) fn annotation_id(parts: &[&str], file: &Path, line: usize) -> Result<u32, ParseError> {
    let id = int_field(parts, 1, "id", file, line)?;
    if id == -1 {
        return Ok(0);
    }
    u32::try_from(id).map_err(|_| ParseError {
        file: file.to_path_buf(),
        line,
        field: "id",
        message: format!("ids must be -1 or integers from 0 to {}, got {id}", u32::MAX),
    })
}

/// An identity column: a non-negative integer that fits 32 bits.
fn id_field(parts: &[&str], file: &Path, line: usize, what: &str) -> Result<u32, ParseError> {
    let id = int_field(parts, 1, "id", file, line)?;
    u32::try_from(id).map_err(|_| ParseError {
        file: file.to_path_buf(),
        line,
        field: "id",
        message: format!("{what} ids must be integers from 0 to {}, got {id}", u32::MAX),
    })
}

/// A score column in [0, 1]: scores outside are clamped and the line is listed in `warnings`.
fn score_in_unit_range(score: f32, line: usize, warnings: &mut Vec<(usize, String)>) -> f32 {
    if (0.0..=1.0).contains(&score) {
        return score;
    }
    warnings.push((line, format!("score {score} outside [0, 1], clamped")));
    score.clamp(0.0, 1.0)
}

pub(crate) fn frame_field(
    parts: &[&str],
    file: &Path,
    line: usize,
    seq_len: Option<u32>,
) -> Result<u32, ParseError> {
    let f = int_field(parts, 0, "frame", file, line)?;
    let err = |message: String| ParseError {
        file: file.to_path_buf(),
        line,
        field: "frame",
        message,
    };
    if f < 1 {
        return Err(err(format!("frame numbers start at 1, got {f}")));
    }
    if f > MAX_FRAME as i64 {
        return Err(err(format!(
            "frame {f} is beyond the largest frame number HomView reads ({MAX_FRAME})"
        )));
    }
    if let Some(n) = seq_len {
        if f > n as i64 {
            return Err(err(format!("frame {f} is past the sequence length {n}")));
        }
    }
    Ok(f as u32)
}

/// Largest frame number accepted in any file (92 hours at 30 fps): memory stays bounded.
pub const MAX_FRAME: u32 = 10_000_000;

/// Largest box coordinate or size accepted (pixels): far beyond any frame, far inside f32.
pub const MAX_BOX_COORD: f64 = 1e6;

/// Reads left, top, width, height from fields 2..6. Negative sizes, non-finite values and
/// coordinates beyond [`MAX_BOX_COORD`] are errors; a zero size is returned as is for the caller
/// to judge.
pub(crate) fn box_fields(parts: &[&str], file: &Path, line: usize) -> Result<BoxLTWH, ParseError> {
    let names = ["left", "top", "width", "height"];
    let mut v = [0f64; 4];
    for (k, name) in names.iter().enumerate() {
        let x: f64 = field(parts, 2 + k, name, file, line)?;
        if !x.is_finite() {
            return Err(ParseError {
                file: file.to_path_buf(),
                line,
                field: name,
                message: format!("not a finite number: {x}"),
            });
        }
        if x.abs() > MAX_BOX_COORD {
            return Err(ParseError {
                file: file.to_path_buf(),
                line,
                field: name,
                message: format!("{x} is absurdly far outside any frame (at most {MAX_BOX_COORD:e} px)"),
            });
        }
        if k >= 2 && x < 0.0 {
            return Err(ParseError {
                file: file.to_path_buf(),
                line,
                field: name,
                message: format!("box {name} must not be negative, got {x}"),
            });
        }
        v[k] = x;
    }
    Ok(BoxLTWH {
        left: v[0],
        top: v[1],
        width: v[2],
        height: v[3],
    })
}

fn opt_field<T: std::str::FromStr>(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &Path,
    line: usize,
    default: T,
) -> Result<T, ParseError> {
    if parts.len() > i && !parts[i].is_empty() {
        field(parts, i, name, file, line)
    } else {
        Ok(default)
    }
}

/// Reads `det/det.txt`. Boxes of zero width or height cannot be tracked and are dropped (listed
/// in [`Rows::dropped`]); negative sizes are errors.
pub fn read_detections(path: &Path, seq_len: Option<u32>) -> Result<Rows<Detection>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let frame = frame_field(&parts, path, line, seq_len)?;
        let bbox = box_fields(&parts, path, line)?;
        let score: f32 = field(&parts, 6, "score", path, line)?;
        if !score.is_finite() {
            return Err(ParseError {
                file: path.to_path_buf(),
                line,
                field: "score",
                message: "not a finite number".into(),
            }
            .into());
        }
        let class = if parts.len() > 7 {
            int_field(&parts, 7, "class", path, line)? as i32
        } else {
            -1
        };
        if bbox.width == 0.0 || bbox.height == 0.0 {
            out.dropped.push((line, "zero-size box".into()));
            continue;
        }
        let score = score_in_unit_range(score, line, &mut out.warnings);
        out.rows.push(Detection {
            frame,
            bbox,
            score,
            class,
        });
    }
    out.rows.sort_by_key(|d| d.frame);
    Ok(out)
}

/// Reads `gt/gt.txt` (MOTChallenge: `frame,id,l,t,w,h,flag,class,visibility`; missing trailing
/// columns default to flag 1, class -1, visibility 1). Every row is kept, zero-size ones too,
/// because evaluation must see what TrackEval sees.
pub fn read_gt(path: &Path, seq_len: Option<u32>) -> Result<Rows<GtBox>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let frame = frame_field(&parts, path, line, seq_len)?;
        let id = id_field(&parts, path, line, "ground-truth")?;
        let bbox = box_fields(&parts, path, line)?;
        let flag = if parts.len() > 6 {
            field::<f64>(&parts, 6, "flag", path, line)? as i32
        } else {
            1
        };
        let class = if parts.len() > 7 {
            field::<f64>(&parts, 7, "class", path, line)? as i32
        } else {
            -1
        };
        let visibility: f32 = opt_field(&parts, 8, "visibility", path, line, 1.0)?;
        out.rows.push(GtBox {
            frame,
            id,
            bbox,
            flag,
            class,
            visibility,
        });
    }
    out.rows.sort_by_key(|g| g.frame);
    Ok(out)
}

/// Reads a MOTChallenge results file (`frame,id,l,t,w,h,score,...`). Rows are kept as they are.
pub fn read_results(path: &Path, seq_len: Option<u32>) -> Result<Rows<TrackRow>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let frame = frame_field(&parts, path, line, seq_len)?;
        let id = id_field(&parts, path, line, "track")?;
        let bbox = box_fields(&parts, path, line)?;
        let score: f32 = opt_field(&parts, 6, "score", path, line, 1.0)?;
        let class = if parts.len() > 7 {
            field::<f64>(&parts, 7, "class", path, line)? as i32
        } else {
            -1
        };
        out.rows.push(TrackRow {
            frame,
            id,
            bbox,
            score,
            class,
        });
    }
    out.rows.sort_by_key(|r| r.frame);
    Ok(out)
}

/// `seqinfo.ini` of a MOTChallenge sequence. Only `seqLength` is required (all TrackEval
/// needs); the frame size, when absent, is read from the first image.
#[derive(Clone, Debug, PartialEq)]
pub struct SeqInfo {
    /// Sequence name.
    pub name: String,
    /// Folder of the frames, relative to the sequence folder.
    pub im_dir: String,
    /// Frames per second, when given.
    pub frame_rate: Option<f32>,
    /// Number of frames.
    pub length: u32,
    /// Frame width in pixels, when given.
    pub width: Option<u32>,
    /// Frame height in pixels, when given.
    pub height: Option<u32>,
    /// Extension of the frame files, with the dot.
    pub im_ext: String,
}

impl SeqInfo {
    /// Reads `seqinfo.ini`; errors name the file, line and key.
    pub fn read(path: &Path) -> Result<Self, IoError> {
        let text = read_text(path)?;
        let mut kv = std::collections::HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('[') || l.starts_with(';') || l.starts_with('#') {
                continue;
            }
            let Some((k, v)) = l.split_once('=') else {
                return Err(ParseError {
                    file: path.to_path_buf(),
                    line: i + 1,
                    field: "key=value",
                    message: format!("expected key=value, got {l:?}"),
                }
                .into());
            };
            kv.insert(k.trim().to_string(), (i + 1, v.trim().to_string()));
        }
        let bad = |k: &'static str, line: usize, message: String| -> IoError {
            ParseError {
                file: path.to_path_buf(),
                line,
                field: k,
                message,
            }
            .into()
        };
        // A positive whole number (no fraction, no exponent trickery beyond u32).
        let count = |k: &'static str| -> Result<Option<u32>, IoError> {
            let Some((line, v)) = kv.get(k) else {
                return Ok(None);
            };
            match v.parse::<u32>() {
                Ok(n) if n > 0 => Ok(Some(n)),
                _ => Err(bad(
                    k,
                    *line,
                    format!("expected a whole number from 1 to {}, got {v:?}", u32::MAX),
                )),
            }
        };
        let length = count("seqLength")?
            .ok_or_else(|| IoError::invalid(path, "missing key `seqLength` in [Sequence]"))?;
        let frame_rate = match kv.get("frameRate") {
            None => None,
            Some((line, v)) => Some(
                v.parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| {
                        bad("frameRate", *line, format!("expected a positive number, got {v:?}"))
                    })?,
            ),
        };
        let name = match kv.get("name") {
            Some((_, v)) => v.clone(),
            None => path
                .parent()
                .and_then(|p| p.file_name())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sequence".into()),
        };
        Ok(Self {
            name,
            im_dir: kv
                .get("imDir")
                .map(|v| v.1.clone())
                .unwrap_or_else(|| "img1".into()),
            frame_rate,
            length,
            width: count("imWidth")?,
            height: count("imHeight")?,
            im_ext: kv
                .get("imExt")
                .map(|v| v.1.clone())
                .unwrap_or_else(|| ".jpg".into()),
        })
    }

    /// The `seqinfo.ini` text.
    pub fn to_ini(&self) -> String {
        let mut s = format!("[Sequence]\nname={}\nimDir={}\n", self.name, self.im_dir);
        if let Some(r) = self.frame_rate {
            s.push_str(&format!("frameRate={r}\n"));
        }
        s.push_str(&format!("seqLength={}\n", self.length));
        if let Some(w) = self.width {
            s.push_str(&format!("imWidth={w}\n"));
        }
        if let Some(h) = self.height {
            s.push_str(&format!("imHeight={h}\n"));
        }
        s.push_str(&format!("imExt={}\n", self.im_ext));
        s
    }
}

/// A sequence on disk: its frames in order and where its annotations are.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Sequence name (from `seqinfo.ini`, else the folder name).
    pub name: String,
    /// The sequence folder.
    pub dir: PathBuf,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub frame_rate: f32,
    /// The frame files, in order.
    pub frames: Vec<PathBuf>,
    /// `det/det.txt`, when present.
    pub det_path: Option<PathBuf>,
    /// `gt/gt.txt`, when present.
    pub gt_path: Option<PathBuf>,
    /// The video file and what ffprobe said of it, when the sequence is a video (then `frames`
    /// is empty).
    pub video: Option<(PathBuf, super::video::VideoInfo)>,
}

impl Sequence {
    /// Opens a MOTChallenge folder (with `seqinfo.ini`), or a plain folder of numbered images
    /// (VisDrone-MOT `sequences/<seq>/`, UAVDT `img000001.jpg`), whose size is read from the
    /// first image.
    pub fn open(dir: &Path) -> Result<Self, IoError> {
        if super::video::is_video(dir) {
            return Self::open_video(dir);
        }
        let ini = dir.join("seqinfo.ini");
        let det = dir.join("det").join("det.txt");
        let gt = dir.join("gt").join("gt.txt");
        let (name, frames, size, frame_rate) = if ini.exists() {
            let info = SeqInfo::read(&ini)?;
            let img_dir = dir.join(&info.im_dir);
            // The frames are the numbered images there: seqLength must match what is present
            // (a huge seqLength is an error, not an allocation).
            let frames = numbered_images(&img_dir, Some(&info.im_ext))?;
            if frames.len() != info.length as usize {
                return Err(IoError::invalid(
                    &ini,
                    format!(
                        "seqLength={} but {} holds {} frames {}",
                        info.length,
                        img_dir.display(),
                        frames.len(),
                        match frames.len() {
                            0 => "(none)".to_string(),
                            n => format!("(1 to {n})"),
                        }
                    ),
                ));
            }
            let size = info.width.zip(info.height);
            (info.name, frames, size, info.frame_rate)
        } else {
            let img_dir = if dir.join("img1").is_dir() {
                dir.join("img1")
            } else {
                dir.to_path_buf()
            };
            let frames = numbered_images(&img_dir, None)?;
            let name = dir
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sequence".into());
            (name, frames, None, None)
        };
        let first = frames.first().ok_or_else(|| {
            IoError::invalid(dir, "no frames: expected seqinfo.ini and img1/, or numbered .jpg/.png images")
        })?;
        let (width, height) = match size {
            Some(s) => s,
            None => image::image_dimensions(first).map_err(|e| IoError::Image {
                path: first.clone(),
                message: e.to_string(),
            })?,
        };
        Ok(Self {
            name,
            dir: dir.to_path_buf(),
            width,
            height,
            frame_rate: frame_rate.unwrap_or(30.0),
            frames,
            det_path: det.exists().then_some(det),
            gt_path: gt.exists().then_some(gt),
            video: None,
        })
    }

    /// A video file as a sequence (named by the file's stem; detections come with `--det`).
    pub fn open_video(path: &Path) -> Result<Self, IoError> {
        let info = super::video::probe(path)?;
        Ok(Self {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "video".into()),
            dir: path.to_path_buf(),
            width: info.width,
            height: info.height,
            frame_rate: info.fps,
            frames: Vec::new(),
            det_path: None,
            gt_path: None,
            video: Some((path.to_path_buf(), info)),
        })
    }

    /// Decodes the sequence's frames in order on a background thread, `depth` ahead.
    pub fn prefetch(&self, depth: usize) -> super::FramePrefetcher {
        match &self.video {
            Some((path, info)) => super::FramePrefetcher::video(path.clone(), *info, depth),
            None => super::FramePrefetcher::new(
                self.frames.clone(),
                Some((self.width, self.height)),
                depth,
            ),
        }
    }
    /// Number of frames.
    pub fn len(&self) -> usize {
        match &self.video {
            Some((_, info)) => info.frames,
            None => self.frames.len(),
        }
    }

    /// True without frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The numbered image files of a folder (`.jpg`, `.jpeg`, `.png`, or only `ext` when given),
/// frame k being the file whose name holds the number k: the numbers must run 1, 2, 3, ...
/// without a gap or a duplicate (`5.jpg` beside `000005.jpg` is an error, not a renumbering).
fn numbered_images(dir: &Path, ext: Option<&str>) -> Result<Vec<PathBuf>, IoError> {
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::file(dir, e))?;
    let wanted = ext.map(|e| e.trim_start_matches('.').to_lowercase());
    let mut v: Vec<(u64, PathBuf)> = Vec::new();
    for entry in rd {
        let p = entry.map_err(|e| IoError::file(dir, e))?.path();
        let e = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_lowercase();
        let ok = match &wanted {
            Some(w) => &e == w,
            None => matches!(e.as_str(), "jpg" | "jpeg" | "png"),
        };
        if !ok {
            continue;
        }
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let digits: String = stem.chars().filter(|c| c.is_ascii_digit()).collect();
        if let Ok(n) = digits.parse::<u64>() {
            v.push((n, p));
        }
    }
    v.sort();
    for (k, (n, p)) in v.iter().enumerate() {
        let expected = k as u64 + 1;
        if *n == expected {
            continue;
        }
        let message = if k > 0 && v[k - 1].0 == *n {
            format!(
                "frame {n} twice: {} and {}",
                v[k - 1].1.display(),
                p.display()
            )
        } else if k == 0 {
            format!(
                "frames must be numbered from 1, the first is {n} ({})",
                p.display()
            )
        } else {
            format!("frame {expected} is missing (the next is {})", p.display())
        };
        return Err(IoError::invalid(dir, message));
    }
    Ok(v.into_iter().map(|(_, p)| p).collect())
}

/// The text of `homography.txt`: line t is `t,h00,...,h22` for `homographies[t-1]` (H(t-1 -> t)),
/// each entry in exponent notation with `digits` digits after the point.
pub fn homography_txt(homographies: &[crate::geometry::Homography], digits: usize) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for (i, h) in homographies.iter().enumerate() {
        write!(s, "{}", i + 1).expect("write to a String");
        for v in h.to_row_major() {
            write!(s, ",{v:.digits$e}").expect("write to a String");
        }
        s.push('\n');
    }
    s
}

/// Reads `homography.txt` (`frame,h00,...,h22`, one line per frame, frame 1 first): entry t-1 maps
/// frame t-1 to frame t.
pub fn read_homography_txt(path: &Path) -> Result<Vec<crate::geometry::Homography>, IoError> {
    let text = read_text(path)?;
    let mut out = Vec::new();
    for (line, parts) in split_lines(&text) {
        let frame = int_field(&parts, 0, "frame", path, line)?;
        if frame != out.len() as i64 + 1 {
            return Err(ParseError {
                file: path.to_path_buf(),
                line,
                field: "frame",
                message: format!("expected frame {}, got {frame}", out.len() + 1),
            }
            .into());
        }
        let mut v = [0f64; 9];
        for (k, x) in v.iter_mut().enumerate() {
            *x = field(&parts, k + 1, "h", path, line)?;
            if !x.is_finite() {
                return Err(ParseError {
                    file: path.to_path_buf(),
                    line,
                    field: "h",
                    message: "not a finite number".into(),
                }
                .into());
            }
        }
        out.push(crate::geometry::Homography::from_row_major(&v));
    }
    Ok(out)
}
