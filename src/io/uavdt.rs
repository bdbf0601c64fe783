//! UAVDT: `frame,id,left,top,width,height,out_of_view,occlusion,category`, category 1 car,
//! 2 truck, 3 bus; occlusion 1 none, 2 medium, 3 large. Mapped to VisDrone classes.

use std::path::Path;

use super::error::read_text;
use super::mot::{GtBox, Rows};
use crate::geometry::BoxLTWH;
use super::{field, split_lines, IoError, ParseError};

/// UAVDT category to the VisDrone class HomView uses (car 4, truck 6, bus 9).
pub fn visdrone_class(uavdt_category: i64) -> i32 {
    match uavdt_category {
        1 => 4,
        2 => 6,
        3 => 9,
        _ => -1,
    }
}

/// Reads UAVDT ground truth (`<seq>_gt_whole.txt`: frame, id, left, top, width, height, out-of-view, occlusion, category) as boxes with VisDrone classes.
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
        let occlusion = num(7, "occlusion")?;
        let category = num(8, "category")?;
        out.rows.push(GtBox {
            frame: frame as u32,
            id: id.max(0) as u32,
            bbox: BoxLTWH {
                left: b[0],
                top: b[1],
                width: b[2],
                height: b[3],
            },
            flag: 1,
            class: visdrone_class(category),
            visibility: match occlusion {
                1 => 1.0,
                2 => 0.5,
                _ => 0.2,
            },
        });
    }
    out.rows.sort_by_key(|g| g.frame);
    Ok(out)
}
