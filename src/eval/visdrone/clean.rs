//! Reading and cleaning as the VisDrone-MOT toolkit does before it scores: every row as ten
//! numbers (`dlmread`), boxes in ignored regions dropped on a pixel map (`dropObjects.m`), and
//! ground-truth tracks that change class split into one track per class (`breakGts.m`).

use std::path::Path;

use crate::geometry::BoxLTWH;
use crate::io::IoError;

/// One row as the toolkit reads it: frame, id, left, top, width, height, score, class,
/// truncation, occlusion. Missing trailing columns read as 0, as `dlmread` pads them.
pub type Row = [f64; 10];

/// Column indices of [`Row`].
pub mod col {
    /// Frame number (1-based).
    pub const FRAME: usize = 0;
    /// Identity.
    pub const ID: usize = 1;
    /// Left edge.
    pub const X: usize = 2;
    /// Top edge.
    pub const Y: usize = 3;
    /// Width.
    pub const W: usize = 4;
    /// Height.
    pub const H: usize = 5;
    /// Score (results) or the "considered" flag (ground truth; the toolkit never reads it).
    pub const SCORE: usize = 6;
    /// Object category.
    pub const CLASS: usize = 7;
}

/// The toolkit's ten columns from a box and its other fields.
fn row(frame: u32, id: u32, b: &BoxLTWH, score: f64, class: f64, tail: f64) -> Row {
    let (f, i) = (frame as f64, id as f64);
    [
        f, i, b.left, b.top, b.width, b.height, score, class, tail, tail,
    ]
}

/// A ground-truth box already read (UAVDT, or a library caller's rows) as the toolkit's row
/// (truncation and occlusion 0).
pub fn gt_row(g: &crate::io::GtBox) -> Row {
    row(g.frame, g.id, &g.bbox, g.flag as f64, g.class as f64, 0.0)
}

/// A result row already read as the toolkit's row (the last two columns -1).
pub fn result_row(r: &crate::detection::TrackRow) -> Row {
    row(r.frame, r.id, &r.bbox, r.score as f64, r.class as f64, -1.0)
}

/// Classes the toolkit treats as ignored regions (0) and "others" (11).
pub fn is_region_class(class: f64) -> bool {
    class == 0.0 || class == 11.0
}

/// Reads a VisDrone annotation or result file as numbers: comma-separated (or blank-separated)
/// fields, at least eight (the class is needed), every one a finite number.
pub fn read_rows(path: &Path) -> Result<Vec<Row>, IoError> {
    let text = crate::io::read_text(path)?;
    let mut rows = Vec::new();
    for (line, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() {
            continue;
        }
        let fields: Vec<&str> = if l.contains(',') {
            l.split(',').map(str::trim).collect()
        } else {
            l.split_whitespace().collect()
        };
        if fields.len() < 8 || fields.len() > 10 {
            return Err(IoError::invalid(
                path,
                format!(
                    "line {}: {} fields, expected 8 to 10 \
                     (frame,id,left,top,width,height,score,category[,truncation,occlusion])",
                    line + 1,
                    fields.len()
                ),
            ));
        }
        let mut row = [0.0; 10];
        for (i, f) in fields.iter().enumerate() {
            row[i] = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    IoError::invalid(
                        path,
                        format!(
                            "line {}: field {} is {f:?}, expected a number",
                            line + 1,
                            i + 1
                        ),
                    )
                })?;
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The integral image of the ignored-region map of one frame, 1-based as the toolkit indexes
/// it: `at(y, x)` is the number of ignored pixels in rows 1..=y and columns 1..=x.
struct IgnoredMap {
    width: usize,
    sums: Vec<f64>,
}

impl IgnoredMap {
    /// The map of `regions` (left, top, width, height): each rounded to whole pixels (at least
    /// 1) and painted from its corner to the far edge inclusive, cut at the image border.
    fn new(regions: &[[f64; 4]], height: usize, width: usize) -> Self {
        let mut map = vec![0u8; height * width];
        for r in regions {
            let [x, y, w, h] = r.map(|v| v.round().max(1.0));
            let (x0, y0) = (x as usize, y as usize);
            let x1 = (x + w).min(width as f64) as usize;
            let y1 = (y + h).min(height as f64) as usize;
            // An empty range where the region starts beyond the image, as in MATLAB.
            for row in y0..=y1 {
                for c in x0..=x1 {
                    map[(row - 1) * width + (c - 1)] = 1;
                }
            }
        }
        let mut sums = vec![0.0; height * width];
        for row in 0..height {
            let mut line = 0.0;
            for c in 0..width {
                line += map[row * width + c] as f64;
                let above = if row > 0 {
                    sums[(row - 1) * width + c]
                } else {
                    0.0
                };
                sums[row * width + c] = line + above;
            }
        }
        Self { width, sums }
    }

    fn at(&self, y: usize, x: usize) -> f64 {
        self.sums[(y - 1) * self.width + (x - 1)]
    }
}

/// `dropObjects.m`: the rows of `rows` not of class 0 or 11 and not at least half inside the
/// ignored regions (class 0 and 11 rows of `regions_from`, frame by frame), frame by frame in
/// file order. Frames run from 1 to the largest in `rows`; other frame numbers are dropped.
/// The share is counted on the region map's integral image from the box's rounded corner, over
/// the box's rounded area, as the toolkit counts it.
pub fn drop_objects(rows: &[Row], regions_from: &[Row], height: usize, width: usize) -> Vec<Row> {
    let last = rows
        .iter()
        .map(|r| r[col::FRAME])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut by_frame: std::collections::BTreeMap<i64, Vec<&Row>> = Default::default();
    for r in rows {
        let f = r[col::FRAME];
        if f.fract() == 0.0 && f >= 1.0 && f <= last && !is_region_class(r[col::CLASS]) {
            by_frame.entry(f as i64).or_default().push(r);
        }
    }
    let mut regions: std::collections::BTreeMap<i64, Vec<[f64; 4]>> = Default::default();
    for g in regions_from {
        if is_region_class(g[col::CLASS]) && g[col::FRAME].fract() == 0.0 {
            regions.entry(g[col::FRAME] as i64).or_default().push([
                g[col::X],
                g[col::Y],
                g[col::W],
                g[col::H],
            ]);
        }
    }
    let mut out = Vec::with_capacity(rows.len());
    // The same regions frame after frame (VisDrone marks them so) build one map.
    let mut cached: Option<(Vec<[f64; 4]>, IgnoredMap)> = None;
    for (frame, frame_rows) in by_frame {
        let Some(igr) = regions.get(&frame).filter(|r| !r.is_empty()) else {
            out.extend(frame_rows.into_iter().copied());
            continue;
        };
        if cached.as_ref().is_none_or(|(r, _)| r != igr) {
            cached = Some((igr.clone(), IgnoredMap::new(igr, height, width)));
        }
        let map = &cached.as_ref().expect("set above").1;
        let (wf, hf) = (width as f64, height as f64);
        for r in frame_rows {
            let [px, py, w, h] =
                [r[col::X], r[col::Y], r[col::W], r[col::H]].map(|v| v.round().max(1.0));
            let x = px.min(wf).max(1.0);
            let y = py.min(hf).max(1.0);
            let xr = wf.min(x + w);
            let yb = hf.min(y + h).max(1.0);
            let (xi, yi, xri, ybi) = (x as usize, y as usize, xr as usize, yb as usize);
            let ignored = map.at(yi, xi) + map.at(ybi, xri) - map.at(yi, xri) - map.at(ybi, xi);
            if ignored / (h * w) < 0.5 {
                out.push(*r);
            }
        }
    }
    out
}

/// `unique`'s third output: each value's 1-based rank among the sorted distinct values.
pub fn ranks(values: impl Iterator<Item = f64> + Clone) -> Vec<f64> {
    let mut sorted: Vec<f64> = values.clone().collect();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    values
        .map(|v| (sorted.partition_point(|&s| s < v) + 1) as f64)
        .collect()
}

/// `breakGts.m`: identities renumbered 1..N by rank, then each track that carries more than
/// one class keeps its id for the smallest class and takes a new id (N+1, N+2, ...) for each
/// other class.
pub fn break_gts(rows: &mut [Row]) {
    let ids = ranks(rows.iter().map(|r| r[col::ID]));
    for (r, id) in rows.iter_mut().zip(&ids) {
        r[col::ID] = *id;
    }
    let tracks = ids.iter().fold(0.0f64, |m, &v| m.max(v)) as usize;
    let mut classes: Vec<Vec<f64>> = vec![Vec::new(); tracks + 1];
    for r in rows.iter() {
        classes[r[col::ID] as usize].push(r[col::CLASS]);
    }
    let mut next = tracks as f64 + 1.0;
    let mut new_id: std::collections::HashMap<(usize, u64), f64> = Default::default();
    for (t, cls) in classes.iter_mut().enumerate().skip(1) {
        cls.sort_by(f64::total_cmp);
        cls.dedup();
        for c in cls.iter().skip(1) {
            new_id.insert((t, c.to_bits()), next);
            next += 1.0;
        }
    }
    for r in rows.iter_mut() {
        if let Some(&id) = new_id.get(&(r[col::ID] as usize, r[col::CLASS].to_bits())) {
            r[col::ID] = id;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: f64, id: f64, b: [f64; 4], class: f64) -> Row {
        [frame, id, b[0], b[1], b[2], b[3], 1.0, class, 0.0, 0.0]
    }

    #[test]
    fn a_box_half_in_a_region_is_dropped_and_the_union_of_regions_counts() {
        let regions = [
            row(1.0, -1.0, [101.0, 101.0, 19.0, 39.0], 0.0),
            row(1.0, -1.0, [21.0, 21.0, 14.0, 29.0], 0.0),
            row(1.0, -1.0, [36.0, 21.0, 14.0, 29.0], 11.0),
        ];
        let boxes = [
            // Counted from the pixel after the corner: 10 of its 20 columns inside, dropped.
            row(1.0, 1.0, [110.0, 101.0, 20.0, 20.0], 1.0),
            row(1.0, 2.0, [26.0, 23.0, 20.0, 20.0], 1.0), // two regions together cover it
            row(1.0, 3.0, [200.0, 150.0, 20.0, 20.0], 1.0), // outside
        ];
        let mut all = boxes.to_vec();
        all.extend(regions);
        let kept = drop_objects(&all, &all, 240, 320);
        let ids: Vec<f64> = kept.iter().map(|r| r[col::ID]).collect();
        assert_eq!(ids, vec![3.0]);
    }

    #[test]
    fn tracks_with_two_classes_are_split_and_ids_renumbered() {
        let mut rows = vec![
            row(1.0, 40.0, [0.0; 4], 4.0),
            row(2.0, 40.0, [0.0; 4], 5.0),
            row(1.0, 7.0, [0.0; 4], 1.0),
        ];
        break_gts(&mut rows);
        let ids: Vec<f64> = rows.iter().map(|r| r[col::ID]).collect();
        assert_eq!(ids, vec![2.0, 3.0, 1.0]);
    }
}
