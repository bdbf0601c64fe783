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
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            rows: Vec::new(),
            dropped: Vec::new(),
        }
    }
}

fn int_field(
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

fn frame_field(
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
    if let Some(n) = seq_len {
        if f > n as i64 {
            return Err(err(format!("frame {f} is past the sequence length {n}")));
        }
    }
    Ok(f as u32)
}

/// Reads left, top, width, height from fields 2..6. Negative sizes and non-finite values are
/// errors; a zero size is returned as is for the caller to judge.
fn box_fields(parts: &[&str], file: &Path, line: usize) -> Result<BoxLTWH, ParseError> {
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
        let id = int_field(&parts, 1, "id", path, line)?;
        if id < 0 {
            return Err(ParseError {
                file: path.to_path_buf(),
                line,
                field: "id",
                message: format!("ground-truth ids must not be negative, got {id}"),
            }
            .into());
        }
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
            id: id as u32,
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
        let id = int_field(&parts, 1, "id", path, line)?;
        if id < 0 {
            return Err(ParseError {
                file: path.to_path_buf(),
                line,
                field: "id",
                message: format!("track ids must not be negative, got {id}"),
            }
            .into());
        }
        let bbox = box_fields(&parts, path, line)?;
        let score: f32 = opt_field(&parts, 6, "score", path, line, 1.0)?;
        let class = if parts.len() > 7 {
            field::<f64>(&parts, 7, "class", path, line)? as i32
        } else {
            -1
        };
        out.rows.push(TrackRow {
            frame,
            id: id as u32,
            bbox,
            score,
            class,
        });
    }
    out.rows.sort_by_key(|r| r.frame);
    Ok(out)
}

/// `seqinfo.ini` of a MOTChallenge sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SeqInfo {
    /// Sequence name.
    pub name: String,
    /// Folder of the frames, relative to the sequence folder.
    pub im_dir: String,
    /// Frames per second.
    pub frame_rate: f32,
    /// Number of frames.
    pub length: u32,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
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
        let get = |k: &'static str| -> Result<&(usize, String), IoError> {
            kv.get(k)
                .ok_or_else(|| IoError::invalid(path, format!("missing key `{k}` in [Sequence]")))
        };
        let num = |k: &'static str| -> Result<f64, IoError> {
            let (line, v) = get(k)?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| {
                    ParseError {
                        file: path.to_path_buf(),
                        line: *line,
                        field: k,
                        message: format!("expected a positive number, got {v:?}"),
                    }
                    .into()
                })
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
            frame_rate: num("frameRate")? as f32,
            length: num("seqLength")? as u32,
            width: num("imWidth")? as u32,
            height: num("imHeight")? as u32,
            im_ext: kv
                .get("imExt")
                .map(|v| v.1.clone())
                .unwrap_or_else(|| ".jpg".into()),
        })
    }

    /// The `seqinfo.ini` text.
    pub fn to_ini(&self) -> String {
        format!(
            "[Sequence]\nname={}\nimDir={}\nframeRate={}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt={}\n",
            self.name, self.im_dir, self.frame_rate, self.length, self.width, self.height, self.im_ext
        )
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
}

impl Sequence {
    /// Opens a MOTChallenge folder (with `seqinfo.ini`), or a plain folder of numbered images
    /// (VisDrone-MOT `sequences/<seq>/`, UAVDT `img000001.jpg`), whose size is read from the
    /// first image.
    pub fn open(dir: &Path) -> Result<Self, IoError> {
        let ini = dir.join("seqinfo.ini");
        if ini.exists() {
            let info = SeqInfo::read(&ini)?;
            let frames = (1..=info.length)
                .map(|k| {
                    dir.join(&info.im_dir)
                        .join(format!("{k:06}{}", info.im_ext))
                })
                .collect();
            let det = dir.join("det").join("det.txt");
            let gt = dir.join("gt").join("gt.txt");
            return Ok(Self {
                name: info.name,
                dir: dir.to_path_buf(),
                width: info.width,
                height: info.height,
                frame_rate: info.frame_rate,
                frames,
                det_path: det.exists().then_some(det),
                gt_path: gt.exists().then_some(gt),
            });
        }
        let img_dir = if dir.join("img1").is_dir() {
            dir.join("img1")
        } else {
            dir.to_path_buf()
        };
        let frames = list_images(&img_dir)?;
        let first = frames.first().ok_or_else(|| {
            IoError::invalid(dir, "no seqinfo.ini and no .jpg/.png frames in the folder")
        })?;
        let (width, height) = image::image_dimensions(first).map_err(|e| IoError::Image {
            path: first.clone(),
            message: e.to_string(),
        })?;
        let det = dir.join("det").join("det.txt");
        Ok(Self {
            name: dir
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sequence".into()),
            dir: dir.to_path_buf(),
            width,
            height,
            frame_rate: 30.0,
            frames,
            det_path: det.exists().then_some(det),
            gt_path: None,
        })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True without frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// Image files of a folder, sorted by the number in their name.
fn list_images(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::file(dir, e))?;
    let mut v: Vec<(u64, PathBuf)> = Vec::new();
    for entry in rd {
        let p = entry.map_err(|e| IoError::file(dir, e))?.path();
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_lowercase();
        if !matches!(ext.as_str(), "jpg" | "jpeg" | "png") {
            continue;
        }
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let digits: String = stem.chars().filter(|c| c.is_ascii_digit()).collect();
        if let Ok(n) = digits.parse::<u64>() {
            v.push((n, p));
        }
    }
    v.sort();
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
