//! UAVDT: `frame,id,left,top,width,height,out_of_view,occlusion,category`, category 1 car,
//! 2 truck, 3 bus; occlusion 1 none, 2 medium, 3 large. Mapped to VisDrone classes.

use std::path::Path;

use super::error::read_text;
use super::mot::{annotation_id, box_fields, frame_field, int_field, GtBox, Rows};
use super::{split_lines, IoError};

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
        let num = |i: usize, name: &'static str| int_field(&parts, i, name, path, line);
        let frame = frame_field(&parts, path, line, None)?;
        let id = annotation_id(&parts, path, line)?;
        let bbox = box_fields(&parts, path, line)?;
        let occlusion = num(7, "occlusion")?;
        let category = num(8, "category")?;
        out.rows.push(GtBox {
            frame,
            id,
            bbox,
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
