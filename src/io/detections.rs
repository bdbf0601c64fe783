//! Detections from any detector: MOTChallenge `det.txt`, VisDrone and UAVDT annotation
//! layouts, YOLO (ultralytics' `save_txt`: one `.txt` per frame, `class cx cy w h [conf]`
//! normalised to the image) and COCO-style JSON (`image_id` or `file_name`, `bbox`, `score`,
//! `category_id`). `Auto` sniffs the format and says what it chose.

use std::path::{Path, PathBuf};

use super::error::read_text;
use super::mot::{box_fields, frame_field, int_field, Rows, MAX_BOX_COORD};
use super::{field, split_lines, IoError, ParseError};
use crate::detection::Detection;
use crate::geometry::BoxLTWH;

/// The layout of a detections file (or folder, for YOLO).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum DetFormat {
    /// Sniff it from the path and the first lines.
    #[default]
    Auto,
    /// MOTChallenge: `frame,id,left,top,width,height,score[,class,...]`.
    Mot,
    /// VisDrone-MOT: `frame,id,left,top,width,height,score,category,truncation,occlusion`;
    /// categories 0 (ignored region) and 11 (others) are not objects.
    Visdrone,
    /// UAVDT: `frame,id,left,top,width,height,out_of_view,occlusion,category` (score 1,
    /// categories 1 car, 2 truck, 3 bus mapped to VisDrone's 4, 6, 9).
    Uavdt,
    /// A folder of per-frame YOLO `.txt` files, frame number from the file name.
    Yolo,
    /// COCO-style JSON: a list of `{image_id | file_name, bbox: [x, y, w, h], score,
    /// category_id}`.
    Coco,
}

impl DetFormat {
    /// The name as the command line spells it.
    pub fn name(&self) -> &'static str {
        match self {
            DetFormat::Auto => "auto",
            DetFormat::Mot => "mot",
            DetFormat::Visdrone => "visdrone",
            DetFormat::Uavdt => "uavdt",
            DetFormat::Yolo => "yolo",
            DetFormat::Coco => "coco",
        }
    }
}

/// What a reader needs to know of the sequence the detections belong to.
#[derive(Clone, Copy, Debug)]
pub struct FrameSpace {
    /// Number of frames (detections past it are errors).
    pub frames: u32,
    /// Frame width, pixels (YOLO's normalised coordinates).
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
}

/// Guesses the format of `path`: a folder is YOLO, `.json` is COCO; text files by their columns
/// (9 columns: UAVDT; 10 with small integers in the last two: VisDrone; else MOT).
pub fn sniff(path: &Path) -> Result<DetFormat, IoError> {
    if path.is_dir() {
        return Ok(DetFormat::Yolo);
    }
    if path.extension().and_then(|e| e.to_str()) == Some("json") {
        return Ok(DetFormat::Coco);
    }
    let text = read_text(path)?;
    let Some((_, parts)) = split_lines(&text).next() else {
        return Ok(DetFormat::Mot);
    };
    let small = |s: &str| matches!(s.trim(), "0" | "1" | "2");
    Ok(match parts.len() {
        9 => DetFormat::Uavdt,
        10 if small(parts[8]) && small(parts[9]) => DetFormat::Visdrone,
        _ => DetFormat::Mot,
    })
}

/// Reads detections of one sequence in `format` (`Auto` sniffs) and returns them with the
/// format used. Only classes in `classes` are kept when it is given.
pub fn read_any(
    path: &Path,
    format: DetFormat,
    space: FrameSpace,
    classes: Option<&[i32]>,
) -> Result<(Rows<Detection>, DetFormat), IoError> {
    let format = match format {
        DetFormat::Auto => sniff(path)?,
        f => f,
    };
    let mut rows = match format {
        DetFormat::Auto | DetFormat::Mot => super::read_detections(path, Some(space.frames))?,
        DetFormat::Visdrone => read_visdrone(path, space)?,
        DetFormat::Uavdt => read_uavdt(path, space)?,
        DetFormat::Yolo => read_yolo(path, space)?,
        DetFormat::Coco => read_coco(path, space)?,
    };
    if let Some(keep) = classes {
        rows.rows.retain(|d| keep.contains(&d.class));
    }
    Ok((rows, format))
}

fn push_checked(out: &mut Rows<Detection>, line: usize, d: Detection) {
    if d.bbox.width == 0.0 || d.bbox.height == 0.0 {
        out.dropped.push((line, "zero-size box".into()));
        return;
    }
    let mut d = d;
    if !(0.0..=1.0).contains(&d.score) {
        out.warnings
            .push((line, format!("score {} outside [0, 1], clamped", d.score)));
        d.score = d.score.clamp(0.0, 1.0);
    }
    out.rows.push(d);
}

fn read_visdrone(path: &Path, space: FrameSpace) -> Result<Rows<Detection>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let frame = frame_field(&parts, path, line, Some(space.frames))?;
        let bbox = box_fields(&parts, path, line)?;
        let score: f32 = field(&parts, 6, "score", path, line)?;
        let class = int_field(&parts, 7, "category", path, line)? as i32;
        if !score.is_finite() {
            return Err(bad(path, line, "score", "not a finite number".into()).into());
        }
        if class == 0 || class == 11 {
            out.dropped
                .push((line, format!("category {class} is a region, not an object")));
            continue;
        }
        push_checked(
            &mut out,
            line,
            Detection {
                frame,
                bbox,
                score,
                class,
            },
        );
    }
    out.rows.sort_by_key(|d| d.frame);
    Ok(out)
}

fn read_uavdt(path: &Path, space: FrameSpace) -> Result<Rows<Detection>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let frame = frame_field(&parts, path, line, Some(space.frames))?;
        let bbox = box_fields(&parts, path, line)?;
        let category = int_field(&parts, 8, "category", path, line)?;
        let class = super::uavdt::visdrone_class(category);
        push_checked(
            &mut out,
            line,
            Detection {
                frame,
                bbox,
                score: 1.0,
                class,
            },
        );
    }
    out.rows.sort_by_key(|d| d.frame);
    Ok(out)
}

fn bad(path: &Path, line: usize, field: &'static str, message: String) -> ParseError {
    ParseError {
        file: path.to_path_buf(),
        line,
        field,
        message,
    }
}

/// The frame number in a file name: its last run of digits (`000042.txt`, `frame_42.txt`,
/// ultralytics' `clip2_42.txt` for frame 42 of `clip2.mp4`).
fn number_in_name(p: &Path) -> Option<u64> {
    let stem = p.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

fn read_yolo(dir: &Path, space: FrameSpace) -> Result<Rows<Detection>, IoError> {
    let mut files: Vec<(u64, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| IoError::file(dir, e))? {
        let p = e.map_err(|e| IoError::file(dir, e))?.path();
        if p.extension().and_then(|e| e.to_str()) != Some("txt") {
            continue;
        }
        let n = number_in_name(&p).ok_or_else(|| {
            IoError::invalid(
                &p,
                "a YOLO file name must hold its frame number (000001.txt)",
            )
        })?;
        files.push((n, p));
    }
    files.sort();
    if let Some(w) = files.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(IoError::invalid(
            &w[1].1,
            format!("frame {} twice (also {})", w[0].0, w[0].1.display()),
        ));
    }
    let (fw, fh) = (space.width as f64, space.height as f64);
    let mut out = Rows::default();
    for (n, p) in files {
        if n < 1 || n > space.frames as u64 {
            return Err(IoError::invalid(
                &p,
                format!(
                    "frame {n} outside the sequence's frames 1 to {}",
                    space.frames
                ),
            ));
        }
        let text = read_text(&p)?;
        for (line, parts) in split_lines(&text) {
            let class = int_field(&parts, 0, "class", &p, line)? as i32;
            let mut v = [0f64; 4];
            for (k, name) in ["cx", "cy", "w", "h"].iter().enumerate() {
                let x: f64 = field(&parts, 1 + k, name, &p, line)?;
                if !x.is_finite() || x.abs() > MAX_BOX_COORD / 1e3 || (k >= 2 && x < 0.0) {
                    return Err(bad(
                        &p,
                        line,
                        name,
                        format!("expected a normalised coordinate (0 to 1), got {x}"),
                    )
                    .into());
                }
                v[k] = x;
            }
            let score: f32 = if parts.len() > 5 {
                field(&parts, 5, "conf", &p, line)?
            } else {
                1.0
            };
            if !score.is_finite() {
                return Err(bad(&p, line, "conf", "not a finite number".into()).into());
            }
            let (w, h) = (v[2] * fw, v[3] * fh);
            let bbox = BoxLTWH {
                left: v[0] * fw - w / 2.0,
                top: v[1] * fh - h / 2.0,
                width: w,
                height: h,
            };
            push_checked(
                &mut out,
                line,
                Detection {
                    frame: n as u32,
                    bbox,
                    score,
                    class,
                },
            );
        }
    }
    out.rows.sort_by_key(|d| d.frame);
    Ok(out)
}

fn read_coco(path: &Path, space: FrameSpace) -> Result<Rows<Detection>, IoError> {
    let text = read_text(path)?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| IoError::invalid(path, format!("not JSON: {e}")))?;
    // A bare list, or COCO results under "annotations".
    let list = match &value {
        serde_json::Value::Array(a) => a,
        serde_json::Value::Object(o) => match o.get("annotations") {
            Some(serde_json::Value::Array(a)) => a,
            _ => return Err(IoError::invalid(path, "expected a list of detections")),
        },
        _ => return Err(IoError::invalid(path, "expected a list of detections")),
    };
    let mut out = Rows::default();
    for (i, d) in list.iter().enumerate() {
        let entry = i + 1;
        let at = |message: String| IoError::invalid(path, format!("detection {entry}: {message}"));
        let frame = match (d.get("image_id"), d.get("file_name")) {
            (Some(id), _) => id
                .as_u64()
                .ok_or_else(|| at("image_id must be a whole number".into()))?,
            (None, Some(f)) => f
                .as_str()
                .and_then(|s| number_in_name(Path::new(s)))
                .ok_or_else(|| at("file_name must hold the frame number".into()))?,
            _ => return Err(at("needs image_id or file_name".into())),
        };
        if frame < 1 || frame > space.frames as u64 {
            return Err(at(format!("frame {frame} outside 1 to {}", space.frames)));
        }
        let b = d
            .get("bbox")
            .and_then(|b| b.as_array())
            .filter(|b| b.len() == 4)
            .ok_or_else(|| at("bbox must be [x, y, width, height]".into()))?;
        let mut v = [0f64; 4];
        for (k, x) in b.iter().enumerate() {
            let x = x
                .as_f64()
                .filter(|x| x.is_finite() && x.abs() <= MAX_BOX_COORD);
            v[k] = x.ok_or_else(|| at(format!("bbox value {k} is not a number within 1e6")))?;
        }
        if v[2] < 0.0 || v[3] < 0.0 {
            return Err(at("negative box size".into()));
        }
        let score = d.get("score").map_or(Some(1.0), |s| s.as_f64());
        let score = score
            .filter(|s| s.is_finite())
            .ok_or_else(|| at("score must be a number".into()))? as f32;
        let class = d
            .get("category_id")
            .map_or(Some(-1), |c| c.as_i64())
            .ok_or_else(|| at("category_id must be a whole number".into()))?;
        let class = i32::try_from(class).map_err(|_| at("category_id out of range".into()))?;
        push_checked(
            &mut out,
            entry,
            Detection {
                frame: frame as u32,
                bbox: BoxLTWH {
                    left: v[0],
                    top: v[1],
                    width: v[2],
                    height: v[3],
                },
                score,
                class,
            },
        );
    }
    out.rows.sort_by_key(|d| d.frame);
    Ok(out)
}
