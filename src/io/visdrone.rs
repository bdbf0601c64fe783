//! VisDrone-MOT: frames in `sequences/<seq>/0000001.jpg`, annotations in
//! `annotations/<seq>.txt` as `frame,id,left,top,width,height,score,category,truncation,occlusion`.
//! In ground truth `score` is the "considered" flag and category 0 (ignored region) and 11
//! (others) are regions the toolkit ignores.

use std::path::Path;

use super::error::read_text;
use super::mot::{GtBox, Rows};
use crate::geometry::BoxLTWH;
use super::{field, split_lines, IoError, ParseError};

/// Visibility implied by VisDrone's occlusion level (0 none, 1 partial 1-50%, 2 heavy 50-100%).
fn visibility_of_occlusion(level: i64) -> f32 {
    match level {
        0 => 1.0,
        1 => 0.75,
        _ => 0.25,
    }
}

/// Reads a VisDrone-MOT annotation file into ground-truth rows (flag = score column,
/// class = category, visibility from the occlusion level).
pub fn read_annotations(path: &Path) -> Result<Rows<GtBox>, IoError> {
    let text = read_text(path)?;
    let mut out = Rows::default();
    for (line, parts) in split_lines(&text) {
        let num = |i: usize, name: &'static str| -> Result<i64, ParseError> {
            let v: f64 = field(&parts, i, name, path, line)?;
            if v.fract() != 0.0 || !v.is_finite() {
                return Err(ParseError {
                    file: path.to_path_buf(),
                    line,
                    field: name,
                    message: format!("expected an integer, got {v}"),
                });
            }
            Ok(v as i64)
        };
        let frame = num(0, "frame")?;
        if frame < 1 {
            return Err(ParseError {
                file: path.to_path_buf(),
                line,
                field: "frame",
                message: format!("frame numbers start at 1, got {frame}"),
            }
            .into());
        }
        let id = num(1, "id")?;
        let mut b = [0f64; 4];
        for (k, name) in ["left", "top", "width", "height"].iter().enumerate() {
            b[k] = field(&parts, 2 + k, name, path, line)?;
            if k >= 2 && b[k] < 0.0 {
                return Err(ParseError {
                    file: path.to_path_buf(),
                    line,
                    field: name,
                    message: format!("box {name} must not be negative, got {}", b[k]),
                }
                .into());
            }
        }
        let flag = num(6, "score")? as i32;
        let class = num(7, "category")? as i32;
        let occlusion = if parts.len() > 9 {
            num(9, "occlusion")?
        } else {
            0
        };
        out.rows.push(GtBox {
            frame: frame as u32,
            id: id.max(0) as u32,
            bbox: BoxLTWH {
                left: b[0],
                top: b[1],
                width: b[2],
                height: b[3],
            },
            flag,
            class,
            visibility: visibility_of_occlusion(occlusion),
        });
    }
    out.rows.sort_by_key(|g| g.frame);
    Ok(out)
}
