//! Detections from any detector: MOTChallenge `det.txt`, VisDrone and UAVDT annotation
//! layouts, YOLO (ultralytics' `save_txt`: one `.txt` per frame, `class cx cy w h [conf]`
//! normalised to the image) and COCO-style JSON (`image_id` or `file_name`, `bbox`, `score`,
//! `category_id`). `Auto` sniffs the format and says what it chose.

use std::path::{Path, PathBuf};

use super::error::read_text;
use super::mot::{box_fields, class_field, frame_field, int_field, Rows, MAX_BOX_COORD};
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

/// Guesses the format of `path`: a folder is YOLO, `.json` is COCO; text files by their columns.
/// MOTChallenge is the default, because its columns are what `det.txt` files hold; another
/// format is chosen only when the values prove it (a MOTChallenge score or visibility cannot be
/// what they are). Returns the format and why it was chosen, in words.
pub fn sniff(path: &Path) -> Result<(DetFormat, String), IoError> {
    if path.is_dir() {
        return Ok((
            DetFormat::Yolo,
            "a folder of per-frame YOLO label files".into(),
        ));
    }
    if path.extension().and_then(|e| e.to_str()) == Some("json") {
        return Ok((DetFormat::Coco, "a .json file".into()));
    }
    let text = read_text(path)?;
    // Every line is looked at, lazily: a detections file can hold millions of lines.
    let rows = || split_lines(&text).map(|(_, p)| p);
    let Some(first) = rows().next() else {
        return Ok((DetFormat::Mot, "empty file".into()));
    };
    let int = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.fract() == 0.0);
    let columns = first.len();
    let same_width = rows().all(|r| r.len() == columns);
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if columns == 9 && same_width {
        // UAVDT: out-of-view 1-3, occlusion 1-4, category 1-3, all whole numbers. MOTChallenge's
        // 9-column det.txt: score, class, visibility in [0, 1]. A category of 2 or 3 in the last
        // column is no visibility.
        let code = |s: &str, max: f64| int(s).is_some_and(|x| (1.0..=max).contains(&x));
        let all_uavdt = rows().all(|r| code(r[6], 3.0) && code(r[7], 4.0) && code(r[8], 3.0));
        let proof = rows().any(|r| int(r[8]).is_some_and(|c| c >= 2.0));
        if all_uavdt && (proof || name.contains("_gt")) {
            return Ok((
                DetFormat::Uavdt,
                "9 columns whose last three are UAVDT's out-of-view, occlusion and category \
                 codes on every line (a category above 1 is no MOTChallenge visibility)"
                    .into(),
            ));
        }
        return Ok((
            DetFormat::Mot,
            format!(
                "9 columns read as MOTChallenge frame,id,left,top,width,height,score,class,visibility \
                 (column 7 is {:?}; UAVDT would need its integer codes on every line)",
                first[6]
            ),
        ));
    }
    if columns == 10 && same_width {
        // VisDrone: category 0-11 and truncation / occlusion levels 0-2 on every line;
        // MOTChallenge's 10 columns end in -1,-1,-1 (or 3D coordinates).
        let level = |s: &str| int(s).is_some_and(|v| (0.0..=2.0).contains(&v));
        let visdrone = rows().all(|r| {
            level(r[8]) && level(r[9]) && int(r[7]).is_some_and(|c| (0.0..=11.0).contains(&c))
        });
        if visdrone {
            return Ok((
                DetFormat::Visdrone,
                "10 columns ending in VisDrone's category, truncation and occlusion codes on \
                 every line"
                    .into(),
            ));
        }
    }
    Ok((
        DetFormat::Mot,
        format!("{columns} columns, read as MOTChallenge frame,id,left,top,width,height,score,..."),
    ))
}

/// Reads detections of one sequence in `format` (`Auto` sniffs) and returns them with the
/// format used and, when it was sniffed, why. Only classes in `classes` are kept when it is
/// given.
pub fn read_any(
    path: &Path,
    format: DetFormat,
    space: FrameSpace,
    classes: Option<&[i32]>,
) -> Result<(Rows<Detection>, DetFormat, Option<String>), IoError> {
    let (format, why) = match format {
        DetFormat::Auto => {
            let (f, why) = sniff(path)?;
            (f, Some(why))
        }
        f => (f, None),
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
    Ok((rows, format, why))
}

fn push_checked(out: &mut Rows<Detection>, line: usize, d: Detection) {
    if d.bbox.width == 0.0 || d.bbox.height == 0.0 {
        out.dropped.push((line, "zero-size box".into()));
        return;
    }
    let mut d = d;
    if let Some(note) = d.clamp_score() {
        out.warnings.push((line, note));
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
        let class = class_field(&parts, 7, "category", path, line)?;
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

/// How far outside [0, 1] a YOLO coordinate may be (rounding by the writer).
const YOLO_TOLERANCE: f64 = 0.01;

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
            let class = class_field(&parts, 0, "class", &p, line)?;
            let mut v = [0f64; 4];
            for (k, name) in ["cx", "cy", "w", "h"].iter().enumerate() {
                let x: f64 = field(&parts, 1 + k, name, &p, line)?;
                // Normalised to the image: 0 to 1, with a little room for rounding.
                let lo = if k >= 2 { 0.0 } else { -YOLO_TOLERANCE };
                if !x.is_finite() || x < lo || x > 1.0 + YOLO_TOLERANCE {
                    return Err(bad(
                        &p,
                        line,
                        name,
                        format!(
                            "expected a coordinate normalised to the image (0 to 1), got {x} \
                             (labels in pixels? YOLO labels divide by the image size)"
                        ),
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

/// COCO's `images` table as image id -> frame number (the number in each `file_name`).
fn coco_images(
    path: &Path,
    images: Option<&serde_json::Value>,
) -> Result<Option<std::collections::HashMap<u64, u64>>, IoError> {
    let Some(images) = images else {
        return Ok(None);
    };
    let list = images
        .as_array()
        .ok_or_else(|| IoError::invalid(path, "images must be a list"))?;
    let mut table = std::collections::HashMap::new();
    for (i, im) in list.iter().enumerate() {
        let at = |m: &str| IoError::invalid(path, format!("image {}: {m}", i + 1));
        let id = im
            .get("id")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| at("needs a whole-number id"))?;
        let frame = im
            .get("file_name")
            .and_then(|f| f.as_str())
            .and_then(|f| number_in_name(Path::new(f)))
            .ok_or_else(|| at("file_name must hold the frame number (000001.jpg)"))?;
        if table.insert(id, frame).is_some() {
            return Err(at(&format!("id {id} twice")));
        }
    }
    Ok(Some(table))
}

fn read_coco(path: &Path, space: FrameSpace) -> Result<Rows<Detection>, IoError> {
    let text = read_text(path)?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| IoError::invalid(path, format!("not JSON: {e}")))?;
    // A bare list, or COCO's {images, annotations}: then image_id is looked up in the images
    // table, whose file_name holds the frame number (ids are often not frame numbers).
    let (list, images) = match &value {
        serde_json::Value::Array(a) => (a, None),
        serde_json::Value::Object(o) => match o.get("annotations") {
            Some(serde_json::Value::Array(a)) => (a, coco_images(path, o.get("images"))?),
            _ => return Err(IoError::invalid(path, "expected a list of detections")),
        },
        _ => return Err(IoError::invalid(path, "expected a list of detections")),
    };
    let mut out = Rows::default();
    for (i, d) in list.iter().enumerate() {
        let entry = i + 1;
        let at = |message: String| IoError::invalid(path, format!("detection {entry}: {message}"));
        let frame = match (d.get("image_id"), d.get("file_name"), &images) {
            (Some(id), _, Some(table)) => {
                let id = id
                    .as_u64()
                    .ok_or_else(|| at("image_id must be a whole number".into()))?;
                *table
                    .get(&id)
                    .ok_or_else(|| at(format!("image_id {id} is not in the file's images table")))?
            }
            (Some(id), _, None) => id
                .as_u64()
                .ok_or_else(|| at("image_id must be a whole number".into()))?,
            (None, Some(f), _) => f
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
