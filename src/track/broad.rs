//! The broad phase of association: which (track, detection) pairs can have a non-zero
//! similarity at all. Each track gives a query rectangle in the current frame (its projected
//! box, grown by the re-identification radius for a lost track); detections are binned in a
//! uniform grid, and only detections whose box meets the rectangle become candidates. Everything
//! outside scores exactly 0 in the dense matrix, so the candidates lose nothing.

use crate::geometry::Ltrb;

/// Most grid cells one box or query may cover before it is checked against every detection.
const MAX_CELLS: usize = 4096;

/// A uniform grid over detection boxes.
pub struct DetectionGrid<'a> {
    boxes: &'a [Ltrb],
    cell: f32,
    cells: rustc_hash::FxHashMap<(i32, i32), Vec<u32>>,
    /// Boxes too large for the grid: checked by every query.
    big: Vec<u32>,
}

fn cell_range(lo: f32, hi: f32, cell: f32) -> (i32, i32) {
    let a = (lo / cell).floor().clamp(-1e6, 1e6) as i32;
    let b = (hi / cell).floor().clamp(-1e6, 1e6) as i32;
    (a, b.max(a))
}

fn meets(a: &Ltrb, b: &Ltrb) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

impl<'a> DetectionGrid<'a> {
    /// Bins `boxes`; the cell side follows their typical size.
    pub fn new(boxes: &'a [Ltrb]) -> Self {
        let mean = if boxes.is_empty() {
            64.0
        } else {
            boxes
                .iter()
                .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
                .filter(|s| s.is_finite())
                .sum::<f32>()
                / boxes.len() as f32
        };
        let cell = (2.0 * mean).clamp(16.0, 512.0);
        let mut cells: rustc_hash::FxHashMap<(i32, i32), Vec<u32>> = Default::default();
        let mut big = Vec::new();
        for (k, b) in boxes.iter().enumerate() {
            let (x0, x1) = cell_range(b[0], b[2], cell);
            let (y0, y1) = cell_range(b[1], b[3], cell);
            let n = (x1 - x0 + 1) as usize * (y1 - y0 + 1) as usize;
            if n > MAX_CELLS {
                big.push(k as u32);
                continue;
            }
            for y in y0..=y1 {
                for x in x0..=x1 {
                    cells.entry((x, y)).or_default().push(k as u32);
                }
            }
        }
        Self {
            boxes,
            cell,
            cells,
            big,
        }
    }

    /// Detections whose box meets `region`, ascending; `None` means every detection.
    pub fn query(&self, region: Option<&Ltrb>, seen: &mut Vec<u32>, stamp: u32) -> Vec<usize> {
        let n = self.boxes.len();
        let Some(r) = region.filter(|r| r.iter().all(|v| v.is_finite())) else {
            return (0..n).collect();
        };
        let (x0, x1) = cell_range(r[0], r[2], self.cell);
        let (y0, y1) = cell_range(r[1], r[3], self.cell);
        let cover = (x1 - x0 + 1) as usize * (y1 - y0 + 1) as usize;
        let mut out = Vec::new();
        if cover > MAX_CELLS || cover > self.cells.len() {
            out.extend((0..n).filter(|&k| meets(r, &self.boxes[k])));
            return out;
        }
        seen.resize(n, 0);
        let mut take = |k: u32| {
            if seen[k as usize] != stamp {
                seen[k as usize] = stamp;
                if meets(r, &self.boxes[k as usize]) {
                    out.push(k as usize);
                }
            }
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                if let Some(v) = self.cells.get(&(x, y)) {
                    for &k in v {
                        take(k);
                    }
                }
            }
        }
        for &k in &self.big {
            take(k);
        }
        out.sort_unstable();
        out
    }
}

/// `b` grown by `m` on every side.
pub fn grow(b: &Ltrb, m: f32) -> Ltrb {
    [b[0] - m, b[1] - m, b[2] + m, b[3] + m]
}

/// The bounding rectangle of two.
pub fn union(a: &Ltrb, b: &Ltrb) -> Ltrb {
    [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[2].max(b[2]),
        a[3].max(b[3]),
    ]
}
