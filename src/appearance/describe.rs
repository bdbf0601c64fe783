//! The CPU twin of `shaders/appearance.wgsl`: one box's descriptor ([`describe_cpu`]) and every
//! box of a frame in parallel. Its arithmetic is the kernel's, made cheaper where that keeps
//! the very same numbers (integer colour bins, a table for the luma division, a row of samples
//! read at once); the tests hold it against the plain f32 form.

use super::DIM;
use crate::geometry::Ltrb;

/// `x.round().clamp(0.0, (n - 1) as f32) as usize` (half away from zero, as WGSL's `round`
/// is used in the kernel), without the libm call `round` costs on x86-64 (a quarter of the
/// descriptor's time at crowd scale). Exact: below 2^24 `x - trunc(x)` has no rounding error.
#[inline(always)]
fn nearest(x: f32, n: usize) -> usize {
    let last = n - 1;
    // Clamped first (NaN stays NaN and casts to 0), then rounded up where the fraction is at
    // least a half: no branches, so a row of samples is computed side by side.
    let c = x.clamp(0.0, last as f32);
    let i = c as usize;
    (i + (c - i as f32 >= 0.5) as usize).min(last)
}

/// The packed pixel nearest (x, y), clamped to the frame.
#[inline(always)]
fn pixel(rgba: &[u32], w: usize, h: usize, x: f32, y: f32) -> u32 {
    rgba[nearest(y, h) * w + nearest(x, w)]
}

/// R + G + B of a packed pixel.
#[inline(always)]
fn channel_sum(v: u32) -> u32 {
    (v & 255) + ((v >> 8) & 255) + ((v >> 16) & 255)
}

/// (r + g + b) / 3 in f32 for every channel sum: the kernel's division, looked up (a table of
/// 766 values in the first-level cache instead of four divisions per sample).
const LUMA_OF_SUM: [f32; 766] = {
    let mut t = [0f32; 766];
    let mut i = 0;
    while i < 766 {
        t[i] = i as f32 / 3.0;
        i += 1;
    }
    t
};

/// Mean of the three channels, as the kernel computes it in f32: (r + g + b) / 3 (the sum of
/// small integers is exact in f32, so it is summed as integers first).
#[inline(always)]
fn luma(v: u32) -> f32 {
    LUMA_OF_SUM[channel_sum(v) as usize]
}

/// Where a box's descriptor samples: its centre, size, and the two axes of the camera's
/// accumulated rotation `theta` undone (as `appearance.wgsl` sets them up).
pub(super) struct Sampling {
    /// Box centre, x.
    pub cx: f32,
    /// Box centre, y.
    pub cy: f32,
    /// Box width.
    pub w: f32,
    /// Box height.
    pub h: f32,
    /// The sampling grid's x axis in the frame.
    pub ax: (f32, f32),
    /// The sampling grid's y axis in the frame.
    pub ay: (f32, f32),
}

impl Sampling {
    /// The sampling of box `b` with the rotation `theta` undone.
    pub fn of(b: &Ltrb, theta: f32) -> Self {
        let (cos_t, sin_t) = (theta.cos(), theta.sin());
        Self {
            cx: 0.5 * (b[0] + b[2]),
            cy: 0.5 * (b[1] + b[3]),
            w: b[2] - b[0],
            h: b[3] - b[1],
            ax: (cos_t, -sin_t),
            ay: (sin_t, cos_t),
        }
    }
}

/// The descriptor from its 48 colour-bin counts and its gradient sums (`out[48..]`, already
/// there): the counts written in, then the whole L2-normalized (zeros stay zeros).
pub(super) fn counted_and_normalized(counts: &[u32; 48], mut out: [f32; DIM]) -> [f32; DIM] {
    for (o, &c) in out.iter_mut().zip(counts) {
        *o = c as f32;
    }
    let n: f32 = out.iter().map(|v| v * v).sum();
    let inv = if n > 0.0 { 1.0 / n.sqrt() } else { 0.0 };
    for v in out.iter_mut() {
        *v *= inv;
    }
    out
}

/// CPU twin of `appearance.wgsl`: the descriptor of one box in a frame (packed RGBA), with the
/// camera's accumulated rotation `theta` undone.
///
/// The colour bins are computed in integers: the kernel's f32 opponent values
/// (r - g + 255) / 2, (r + g - 2b + 510) / 4 and (r + g + b) / 3 divided by 32 and truncated
/// are exactly the integer quotients below (the first two are exact in f32; the third's
/// rounding is far smaller than its distance to the next multiple of 32), and counts of 1.0
/// are exact integers. The gradient bins keep the kernel's f32 arithmetic and order.
pub fn describe_cpu(rgba: &[u32], width: usize, height: usize, b: &Ltrb, theta: f32) -> [f32; DIM] {
    let Sampling {
        cx,
        cy,
        w,
        h,
        ax,
        ay,
    } = Sampling::of(b, theta);
    let mut counts = [0u32; 48];
    let mut out = [0f32; DIM];
    for gy in 0..12 {
        let v = (gy as f32 + 0.5) / 12.0 - 0.5;
        let half = if gy < 6 { 0 } else { 1 };
        let base = half * 24;
        let dv = 0.8 * v * h;
        // The row's eight sample positions, then each of the five pixels read per sample
        // (centre, and one step either way along both axes) for the whole row.
        let mut xs = [0f32; 8];
        let mut ys = [0f32; 8];
        for gx in 0..8 {
            let u = (gx as f32 + 0.5) / 8.0 - 0.5;
            let du = 0.8 * u * w;
            xs[gx] = cx + du * ax.0 + dv * ay.0;
            ys[gx] = cy + du * ax.1 + dv * ay.1;
        }
        let row = |f: &dyn Fn(f32, f32) -> (f32, f32)| -> [u32; 8] {
            std::array::from_fn(|k| {
                let (x, y) = f(xs[k], ys[k]);
                pixel(rgba, width, height, x, y)
            })
        };
        let centre = row(&|x, y| (x, y));
        let east = row(&|x, y| (x + ax.0, y + ax.1));
        let west = row(&|x, y| (x - ax.0, y - ax.1));
        let south = row(&|x, y| (x + ay.0, y + ay.1));
        let north = row(&|x, y| (x - ay.0, y - ay.1));
        for k in 0..8 {
            let c = centre[k];
            let (r, g, bl) = (c & 255, (c >> 8) & 255, (c >> 16) & 255);
            counts[base + ((r + 255 - g) / 64).min(7) as usize] += 1;
            counts[base + 8 + ((r + g + 510 - 2 * bl) / 128).min(7) as usize] += 1;
            counts[base + 16 + ((r + g + bl) / 96).min(7) as usize] += 1;
            let gxv = luma(east[k]) - luma(west[k]);
            let gyv = luma(south[k]) - luma(north[k]);
            let (a, bb) = (gxv.abs(), gyv.abs());
            let bin = if bb < 0.414 * a {
                0
            } else if a < 0.414 * bb {
                2
            } else if gxv * gyv > 0.0 {
                1
            } else {
                3
            };
            out[48 + half * 4 + bin] += (a + bb) / 64.0;
        }
    }
    counted_and_normalized(&counts, out)
}

/// The CPU twin over every box of a frame: boxes are independent, so in parallel, with the
/// same result as one at a time; each a row of samples at a time
/// ([`super::describe_cpu_by_rows`], equal to [`describe_cpu`] to the bit).
pub(super) fn describe_all_cpu(
    rgba: &[u32],
    width: usize,
    height: usize,
    boxes: &[Ltrb],
    theta: f32,
) -> Vec<[f32; DIM]> {
    use rayon::prelude::*;
    // In reading order of the boxes' centres: neighbouring boxes read the same frame rows, so
    // a crowd's descriptors come from the cache instead of memory (each descriptor is
    // independent; they are put back in the boxes' order).
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    let key = |b: &Ltrb| ((b[1] + b[3]) * 0.5, (b[0] + b[2]) * 0.5);
    order.sort_by(|&i, &j| {
        let (a, c) = (key(&boxes[i]), key(&boxes[j]));
        a.0.total_cmp(&c.0).then(a.1.total_cmp(&c.1))
    });
    let described: Vec<[f32; DIM]> = order
        .par_iter()
        .map(|&i| super::describe_cpu_by_rows(rgba, width, height, &boxes[i], theta))
        .collect();
    let mut out = vec![[0f32; DIM]; boxes.len()];
    for (&i, d) in order.iter().zip(described) {
        out[i] = d;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_equals_round_then_clamp() {
        let mut vals = vec![
            -1e9,
            -3.5,
            -0.5,
            -0.49999997,
            -0.0,
            0.0,
            0.49999997,
            0.5,
            1.5,
            2.5,
            98.5,
            98.49999,
            99.0,
            99.4,
            99.5,
            100.0,
            1e9,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut rng = 0x2545F4914F6CDD1Du64;
        for _ in 0..100_000 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            vals.push((rng % 40_000) as f32 / 128.0 - 20.0);
        }
        for &x in &vals {
            let want = x.round().clamp(0.0, 99.0) as usize;
            assert_eq!(nearest(x, 100), want, "x = {x}");
        }
    }
    /// The descriptor as first written: every value in f32 as the kernel has it.
    fn describe_f32_reference(
        rgba: &[u32],
        width: usize,
        height: usize,
        b: &Ltrb,
        theta: f32,
    ) -> [f32; DIM] {
        let px = |x: f32, y: f32| -> [f32; 3] {
            let v = rgba[nearest(y, height) * width + nearest(x, width)];
            [
                (v & 255) as f32,
                ((v >> 8) & 255) as f32,
                ((v >> 16) & 255) as f32,
            ]
        };
        let luma = |c: [f32; 3]| (c[0] + c[1] + c[2]) / 3.0;
        let (cos_t, sin_t) = (theta.cos(), theta.sin());
        let mut out = [0f32; DIM];
        let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
        let (w, h) = (b[2] - b[0], b[3] - b[1]);
        let ax = (cos_t, -sin_t);
        let ay = (sin_t, cos_t);
        for gy in 0..12 {
            let v = (gy as f32 + 0.5) / 12.0 - 0.5;
            let half = if gy < 6 { 0 } else { 1 };
            for gx in 0..8 {
                let u = (gx as f32 + 0.5) / 8.0 - 0.5;
                let du = 0.8 * u * w;
                let dv = 0.8 * v * h;
                let x = cx + du * ax.0 + dv * ay.0;
                let y = cy + du * ax.1 + dv * ay.1;
                let c = px(x, y);
                let o1 = (c[0] - c[1] + 255.0) * 0.5;
                let o2 = (c[0] + c[1] - 2.0 * c[2] + 510.0) * 0.25;
                let o3 = luma(c);
                let base = half * 24;
                out[base + ((o1 / 32.0) as usize).min(7)] += 1.0;
                out[base + 8 + ((o2 / 32.0) as usize).min(7)] += 1.0;
                out[base + 16 + ((o3 / 32.0) as usize).min(7)] += 1.0;
                let gxv = luma(px(x + ax.0, y + ax.1)) - luma(px(x - ax.0, y - ax.1));
                let gyv = luma(px(x + ay.0, y + ay.1)) - luma(px(x - ay.0, y - ay.1));
                let (a, bb) = (gxv.abs(), gyv.abs());
                let bin = if bb < 0.414 * a {
                    0
                } else if a < 0.414 * bb {
                    2
                } else if gxv * gyv > 0.0 {
                    1
                } else {
                    3
                };
                out[48 + half * 4 + bin] += (a + bb) / 64.0;
            }
        }
        let n: f32 = out.iter().map(|v| v * v).sum();
        let inv = if n > 0.0 { 1.0 / n.sqrt() } else { 0.0 };
        for v in out.iter_mut() {
            *v *= inv;
        }
        out
    }

    #[test]
    fn the_luma_table_is_the_division() {
        for s in 0..766u32 {
            let runtime = std::hint::black_box(s) as f32 / std::hint::black_box(3.0f32);
            assert_eq!(LUMA_OF_SUM[s as usize].to_bits(), runtime.to_bits(), "{s}");
        }
    }

    #[test]
    fn integer_colour_bins_give_the_f32_descriptor_to_the_bit() {
        let (w, h) = (160usize, 96usize);
        let mut rng = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        // Random pixels, and a frame of every channel value so each bin edge is met.
        let noise: Vec<u32> = (0..w * h).map(|_| next() as u32).collect();
        let ramp: Vec<u32> = (0..w * h)
            .map(|i| {
                let v = i as u32;
                (v % 256) | ((v / 3 % 256) << 8) | ((v * 7 % 256) << 16) | 0xff00_0000
            })
            .collect();
        let mut compared = 0;
        for frame in [&noise, &ramp] {
            for _ in 0..400 {
                let x = (next() % 200) as f32 - 20.0 + (next() % 8) as f32 / 8.0;
                let y = (next() % 130) as f32 - 17.0;
                let b = [
                    x,
                    y,
                    x + 2.0 + (next() % 70) as f32,
                    y + 2.0 + (next() % 50) as f32,
                ];
                let theta = (next() % 2000) as f32 / 1000.0 - 1.0;
                for t in [0.0, theta] {
                    let fast = describe_cpu(frame, w, h, &b, t);
                    let want = describe_f32_reference(frame, w, h, &b, t);
                    for (a, c) in fast.iter().zip(&want) {
                        assert_eq!(a.to_bits(), c.to_bits(), "box {b:?} theta {t}");
                    }
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 1600);
    }
}
