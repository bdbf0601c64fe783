//! The CPU twin of `shaders/guided.wgsl`: each point's template searched for by SAD around
//! its prediction, the template and the search window copied once per point, and the
//! full-resolution search's gray pixels computed only inside the windows it reads.

use super::{GuidedPoint, GuidedRaw, BIAS, HALF_PATCH, NONE};
use crate::features::pyramid::{gray_rect_cpu, GrayImage};

/// SAD after removing `off`, the templates' mean brightness difference at the prediction.
#[allow(clippy::too_many_arguments)]
fn sad(key: &GrayImage, cur: &GrayImage, kx: i32, ky: i32, cx: i32, cy: i32, off: i32) -> u32 {
    let mut s = 0u32;
    for oy in -HALF_PATCH..=HALF_PATCH {
        for ox in -HALF_PATCH..=HALF_PATCH {
            let a = key.get((kx + ox) as usize, (ky + oy) as usize) as i32;
            let b = cur.get((cx + ox) as usize, (cy + oy) as usize) as i32;
            s += (a - b - off).unsigned_abs();
        }
    }
    s
}

/// Mean brightness difference (truncated, as the kernel's i32 division) of the key template
/// and the current patch at the prediction.
fn brightness_offset(key: &GrayImage, cur: &GrayImage, kx: i32, ky: i32, px: i32, py: i32) -> i32 {
    let (mut sk, mut sc) = (0i32, 0i32);
    for oy in -HALF_PATCH..=HALF_PATCH {
        for ox in -HALF_PATCH..=HALF_PATCH {
            sk += key.get((kx + ox) as usize, (ky + oy) as usize) as i32;
            sc += cur.get((px + ox) as usize, (py + oy) as usize) as i32;
        }
    }
    (sk - sc) / ((2 * HALF_PATCH + 1) * (2 * HALF_PATCH + 1))
}

/// CPU twin of `guided.wgsl` with search radius `radius` (at most 8).
pub fn guided_cpu(
    key: &GrayImage,
    cur: &GrayImage,
    points: &[GuidedPoint],
    radius: i32,
) -> Vec<GuidedRaw> {
    use rayon::prelude::*;
    let (w, h) = (key.width as i32, key.height as i32);
    // Each point is independent: data-parallel, the same result as one at a time.
    points
        .par_iter()
        .map(|pt| {
            let (kx, ky) = pt.key;
            let (px, py) = pt.predicted;
            let key_in = kx - HALF_PATCH >= 0
                && ky - HALF_PATCH >= 0
                && kx + HALF_PATCH < w
                && ky + HALF_PATCH < h;
            let m = radius + HALF_PATCH;
            let cur_in = px - m >= 0 && py - m >= 0 && px + m < w && py + m < h;
            if !(key_in && cur_in) {
                return GuidedRaw {
                    dx: NONE as i32 - BIAS,
                    dy: NONE as i32 - BIAS,
                    sad: NONE,
                    around: [NONE; 4],
                    valid: false,
                };
            }
            let off = brightness_offset(key, cur, kx, ky, px, py);
            search_point(key, cur, (kx, ky), (px, py), radius, off)
        })
        .collect()
}

/// Level 0 of frame `rgba` with only the pixels [`guided_cpu`] reads for `points` at
/// `radius` computed (each point's search window, clipped to the frame); the rest is 0.
pub(super) fn gray_windows(
    rgba: &[u32],
    (width, height): (usize, usize),
    points: &[GuidedPoint],
    radius: i32,
) -> GrayImage {
    let mut out = GrayImage::new(width, height);
    let m = radius + HALF_PATCH;
    let clip = |v: i32, n: usize| v.clamp(0, n as i32) as usize;
    for p in points {
        let (px, py) = p.predicted;
        let xs = (clip(px - m, width), clip(px + m + 1, width));
        let ys = (clip(py - m, height), clip(py + m + 1, height));
        gray_rect_cpu(rgba, width, xs, ys, &mut out);
    }
    out
}

/// Pixels of a patch side.
const PATCH: usize = (2 * HALF_PATCH + 1) as usize;
/// Widest search window side (radius 8).
const MAX_WINDOW: usize = PATCH + 16;

/// The best offset within `radius` of the prediction `p` for the key template at `k`, with
/// the SAD around it: the key template (less `off`) and the search window copied once into
/// small arrays, then every candidate's SAD read from those (the same sums as [`sad`]).
fn search_point(
    key: &GrayImage,
    cur: &GrayImage,
    (kx, ky): (i32, i32),
    (px, py): (i32, i32),
    radius: i32,
    off: i32,
) -> GuidedRaw {
    if !(0..=8).contains(&radius) {
        return search_point_direct(key, cur, (kx, ky), (px, py), radius, off);
    }
    let mut tpl = [[0i32; PATCH]; PATCH];
    for (oy, row) in tpl.iter_mut().enumerate() {
        let y = (ky - HALF_PATCH) as usize + oy;
        let x0 = (kx - HALF_PATCH) as usize;
        for (ox, v) in row.iter_mut().enumerate() {
            *v = key.get(x0 + ox, y) as i32 - off;
        }
    }
    let side = (2 * (radius + HALF_PATCH) + 1) as usize;
    let mut win = [[0i32; MAX_WINDOW]; MAX_WINDOW];
    let (wx0, wy0) = (
        (px - radius - HALF_PATCH) as usize,
        (py - radius - HALF_PATCH) as usize,
    );
    for (y, row) in win.iter_mut().enumerate().take(side) {
        let src = &cur.data[(wy0 + y) * cur.width + wx0..][..side];
        for (v, &b) in row.iter_mut().zip(src) {
            *v = b as i32;
        }
    }
    // SAD with the candidate at (dx, dy) from the prediction.
    best_offset(radius, |dx, dy| {
        let (x0, y0) = ((dx + radius) as usize, (dy + radius) as usize);
        let mut s = 0u32;
        for (oy, t) in tpl.iter().enumerate() {
            let w = &win[y0 + oy][x0..x0 + PATCH];
            for ox in 0..PATCH {
                s += (t[ox] - w[ox]).unsigned_abs();
            }
        }
        s
    })
}

/// The offset within `radius` of the lowest `sad` (the first in row order on ties), with
/// the SAD of its four neighbours (`NONE` past the edge), as the kernel reports it.
fn best_offset(radius: i32, sad: impl Fn(i32, i32) -> u32) -> GuidedRaw {
    let (mut best, mut bx, mut by) = (NONE, 0, 0);
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let s = sad(dx, dy);
            if s < best {
                best = s;
                bx = dx;
                by = dy;
            }
        }
    }
    GuidedRaw {
        dx: bx,
        dy: by,
        sad: best,
        around: [
            if bx > -radius { sad(bx - 1, by) } else { NONE },
            if bx < radius { sad(bx + 1, by) } else { NONE },
            if by > -radius { sad(bx, by - 1) } else { NONE },
            if by < radius { sad(bx, by + 1) } else { NONE },
        ],
        valid: true,
    }
}

/// [`search_point`] reading the images directly (any radius; the kernel takes at most 8).
fn search_point_direct(
    key: &GrayImage,
    cur: &GrayImage,
    (kx, ky): (i32, i32),
    (px, py): (i32, i32),
    radius: i32,
    off: i32,
) -> GuidedRaw {
    best_offset(radius, |dx, dy| {
        sad(key, cur, kx, ky, px + dx, py + dy, off)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_windowed_search_finds_what_the_direct_one_finds() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut img = |w: usize, h: usize| {
            let mut g = GrayImage::new(w, h);
            for v in g.data.iter_mut() {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                *v = (seed >> 56) as u8;
            }
            g
        };
        let (key, cur) = (img(64, 48), img(64, 48));
        let mut compared = 0;
        for radius in 0..=8 {
            for (k, p) in [
                ((20, 20), (24, 22)),
                ((30, 25), (31, 24)),
                ((12, 15), (16, 20)),
            ] {
                let off = brightness_offset(&key, &cur, k.0, k.1, p.0, p.1);
                let a = search_point(&key, &cur, k, p, radius, off);
                let b = search_point_direct(&key, &cur, k, p, radius, off);
                assert_eq!(
                    (a.dx, a.dy, a.sad, a.around),
                    (b.dx, b.dy, b.sad, b.around),
                    "radius {radius}"
                );
                assert!(a.sad > 0 && a.sad != NONE);
                compared += 1;
            }
        }
        assert_eq!(compared, 27);
    }

    #[test]
    fn windows_only_gray_gives_the_full_frame_search() {
        use crate::features::pyramid::gray_cpu;
        let (w, h) = (96usize, 64usize);
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let frame = |next: &mut dyn FnMut() -> u64| -> Vec<u32> {
            (0..w * h).map(|_| next() as u32).collect()
        };
        let (a, b) = (frame(&mut next), frame(&mut next));
        let key = gray_cpu(&a, w, h);
        let full = gray_cpu(&b, w, h);
        // Points inside, at every edge and outside, so clipped windows are covered too.
        let points: Vec<GuidedPoint> = (0..60)
            .map(|_| {
                let k = ((next() % w as u64) as i32, (next() % h as u64) as i32);
                let p = (
                    (next() % (w as u64 + 20)) as i32 - 10,
                    (next() % (h as u64 + 20)) as i32 - 10,
                );
                GuidedPoint {
                    key: k,
                    predicted: p,
                }
            })
            .collect();
        for radius in [1, 4, 8] {
            let windows = gray_windows(&b, (w, h), &points, radius);
            let direct = guided_cpu(&key, &full, &points, radius);
            let windowed = guided_cpu(&key, &windows, &points, radius);
            assert_eq!(direct, windowed, "radius {radius}");
            assert!(direct.iter().filter(|r| r.valid).count() >= 10);
        }
    }
}
