//! VisDrone-MOT: frames in `sequences/<seq>/0000001.jpg`, annotations in
//! `annotations/<seq>.txt` as `frame,id,left,top,width,height,score,category,truncation,occlusion`.
//! In ground truth `score` is the "considered" flag and category 0 (ignored region) and 11
//! (others) are regions the toolkit ignores.

use std::path::Path;

use super::error::read_text;
use super::mot::{annotation_id, box_fields, class_field, frame_field, int_field, GtBox, Rows};
use super::{split_lines, IoError};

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
        let num = |i: usize, name: &'static str| int_field(&parts, i, name, path, line);
        let frame = frame_field(&parts, path, line, None)?;
        let id = annotation_id(&parts, path, line)?;
        let bbox = box_fields(&parts, path, line)?;
        let flag = class_field(&parts, 6, "score", path, line)?;
        let class = class_field(&parts, 7, "category", path, line)?;
        let occlusion = if parts.len() > 9 {
            num(9, "occlusion")?
        } else {
            0
        };
        out.rows.push(GtBox {
            frame,
            id,
            bbox,
            flag,
            class,
            visibility: visibility_of_occlusion(occlusion),
        });
    }
    out.rows.sort_by_key(|g| g.frame);
    Ok(out)
}
