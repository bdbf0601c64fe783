//! Guided matching (`shaders/guided.wgsl`): where did the key frame's inlier points go in the
//! current frame? Each point's 7x7 template on a pyramid level is searched for within +-4 pixels
//! (of that level) of the position the interpolated homography predicts, by SAD, with a
//! sub-pixel parabola on the host. Cheap: a few hundred points, no features, no descriptors.
//! The CPU twin is in `guided/cpu.rs`.

mod cpu;

use cpu::gray_windows;
pub use cpu::guided_cpu;

use crate::features::pyramid::{pyramid_cpu, Pyramid, PyramidLayout};
use crate::features::GpuFeatures;
use crate::gpu::{Batch, GpuContext, GpuError, Kernel, ReadbackBuffer, StorageBuffer, Ticket};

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

/// One point to search (`PointRecord` in `shaders/guided.wgsl`, checked through naga): its
/// position in the key frame and its predicted position, level pixels.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct PointRecord {
    kx: i32,
    ky: i32,
    px: i32,
    py: i32,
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

    /// Records the search for `points` (at most `capacity`) into `batch`; the results come
    /// from its download ([`Self::unpack`] the words).
    pub fn encode(
        &self,
        ctx: &GpuContext,
        batch: &mut Batch,
        points: &[GuidedPoint],
        level: usize,
        radius: i32,
    ) -> Ticket {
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
        let records: Vec<PointRecord> = points[..n]
            .iter()
            .map(|p| PointRecord {
                kx: p.key.0,
                ky: p.key.1,
                px: p.predicted.0,
                py: p.predicted.1,
            })
            .collect();
        if n > 0 {
            self.points.write(ctx, &records);
            batch.dispatch(
                &self.kernel,
                &self.bind,
                [crate::gpu::workgroups_for(n), 1, 1],
            );
        }
        batch.download(&self.result.buffer, &self.readback, 8 * n)
    }

    /// The results of a search from its downloaded words.
    pub fn unpack(words: &[u32]) -> Vec<GuidedRaw> {
        words.chunks_exact(8).map(GuidedRaw::from_words).collect()
    }

    /// Searches `points` on `level` in one round trip (tests, tools).
    pub fn run(
        &self,
        ctx: &GpuContext,
        points: &[GuidedPoint],
        level: usize,
        radius: i32,
    ) -> Result<Vec<GuidedRaw>, GpuError> {
        let mut batch = Batch::on(ctx, "guided");
        let t = self.encode(ctx, &mut batch, points, level, radius);
        Ok(Self::unpack(&batch.take(t)?))
    }

    /// Writes a sentinel into the result buffer (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.result
            .write(ctx, &vec![0xdead_beefu32; 8 * self.capacity]);
    }
}

/// The guided search on the backend chosen once: the kernel over the GPU feature pipeline's
/// pyramid buffer (built on first use), or the CPU twin over CPU pyramids.
pub enum GuidedSearch {
    /// `shaders/guided.wgsl`.
    Gpu {
        /// The device.
        ctx: GpuContext,
        /// The wrapper, made once the feature pipeline (and its pyramid buffer) exists.
        kernel: Option<Box<GpuGuided>>,
    },
    /// [`guided_cpu`].
    Cpu,
}

impl GuidedSearch {
    /// The search on `compute`.
    pub fn new(compute: &crate::gpu::Compute) -> Self {
        match compute.gpu() {
            Some(ctx) => GuidedSearch::Gpu {
                ctx: ctx.clone(),
                kernel: None,
            },
            None => GuidedSearch::Cpu,
        }
    }

    /// On the GPU, builds the search over `features`' pyramid buffer the first time it exists.
    pub fn attach(&mut self, features: Option<&GpuFeatures>, max_points: usize) {
        if let (
            GuidedSearch::Gpu {
                ctx,
                kernel: k @ None,
            },
            Some(gf),
        ) = (self, features)
        {
            *k = Some(Box::new(GpuGuided::new(
                ctx,
                &gf.pyramid.layout,
                &gf.pyramid.buffer.buffer,
                max_points,
            )));
        }
    }

    /// Pyramid levels there are to search: the GPU pipeline's, else `cpu_levels`.
    pub fn levels(&self, features: Option<&GpuFeatures>, cpu_levels: usize) -> usize {
        match (self, features) {
            (GuidedSearch::Gpu { .. }, Some(gf)) => gf.pyramid.layout.levels.len(),
            _ => cpu_levels,
        }
    }

    /// Makes frame `rgba` the key frame: on the CPU its pyramid (`levels` levels) is returned
    /// for the key to keep; on the GPU it is built and copied into the search's key buffer.
    pub fn store_key(
        &self,
        features: Option<&GpuFeatures>,
        rgba: &[u32],
        (width, height): (usize, usize),
        levels: usize,
        built: Option<Pyramid>,
    ) -> Result<Option<Pyramid>, GpuError> {
        match (self, features) {
            (GuidedSearch::Cpu, _) => {
                // The pyramid the frame's features were found on, when it has the levels (the
                // first levels of a taller pyramid are the same images).
                let n = PyramidLayout::new(width, height, levels).levels.len();
                Ok(Some(match built {
                    Some(mut p) if p.levels.len() >= n => {
                        p.levels.truncate(n);
                        p
                    }
                    _ => pyramid_cpu(rgba, width, height, levels),
                }))
            }
            (
                GuidedSearch::Gpu {
                    ctx,
                    kernel: Some(g),
                },
                Some(gf),
            ) => {
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                gf.pyramid.encode(ctx, &mut enc, rgba);
                g.store_key(&mut enc, &gf.pyramid.buffer.buffer);
                ctx.submit(enc);
                Ok(None)
            }
            _ => Err(GpuError::Internal(
                "FHE key pyramid before the GPU search exists",
            )),
        }
    }

    /// The search for `pts` on level `level` of frame `rgba` against the key (its CPU pyramid
    /// `key`, on the CPU backend). `cur` is the current frame's pyramid, built on first use.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &self,
        features: Option<&GpuFeatures>,
        key: Option<&Pyramid>,
        rgba: &[u32],
        (width, height, levels): (usize, usize, usize),
        pts: &[GuidedPoint],
        level: usize,
        radius: i32,
        cur: &mut Option<Pyramid>,
    ) -> Result<Vec<GuidedRaw>, GpuError> {
        match (self, features) {
            (GuidedSearch::Cpu, _) => {
                let kp = key.ok_or(GpuError::Internal("CPU key pyramid missing"))?;
                if level == 0 && cur.is_none() {
                    // The full-resolution search reads only the windows around the points:
                    // their gray pixels alone are computed (the same values as the pyramid's).
                    let gray = gray_windows(rgba, (width, height), pts, radius);
                    return Ok(guided_cpu(&kp.levels[0], &gray, pts, radius));
                }
                let cur = cur.get_or_insert_with(|| pyramid_cpu(rgba, width, height, levels));
                Ok(guided_cpu(
                    &kp.levels[level],
                    &cur.levels[level],
                    pts,
                    radius,
                ))
            }
            (
                GuidedSearch::Gpu {
                    ctx,
                    kernel: Some(g),
                },
                Some(gf),
            ) => {
                let mut batch = Batch::on(ctx, "guided");
                if cur.is_none() {
                    gf.pyramid.encode(ctx, batch.encoder(), rgba);
                    // Marks this frame's pyramid as uploaded (no CPU copy on the GPU path).
                    *cur = Some(Pyramid { levels: Vec::new() });
                }
                let t = g.encode(ctx, &mut batch, pts, level, radius);
                Ok(GpuGuided::unpack(&batch.take(t)?))
            }
            _ => Err(GpuError::Internal(
                "FHE guided search before the GPU search exists",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn point_records_mirror_the_shader() {
        crate::gpu::layout::assert_struct_mirrors_wgsl!(
            PointRecord,
            "PointRecord",
            include_str!("../../shaders/guided.wgsl"),
            [kx, ky, px, py]
        );
    }

    #[test]
    fn params_mirror_the_shader() {
        assert_mirrors_wgsl!(
            GuidedParams,
            include_str!("../../shaders/guided.wgsl"),
            [width, height, stride, key_offset, cur_offset, points, radius, _pad1]
        );
    }
}
