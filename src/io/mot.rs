//! MOTChallenge sequence folders: `seqinfo.ini`, `img1/`, `det/det.txt`, `gt/gt.txt`, and the
//! MOTChallenge results format.

use std::path::Path;

use super::error::read_text;
use super::{field, split_lines, IoError, ParseError};
use crate::detection::{Detection, TrackRow};
use crate::geometry::BoxLTWH;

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

/// `v` as a 32-bit class id, or an error naming the field: NaN, infinities and values such as
/// 4294967297 are never wrapped to another class.
fn fits_i32(v: f64, name: &'static str, file: &Path, line: usize) -> Result<i32, ParseError> {
    if v.is_finite() && (i32::MIN as f64..=i32::MAX as f64).contains(&v) {
        return Ok(v as i32);
    }
    Err(ParseError {
        file: file.to_path_buf(),
        line,
        field: name,
        message: format!(
            "expected a finite number from {} to {}, got {v}",
            i32::MIN,
            i32::MAX
        ),
    })
}

/// A class (or flag) column of detections: an integer that fits HomView's 32-bit class ids.
pub(crate) fn class_field(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &Path,
    line: usize,
) -> Result<i32, ParseError> {
    fits_i32(
        int_field(parts, i, name, file, line)? as f64,
        name,
        file,
        line,
    )
}

/// A flag or class column of ground truth and results: finite and within 32 bits, truncated to
/// an integer. MOT15 files hold world coordinates (4.4852) where later files hold the class,
/// which TrackEval reads the same way.
fn truncated_int_field(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &Path,
    line: usize,
) -> Result<i32, ParseError> {
    let v: f64 = field(parts, i, name, file, line)?;
    fits_i32(v.trunc(), name, file, line)
}

/// A number column that must be finite (a score, a visibility).
fn finite_field(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &Path,
    line: usize,
    default: f32,
) -> Result<f32, ParseError> {
    let v: f32 = opt_field(parts, i, name, file, line, default)?;
    if !v.is_finite() {
        return Err(ParseError {
            file: file.to_path_buf(),
            line,
            field: name,
            message: format!("expected a finite number, got {v}"),
        });
    }
    Ok(v)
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
        message: format!(
            "ids must be -1 or integers from 0 to {}, got {id}",
            u32::MAX
        ),
    })
}

/// An identity column: a non-negative integer that fits 32 bits.
fn id_field(parts: &[&str], file: &Path, line: usize, what: &str) -> Result<u32, ParseError> {
    let id = int_field(parts, 1, "id", file, line)?;
    u32::try_from(id).map_err(|_| ParseError {
        file: file.to_path_buf(),
        line,
        field: "id",
        message: format!(
            "{what} ids must be integers from 0 to {}, got {id}",
            u32::MAX
        ),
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
pub const MAX_BOX_COORD: f64 = crate::detection::MAX_COORDINATE;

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
                message: format!(
                    "{x:e} is absurdly far outside any frame (at most {MAX_BOX_COORD:e} px)"
                ),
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
            class_field(&parts, 7, "class", path, line)?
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
            truncated_int_field(&parts, 6, "flag", path, line)?
        } else {
            1
        };
        let class = if parts.len() > 7 {
            truncated_int_field(&parts, 7, "class", path, line)?
        } else {
            -1
        };
        let visibility = finite_field(&parts, 8, "visibility", path, line, 1.0)?;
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
        let score = finite_field(&parts, 6, "score", path, line, 1.0)?;
        let class = if parts.len() > 7 {
            truncated_int_field(&parts, 7, "class", path, line)?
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
