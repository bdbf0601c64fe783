//! FAST-9 corner scores and per-cell selection (`shaders/fast.wgsl`, `shaders/select.wgsl`):
//! the CPU twins, which define the results exactly.

use super::pyramid::GrayImage;

/// Bresenham circle of radius 3, clockwise from the top (as in `fast.wgsl`).
pub const CIRCLE: [(i32, i32); 16] = [
    (0, -3),
    (1, -3),
    (2, -2),
    (3, -1),
    (3, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 3),
    (-1, 3),
    (-2, 2),
    (-3, 1),
    (-3, 0),
    (-3, -1),
    (-2, -2),
    (-1, -3),
];

/// Corners kept per grid cell.
pub const PER_CELL: usize = 4;

fn has_run9(m: u32) -> bool {
    let d = m | (m << 16);
    let mut r = d;
    for j in 1..=8 {
        r &= d >> j;
    }
    r & 0xffff != 0
}

/// FAST-9 score of one pixel (0 when it is not a corner).
pub fn fast_score(img: &GrayImage, x: usize, y: usize, threshold: u32) -> u32 {
    let c = img.get(x, y) as u32;
    let hi = c + threshold;
    let lo = c as i32 - threshold as i32;
    let (mut bright, mut dark, mut sb, mut sd) = (0u32, 0u32, 0u32, 0u32);
    for (bit, (dx, dy)) in CIRCLE.iter().enumerate() {
        let v = img.get((x as i32 + dx) as usize, (y as i32 + dy) as usize) as u32;
        if v > hi {
            bright |= 1 << bit;
            sb += v - hi;
        }
        if (v as i32) < lo {
            dark |= 1 << bit;
            sd += (lo - v as i32) as u32;
        }
    }
    let mut s = 0;
    if has_run9(bright) {
        s = sb;
    }
    if has_run9(dark) {
        s = s.max(sd);
    }
    s
}

/// CPU twin of `fast.wgsl`: one score per pixel, 0 within 3 pixels of the border.
pub fn fast_scores_cpu(img: &GrayImage, threshold: u32) -> Vec<u32> {
    let (w, h) = (img.width, img.height);
    let mut out = vec![0u32; w * h];
    if w < 7 || h < 7 {
        return out;
    }
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            out[y * w + x] = fast_score(img, x, y, threshold);
        }
    }
    out
}

/// A corner candidate on one level: position in level pixels and score (0 = empty slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Candidate {
    pub x: u16,
    pub y: u16,
    pub score: u32,
}

/// Number of grid cells of a level.
pub fn grid(width: usize, height: usize, cell: usize) -> (usize, usize) {
    (width.div_ceil(cell), height.div_ceil(cell))
}

/// CPU twin of `select.wgsl`: 3x3 NMS, then the [`PER_CELL`] best per cell, slots in cell order.
pub fn select_cpu(
    scores: &[u32],
    width: usize,
    height: usize,
    cell: usize,
    margin: usize,
) -> Vec<Candidate> {
    let (cx_n, cy_n) = grid(width, height, cell);
    let mut out = vec![Candidate::default(); cx_n * cy_n * PER_CELL];
    let s = |x: usize, y: usize| scores[y * width + x];
    for cy in 0..cy_n {
        for cx in 0..cx_n {
            let x0 = (cx * cell).max(margin);
            let y0 = (cy * cell).max(margin);
            let x1 = ((cx + 1) * cell).min(width - margin.min(width));
            let y1 = ((cy + 1) * cell).min(height - margin.min(height));
            let mut best = [Candidate::default(); PER_CELL];
            for y in y0..y1 {
                for x in x0..x1 {
                    let v = s(x, y);
                    if v <= best[PER_CELL - 1].score {
                        continue;
                    }
                    let before = s(x - 1, y - 1)
                        .max(s(x, y - 1))
                        .max(s(x + 1, y - 1))
                        .max(s(x - 1, y));
                    let after = s(x + 1, y)
                        .max(s(x - 1, y + 1))
                        .max(s(x, y + 1))
                        .max(s(x + 1, y + 1));
                    if v <= before || v < after {
                        continue;
                    }
                    let c = Candidate {
                        x: x as u16,
                        y: y as u16,
                        score: v,
                    };
                    let at = best
                        .iter()
                        .position(|b| v > b.score)
                        .expect("v beats the last");
                    best.copy_within(at..PER_CELL - 1, at + 1);
                    best[at] = c;
                }
            }
            let base = (cy * cx_n + cx) * PER_CELL;
            out[base..base + PER_CELL].copy_from_slice(&best);
        }
    }
    out
}
