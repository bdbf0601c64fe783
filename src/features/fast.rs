//! FAST-9 corner scores and per-cell selection (`shaders/fast.wgsl`, `shaders/select.wgsl`):
//! the CPU twins, which define the results exactly, and the GPU wrapper [`GpuCorners`].

use super::pyramid::{GrayImage, LevelLayout};
use crate::gpu::{workgroups_for, GpuContext, Kernel, KernelId, Profiler, StorageBuffer};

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
    score_at(
        &img.data,
        y * img.width + x,
        &circle_offsets(img.width),
        threshold,
    )
}

/// The circle's pixels as offsets in a row-major image `width` pixels wide.
fn circle_offsets(width: usize) -> [isize; 16] {
    CIRCLE.map(|(dx, dy)| dy as isize * width as isize + dx as isize)
}

/// FAST-9 score of the pixel at index `i` of `data` (`off`: [`circle_offsets`]).
#[inline(always)]
fn score_at(data: &[u8], i: usize, off: &[isize; 16], threshold: u32) -> u32 {
    let px = |k: usize| data[(i as isize + off[k]) as usize] as u32;
    let c = data[i] as u32;
    let hi = c + threshold;
    let lo = c as i32 - threshold as i32;
    // Early rejection, exact: any run of 9 of the 16 circle pixels holds at least 2 of the four
    // compass pixels (0, 4, 8, 12), so with fewer than 2 bright and fewer than 2 dark compass
    // pixels there is no corner and the score is 0.
    let (a, b, cc, d) = (px(0), px(4), px(8), px(12));
    let nb = (a > hi) as u32 + (b > hi) as u32 + (cc > hi) as u32 + (d > hi) as u32;
    let nd = ((a as i32) < lo) as u32
        + ((b as i32) < lo) as u32
        + ((cc as i32) < lo) as u32
        + ((d as i32) < lo) as u32;
    if nb < 2 && nd < 2 {
        return 0;
    }
    let (mut bright, mut dark, mut sb, mut sd) = (0u32, 0u32, 0u32, 0u32);
    for bit in 0..16 {
        let v = px(bit);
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
    scores_by_rows(img, threshold, score_row)
}

/// [`fast_scores_cpu`] as it was before rows were screened: each row scored one pixel at a
/// time. The same scores; the reference the tests hold it to and `cargo bench --bench
/// corners`' baseline.
pub fn fast_scores_unscreened(img: &GrayImage, threshold: u32) -> Vec<u32> {
    scores_by_rows(img, threshold, |data, w, y, row, off, threshold| {
        for (x, v) in row.iter_mut().enumerate().take(w - 3).skip(3) {
            *v = score_at(data, y * w + x, off, threshold);
        }
    })
}

/// One score per pixel, every row 3 or more from the border written by `row_scores(data,
/// width, y, row, circle offsets, threshold)` over a zeroed row; rows are independent, so in
/// parallel, the same result as one at a time.
fn scores_by_rows(
    img: &GrayImage,
    threshold: u32,
    row_scores: impl Fn(&[u8], usize, usize, &mut [u32], &[isize; 16], u32) + Sync,
) -> Vec<u32> {
    let (w, h) = (img.width, img.height);
    use rayon::prelude::*;
    let mut out = vec![0u32; w * h];
    if w < 7 || h < 7 {
        return out;
    }
    let off = circle_offsets(w);
    out.par_chunks_mut(w)
        .enumerate()
        .filter(|(y, _)| *y >= 3 && *y < h - 3)
        .for_each(|(y, row)| row_scores(&img.data, w, y, row, &off, threshold));
    out
}

/// One row's scores (`row` = the row's output, zeroed; pixels 3 to `w - 4` written). Where the
/// processor has AVX2, 32 pixels a step are put through [`score_at`]'s early rejection and,
/// where any survives, its whole corner test side by side, and only the corners are scored one
/// by one; a pixel the vector tests reject is one [`score_at`] scores 0 too (the same
/// comparisons), so the scores are the same.
fn score_row(data: &[u8], w: usize, y: usize, row: &mut [u32], off: &[isize; 16], threshold: u32) {
    let mut x = 3;
    #[cfg(target_arch = "x86_64")]
    {
        if threshold <= 255 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            x = unsafe { score_row_avx2(data, w, y, row, off, threshold) };
        }
    }
    for (x, v) in row.iter_mut().enumerate().take(w - 3).skip(x) {
        *v = score_at(data, y * w + x, off, threshold);
    }
}

/// The AVX2 part of [`score_row`]: pixels 3 to the last whole step of 32 before `w - 3`;
/// returns the first pixel left for the plain loop. `threshold` is at most 255, and rows `y - 3`
/// to `y + 3` lie in the image.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn score_row_avx2(
    data: &[u8],
    w: usize,
    y: usize,
    row: &mut [u32],
    off: &[isize; 16],
    threshold: u32,
) -> usize {
    use std::arch::x86_64::*;
    let t = _mm256_set1_epi8(threshold as u8 as i8);
    let zero = _mm256_setzero_si256();
    let minus3 = _mm256_set1_epi8(-3);
    let mut x = 3;
    while x + 32 <= w - 3 {
        let i = y * w + x;
        // SAFETY: pixels i - 3 * w - 3 to i + 3 * w + 34 lie in `data` (rows y - 3 to y + 3,
        // columns x - 3 to x + 34 <= w - 1).
        let base = unsafe { data.as_ptr().add(i) };
        // SAFETY: as above.
        let c = unsafe { _mm256_loadu_si256(base.cast()) };
        // c + t and c - t, saturated: past 255 no pixel is brighter, below 0 none darker, as
        // with the exact sums in `score_at`.
        let hi = _mm256_adds_epu8(c, t);
        let lo = _mm256_subs_epu8(c, t);
        // Per lane -1 for each compass pixel that is NOT bright (not dark), 0 otherwise.
        let (mut not_bright, mut not_dark) = (zero, zero);
        for k in [0, 4, 8, 12] {
            // SAFETY: as above (a compass pixel is 3 rows or 3 columns away).
            let p = unsafe { _mm256_loadu_si256(base.offset(off[k]).cast()) };
            let bright = _mm256_subs_epu8(p, hi); // non-zero where p > hi
            let dark = _mm256_subs_epu8(lo, p); // non-zero where p < lo
            not_bright = _mm256_add_epi8(not_bright, _mm256_cmpeq_epi8(bright, zero));
            not_dark = _mm256_add_epi8(not_dark, _mm256_cmpeq_epi8(dark, zero));
        }
        // At least two bright (dark) compass pixels: at most two not bright (not dark).
        let survives = _mm256_or_si256(
            _mm256_cmpgt_epi8(not_bright, minus3),
            _mm256_cmpgt_epi8(not_dark, minus3),
        );
        let mut m = _mm256_movemask_epi8(survives) as u32;
        if m != 0 {
            // The survivors' whole test, side by side: every circle pixel bright or dark, and
            // nine in a row of either ([`has_run9`]); only corners are scored one by one.
            let ones = _mm256_set1_epi8(-1);
            let (mut bright, mut dark) = ([zero; 16], [zero; 16]);
            for k in 0..16 {
                // SAFETY: as above (every circle pixel is within 3 rows and 3 columns).
                let p = unsafe { _mm256_loadu_si256(base.offset(off[k]).cast()) };
                let not_b = _mm256_cmpeq_epi8(_mm256_subs_epu8(p, hi), zero);
                let not_d = _mm256_cmpeq_epi8(_mm256_subs_epu8(lo, p), zero);
                bright[k] = _mm256_xor_si256(not_b, ones);
                dark[k] = _mm256_xor_si256(not_d, ones);
            }
            let corner = _mm256_or_si256(run9_avx2(&bright), run9_avx2(&dark));
            m &= _mm256_movemask_epi8(corner) as u32;
        }
        // The row came zeroed: only the corners are written.
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            row[x + k] = score_at(data, i + k, off, threshold);
            m &= m - 1;
        }
        x += 32;
    }
    x
}

/// Per lane, all ones where nine circle pixels in a row (circularly) are set in `x` (lane masks
/// of the 16 circle pixels, all ones or zero): [`has_run9`] side by side, by doubling runs of
/// two, four and eight.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run9_avx2(x: &[std::arch::x86_64::__m256i; 16]) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let mut two = [_mm256_setzero_si256(); 16];
    for k in 0..16 {
        two[k] = _mm256_and_si256(x[k], x[(k + 1) % 16]);
    }
    let mut four = two;
    for k in 0..16 {
        four[k] = _mm256_and_si256(two[k], two[(k + 2) % 16]);
    }
    let mut eight = four;
    for k in 0..16 {
        eight[k] = _mm256_and_si256(four[k], four[(k + 4) % 16]);
    }
    let mut any = _mm256_setzero_si256();
    for k in 0..16 {
        any = _mm256_or_si256(any, _mm256_and_si256(eight[k], x[(k + 8) % 16]));
    }
    any
}

/// A corner candidate on one level: position in level pixels and score (0 = empty slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Candidate {
    /// Column, level pixels.
    pub x: u16,
    /// Row, level pixels.
    pub y: u16,
    /// FAST score (0: an empty slot).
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

/// Parameters of `shaders/fast.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct FastParams {
    width: u32,
    height: u32,
    /// Words per row of the level.
    stride: u32,
    /// Word offset of the level in the pyramid buffer.
    offset: u32,
    threshold: u32,
    /// Offset of the level's scores (one u32 per pixel, rows `width` apart).
    out_offset: u32,
    _pad0: u32,
    _pad1: u32,
}

/// Parameters of `shaders/select.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct SelectParams {
    width: u32,
    height: u32,
    /// Cell side, pixels of the level.
    cell: u32,
    cells_x: u32,
    cells_y: u32,
    score_offset: u32,
    /// First slot of this level in the candidates buffer.
    out_slot: u32,
    margin: u32,
}

/// The FAST and selection kernels (GPU twins of [`fast_scores_cpu`] and [`select_cpu`]).
pub struct GpuCorners {
    fast: Kernel,
    select: Kernel,
}

/// Bind groups and dispatch sizes of the corner kernels for one pyramid level.
pub struct CornerLevel {
    fast: (wgpu::BindGroup, [u32; 3]),
    select: (wgpu::BindGroup, [u32; 3]),
    /// FAST's parameters as last written (the threshold may change between frames).
    fast_values: FastParams,
    /// FAST's and selection's parameter buffers.
    params: [StorageBuffer; 2],
}

impl CornerLevel {
    /// FAST's intensity threshold for the dispatches submitted from now on.
    pub fn set_threshold(&mut self, ctx: &GpuContext, threshold: u32) {
        if self.fast_values.threshold != threshold {
            self.fast_values.threshold = threshold;
            self.params[0].write_params(ctx, &self.fast_values);
        }
    }
}

/// Where a level's corner kernels read and write.
pub struct CornerBuffers<'a> {
    /// The packed pyramid.
    pub pyramid: &'a wgpu::Buffer,
    /// FAST scores of every detection level, one u32 per pixel.
    pub scores: &'a wgpu::Buffer,
    /// Candidate slots (two words each) of every detection level.
    pub candidates: &'a wgpu::Buffer,
}

impl GpuCorners {
    /// Builds both pipelines.
    pub fn new(ctx: &GpuContext) -> Self {
        Self {
            fast: ctx.kernel(KernelId::Fast),
            select: ctx.kernel(KernelId::Select),
        }
    }

    /// The bindings of one level `l`: its scores start at `score_offset`, its slots at
    /// `first_slot`.
    #[allow(clippy::too_many_arguments)]
    pub fn level(
        &self,
        ctx: &GpuContext,
        l: &LevelLayout,
        threshold: u32,
        cell: usize,
        margin: usize,
        score_offset: usize,
        first_slot: usize,
        b: &CornerBuffers<'_>,
    ) -> CornerLevel {
        let (cx, cy) = grid(l.width, l.height, cell);
        let fast_values = FastParams {
            width: l.width as u32,
            height: l.height as u32,
            stride: l.stride as u32,
            offset: l.offset as u32,
            threshold,
            out_offset: score_offset as u32,
            _pad0: 0,
            _pad1: 0,
        };
        let fast_params = StorageBuffer::params_with(ctx, "fast params", &fast_values);
        let select_params = StorageBuffer::params_with(
            ctx,
            "select params",
            &SelectParams {
                width: l.width as u32,
                height: l.height as u32,
                cell: cell as u32,
                cells_x: cx as u32,
                cells_y: cy as u32,
                score_offset: score_offset as u32,
                out_slot: first_slot as u32,
                margin: margin as u32,
            },
        );
        let fast = self.fast.bind(
            ctx,
            &[(0, &fast_params.buffer), (1, b.pyramid), (2, b.scores)],
        );
        let select = self.select.bind(
            ctx,
            &[(0, &select_params.buffer), (1, b.scores), (2, b.candidates)],
        );
        CornerLevel {
            // One invocation per packed word (4 pixels) of a row.
            fast: (fast, [workgroups_for(l.stride), l.height as u32, 1]),
            // One invocation per grid cell.
            select: (select, [workgroups_for(cx * cy), 1, 1]),
            fast_values,
            params: [fast_params, select_params],
        }
    }

    /// Records the level's FAST and selection dispatches.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &CornerLevel,
        profiler: Option<&Profiler>,
    ) {
        let (bind, groups) = &level.fast;
        self.fast
            .dispatch_timed(encoder, bind, *groups, profiler, "fast+nms");
        let (bind, groups) = &level.select;
        self.select
            .dispatch_timed(encoder, bind, *groups, profiler, "fast+nms");
    }
}

/// One corner slot as `select.wgsl` writes it (`CandidateRecord`, checked through naga):
/// position `x | y << 16` and FAST score (0 = an empty slot).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CandidateRecord {
    /// `x | y << 16`, level pixels.
    pub pos: u32,
    /// FAST score; 0 for an empty slot.
    pub score: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn candidate_records_mirror_the_shaders() {
        for src in [
            include_str!("../../shaders/select.wgsl"),
            include_str!("../../shaders/brief.wgsl"),
        ] {
            crate::gpu::layout::assert_struct_mirrors_wgsl!(
                CandidateRecord,
                "CandidateRecord",
                src,
                [pos, score]
            );
        }
    }

    #[test]
    fn rows_screened_side_by_side_score_as_one_pixel_at_a_time() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x2545_f491_4f6c_dd1d);
        // Widths on and off the 32-pixel steps; noise, blocks (many corners) and bright or dark
        // pixels near 0 and 255 (the saturated sums); thresholds from 0 past 255.
        for (w, h) in [(7, 7), (38, 9), (39, 12), (70, 20), (101, 33), (256, 40)] {
            for kind in 0..3 {
                let data: Vec<u8> = (0..w * h)
                    .map(|i| {
                        let r: u8 = rng.random();
                        match kind {
                            0 => r,
                            1 => (((i % w) / 5 + (i / w) / 4) % 2) as u8 * 200 + r % 40,
                            _ => [0, 3, 252, 255][(r % 4) as usize],
                        }
                    })
                    .collect();
                let img = GrayImage {
                    width: w,
                    height: h,
                    data,
                };
                for threshold in [0, 1, 7, 20, 60, 200, 254, 255, 256, 400] {
                    let want = fast_scores_unscreened(&img, threshold);
                    assert!(
                        kind == 2 || threshold > 60 || w < 38 || want.iter().any(|&v| v > 0),
                        "the image has corners at threshold {threshold}"
                    );
                    assert_eq!(
                        fast_scores_cpu(&img, threshold),
                        want,
                        "{w}x{h}, kind {kind}, threshold {threshold}"
                    );
                }
            }
        }
    }

    #[test]
    fn params_mirror_the_shaders() {
        assert_mirrors_wgsl!(
            FastParams,
            include_str!("../../shaders/fast.wgsl"),
            [width, height, stride, offset, threshold, out_offset, _pad0, _pad1]
        );
        assert_mirrors_wgsl!(
            SelectParams,
            include_str!("../../shaders/select.wgsl"),
            [
                width,
                height,
                cell,
                cells_x,
                cells_y,
                score_offset,
                out_slot,
                margin
            ]
        );
    }
}
