//! Guided matching (`shaders/guided.wgsl`): where did the key frame's inlier points go in the
//! current frame? Each point's 7x7 template on a pyramid level is searched for within +-4 pixels
//! (of that level) of the position the interpolated homography predicts, by SAD, with a
//! sub-pixel parabola on the host. Cheap: a few hundred points, no features, no descriptors.

use crate::features::pyramid::{GrayImage, PyramidLayout};
use crate::gpu::{GpuContext, GpuError, Kernel, ReadbackBuffer, StorageBuffer};

/// Default search radius (pixels of the level).
pub const RADIUS: i32 = 4;
/// Offset added to displacements in the kernel's output words.
const BIAS: i32 = 16;
/// Half side of the square SAD template (7x7).
pub const HALF_PATCH: i32 = 3;
const NONE: u32 = u32::MAX;

/// One point to track: template centre in the key frame and predicted centre in the current
/// frame, both in pixels of the tracking level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GuidedPoint {
    /// Position in the key frame, level pixels.
    pub key: (i32, i32),
    /// Predicted position in the current frame, level pixels.
    pub predicted: (i32, i32),
}

/// Raw result of one point, as the kernel writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GuidedRaw {
    /// Best displacement from the prediction, level pixels.
    pub dx: i32,
    /// Best displacement from the prediction, level pixels.
    pub dy: i32,
    /// Sum of absolute differences at the best displacement (brightness offset removed).
    pub sad: u32,
    /// SADs at dx-1, dx+1, dy-1, dy+1 (u32::MAX past the window).
    pub around: [u32; 4],
    /// Whether the template fitted inside both images.
    pub valid: bool,
}

impl GuidedRaw {
    fn from_words(w: &[u32]) -> Self {
        Self {
            dx: w[0] as i32 - BIAS,
            dy: w[1] as i32 - BIAS,
            sad: w[2],
            around: [w[3], w[4], w[5], w[6]],
            valid: w[7] == 1,
        }
    }

    /// Sub-pixel displacement from the predicted position, or `None` when invalid, at the edge
    /// of the window (the true position may lie outside), or a poor match.
    pub fn displacement(&self, max_mean_abs: f64) -> Option<(f64, f64)> {
        if !self.valid || self.around.contains(&NONE) {
            return None;
        }
        let n = ((2 * HALF_PATCH + 1) * (2 * HALF_PATCH + 1)) as f64;
        if self.sad as f64 / n > max_mean_abs {
            return None;
        }
        let para = |a: u32, b: u32| {
            let (a, c, b) = (a as f64, self.sad as f64, b as f64);
            let den = a - 2.0 * c + b;
            if den > 0.0 {
                (0.5 * (a - b) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        Some((
            self.dx as f64 + para(self.around[0], self.around[1]),
            self.dy as f64 + para(self.around[2], self.around[3]),
        ))
    }
}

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
            let (mut best, mut bx, mut by) = (NONE, 0, 0);
            for dy in -radius..=radius {
                for dx in -radius..=radius {
                    let s = sad(key, cur, kx, ky, px + dx, py + dy, off);
                    if s < best {
                        best = s;
                        bx = dx;
                        by = dy;
                    }
                }
            }
            let at = |dx: i32, dy: i32| sad(key, cur, kx, ky, px + dx, py + dy, off);
            GuidedRaw {
                dx: bx,
                dy: by,
                sad: best,
                around: [
                    if bx > -radius { at(bx - 1, by) } else { NONE },
                    if bx < radius { at(bx + 1, by) } else { NONE },
                    if by > -radius { at(bx, by - 1) } else { NONE },
                    if by < radius { at(bx, by + 1) } else { NONE },
                ],
                valid: true,
            }
        })
        .collect()
}

/// Parameters of `shaders/guided.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct GuidedParams {
    width: u32,
    height: u32,
    stride: u32,
    key_offset: u32,
    cur_offset: u32,
    points: u32,
    /// Search radius, level pixels (at most 8).
    radius: i32,
    _pad1: u32,
}

/// GPU guided matching between a stored key-frame pyramid and the current frame's pyramid.
pub struct GpuGuided {
    kernel: Kernel,
    /// Copy of the key frame's pyramid (same layout as the current one).
    key: StorageBuffer,
    params: StorageBuffer,
    points: StorageBuffer,
    result: StorageBuffer,
    readback: ReadbackBuffer,
    bind: wgpu::BindGroup,
    /// Most points per search.
    pub capacity: usize,
    layout: PyramidLayout,
    words: usize,
}

impl GpuGuided {
    /// `pyramid` is the buffer the current frame's pyramid is written to. Each search names its
    /// level; one search per submission (the parameters are written at queue time).
    pub fn new(
        ctx: &GpuContext,
        layout: &PyramidLayout,
        pyramid: &wgpu::Buffer,
        capacity: usize,
    ) -> Self {
        let kernel = ctx.kernel(crate::gpu::KernelId::Guided);
        let key = StorageBuffer::new(ctx, "key pyramid", layout.total_words);
        let params = StorageBuffer::params::<GuidedParams>(ctx, "guided params");
        let points = StorageBuffer::new(ctx, "guided points", 4 * capacity);
        let result = StorageBuffer::new(ctx, "guided result", 8 * capacity);
        let readback = ReadbackBuffer::new(ctx, "guided readback", (32 * capacity) as u64);
        let bind = kernel.bind(
            ctx,
            &[
                (0, &params.buffer),
                (1, &key.buffer),
                (2, pyramid),
                (3, &points.buffer),
                (4, &result.buffer),
            ],
        );
        Self {
            kernel,
            key,
            params,
            points,
            result,
            readback,
            bind,
            capacity,
            layout: layout.clone(),
            words: layout.total_words,
        }
    }

    /// Records a copy of the current pyramid as the new key frame's.
    pub fn store_key(&self, encoder: &mut wgpu::CommandEncoder, pyramid: &wgpu::Buffer) {
        encoder.copy_buffer_to_buffer(pyramid, 0, &self.key.buffer, 0, (self.words * 4) as u64);
    }

    /// Records the search for `points` (at most `capacity`); read with [`Self::read`] after
    /// submitting.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        points: &[GuidedPoint],
        level: usize,
        radius: i32,
    ) {
        assert!((1..=8).contains(&radius), "guided search radius 1..=8");
        let n = points.len().min(self.capacity);
        let l = self.layout.levels[level];
        self.params.write_params(
            ctx,
            &GuidedParams {
                width: l.width as u32,
                height: l.height as u32,
                stride: l.stride as u32,
                key_offset: l.offset as u32,
                cur_offset: l.offset as u32,
                points: n as u32,
                radius,
                _pad1: 0,
            },
        );
        let flat: Vec<i32> = points[..n]
            .iter()
            .flat_map(|p| [p.key.0, p.key.1, p.predicted.0, p.predicted.1])
            .collect();
        if n > 0 {
            self.points.write(ctx, &flat);
            self.kernel
                .dispatch(encoder, &self.bind, [crate::gpu::workgroups_for(n), 1, 1]);
            self.readback
                .copy_from(encoder, &self.result.buffer, (32 * n) as u64);
        }
    }

    /// Reads back the results of the last `n` points searched (after the submission).
    pub fn read(&self, ctx: &GpuContext, n: usize) -> Result<Vec<GuidedRaw>, GpuError> {
        let n = n.min(self.capacity);
        if n == 0 {
            return Ok(Vec::new());
        }
        let mut words = vec![0u32; 8 * n];
        self.readback.read_u32(ctx, &mut words)?;
        Ok(words.chunks_exact(8).map(GuidedRaw::from_words).collect())
    }

    /// Writes a sentinel into the result buffer (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.result
            .write(ctx, &vec![0xdead_beefu32; 8 * self.capacity]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn params_mirror_the_shader() {
        assert_mirrors_wgsl!(
            GuidedParams,
            include_str!("../../shaders/guided.wgsl"),
            [width, height, stride, key_offset, cur_offset, points, radius, _pad1]
        );
    }
}
