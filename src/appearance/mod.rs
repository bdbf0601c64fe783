//! VCIL, view-centric identity without training: a view-rectified appearance descriptor per
//! detection (`shaders/appearance.wgsl` and its CPU twin here) and per-track view slots with
//! softmax attention ([`slots`]). External embeddings from a user's own ReID model can replace
//! the built-in descriptor ([`embeddings`]).

pub mod embeddings;
pub mod slots;

use crate::geometry::Ltrb;
use crate::gpu::{
    Batch, GpuContext, GpuError, Kernel, KernelId, Pending, ReadbackBuffer, StorageBuffer,
};

/// Length of the built-in descriptor.
pub const DIM: usize = 56;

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

/// CPU twin of `appearance.wgsl`: the descriptor of one box in a frame (packed RGBA), with the
/// camera's accumulated rotation `theta` undone.
///
/// The colour bins are computed in integers: the kernel's f32 opponent values
/// (r - g + 255) / 2, (r + g - 2b + 510) / 4 and (r + g + b) / 3 divided by 32 and truncated
/// are exactly the integer quotients below (the first two are exact in f32; the third's
/// rounding is far smaller than its distance to the next multiple of 32), and counts of 1.0
/// are exact integers. The gradient bins keep the kernel's f32 arithmetic and order.
pub fn describe_cpu(rgba: &[u32], width: usize, height: usize, b: &Ltrb, theta: f32) -> [f32; DIM] {
    let (cos_t, sin_t) = (theta.cos(), theta.sin());
    let mut counts = [0u32; 48];
    let mut out = [0f32; DIM];
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    let ax = (cos_t, -sin_t);
    let ay = (sin_t, cos_t);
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
    for (o, &c) in out.iter_mut().zip(&counts) {
        *o = c as f32;
    }
    let n: f32 = out.iter().map(|v| v * v).sum();
    let inv = if n > 0.0 { 1.0 / n.sqrt() } else { 0.0 };
    for v in out.iter_mut() {
        *v *= inv;
    }
    out
}

/// The axis-aligned pixel region (x0, y0, width, height) every sample of a box's descriptor
/// falls in, clipped to the frame (never empty).
pub fn sample_region(b: &Ltrb, theta: f32, width: usize, height: usize) -> [u32; 4] {
    let (c, s) = (theta.cos().abs(), theta.sin().abs());
    let (w, h) = ((b[2] - b[0]).abs(), (b[3] - b[1]).abs());
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    // Samples reach 0.4 of the box along the rotated axes, gradients one pixel further.
    let ex = 0.4 * (w * c + h * s) + 3.0;
    let ey = 0.4 * (w * s + h * c) + 3.0;
    let clampx = |v: f32| v.clamp(0.0, (width - 1) as f32) as u32;
    let clampy = |v: f32| v.clamp(0.0, (height - 1) as f32) as u32;
    let (x0, x1) = (clampx((cx - ex).floor()), clampx((cx + ex).ceil()));
    let (y0, y1) = (clampy((cy - ey).floor()), clampy((cy + ey).ceil()));
    [x0, y0, x1 - x0 + 1, y1 - y0 + 1]
}

/// Parameters of `shaders/appearance.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct AppearanceParams {
    width: u32,
    height: u32,
    count: u32,
    _pad: u32,
    /// Cosine and sine of the sampling rotation.
    cos_t: f32,
    sin_t: f32,
    _pad1: f32,
    _pad2: f32,
}

/// GPU descriptors of all detections of a frame in one dispatch; only the pixels around the
/// boxes are uploaded. Buffers grow in place (the kernel is the registry's, never recompiled).
pub struct GpuAppearance {
    kernel: Kernel,
    params: StorageBuffer,
    crops: StorageBuffer,
    boxes: StorageBuffer,
    out: StorageBuffer,
    regions: StorageBuffer,
    readback: ReadbackBuffer,
    bind: wgpu::BindGroup,
    /// Host staging of the last frame's regions and crops, reused (no allocation per frame).
    staged_regions: Vec<u32>,
    staged_crops: Vec<u32>,
}

/// The CPU twin over every box of a frame: boxes are independent, so in parallel, with the
/// same result as one at a time.
fn describe_all_cpu(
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
        .map(|&i| describe_cpu(rgba, width, height, &boxes[i], theta))
        .collect();
    let mut out = vec![[0f32; DIM]; boxes.len()];
    for (&i, d) in order.iter().zip(described) {
        out[i] = d;
    }
    out
}

impl GpuAppearance {
    /// Buffers for up to `cap` detections per frame (they grow as needed).
    pub fn new(ctx: &GpuContext, _width: usize, _height: usize, cap: usize) -> Self {
        let kernel = ctx.kernel(KernelId::Appearance);
        let params = StorageBuffer::params::<AppearanceParams>(ctx, "appearance params");
        let crops = StorageBuffer::new(ctx, "appearance crops", 1 << 18);
        let boxes = StorageBuffer::new(ctx, "appearance boxes", 4 * cap);
        let out = StorageBuffer::new(ctx, "appearance out", DIM * cap);
        let regions = StorageBuffer::new(ctx, "appearance regions", 5 * cap);
        let readback = ReadbackBuffer::new(ctx, "appearance readback", (4 * DIM * cap) as u64);
        let bind = Self::bind(ctx, &kernel, [&params, &crops, &boxes, &out, &regions]);
        Self {
            kernel,
            params,
            crops,
            boxes,
            out,
            regions,
            readback,
            bind,
            staged_regions: Vec::new(),
            staged_crops: Vec::new(),
        }
    }

    fn bind(ctx: &GpuContext, kernel: &Kernel, b: [&StorageBuffer; 5]) -> wgpu::BindGroup {
        kernel.bind(
            ctx,
            &[
                (0, &b[0].buffer),
                (1, &b[1].buffer),
                (2, &b[2].buffer),
                (3, &b[3].buffer),
                (4, &b[4].buffer),
            ],
        )
    }

    /// Descriptors of `boxes` in the frame `rgba` (`width * height` packed pixels).
    pub fn describe(
        &mut self,
        ctx: &GpuContext,
        rgba: &[u32],
        width: usize,
        height: usize,
        boxes: &[Ltrb],
        theta: f32,
    ) -> Result<Vec<[f32; DIM]>, GpuError> {
        let mut batch = Batch::on(ctx, "appearance");
        let p = self.encode(&mut batch, rgba, width, height, boxes, theta)?;
        Ok(match p {
            Pending::Ready(v) => v,
            Pending::Gpu(t, _) => unpack(&batch.take(t)?),
        })
    }

    /// Records the descriptors of `boxes` into `batch`: the crops are uploaded now, the
    /// descriptors come with the batch's one readback.
    pub fn encode(
        &mut self,
        batch: &mut Batch,
        rgba: &[u32],
        width: usize,
        height: usize,
        boxes: &[Ltrb],
        theta: f32,
    ) -> Result<Pending<Vec<[f32; DIM]>>, GpuError> {
        let ctx = &batch
            .gpu()
            .ok_or(GpuError::Internal("GPU appearance on a CPU batch"))?
            .clone();
        if boxes.is_empty() {
            return Ok(Pending::Ready(Vec::new()));
        }
        let (regions, crops) = (&mut self.staged_regions, &mut self.staged_crops);
        regions.clear();
        crops.clear();
        for b in boxes {
            let r = sample_region(b, theta, width, height);
            regions.extend_from_slice(&[r[0], r[1], r[2], r[3], crops.len() as u32]);
            for y in r[1]..r[1] + r[3] {
                let row = y as usize * width;
                crops.extend_from_slice(&rgba[row + r[0] as usize..row + (r[0] + r[2]) as usize]);
            }
        }
        // Crops of huge boxes beyond what this GPU can bind: the CPU twin, same results.
        if !ctx.fits(4 * crops.len().max(DIM * boxes.len())) {
            return Ok(Pending::Ready(describe_all_cpu(
                rgba, width, height, boxes, theta,
            )));
        }
        let n = boxes.len();
        let grown = self.crops.ensure(ctx, crops.len())
            | self.boxes.ensure(ctx, 4 * n)
            | self.out.ensure(ctx, DIM * n)
            | self.regions.ensure(ctx, 5 * n);
        self.readback.ensure(ctx, (4 * DIM * n) as u64);
        if grown {
            let b = [
                &self.params,
                &self.crops,
                &self.boxes,
                &self.out,
                &self.regions,
            ];
            self.bind = Self::bind(ctx, &self.kernel, b);
        }
        self.params.write_params(
            ctx,
            &AppearanceParams {
                width: width as u32,
                height: height as u32,
                count: boxes.len() as u32,
                _pad: 0,
                cos_t: theta.cos(),
                sin_t: theta.sin(),
                _pad1: 0.0,
                _pad2: 0.0,
            },
        );
        self.crops.write(ctx, &self.staged_crops);
        self.regions.write(ctx, &self.staged_regions);
        self.boxes.write(ctx, boxes);
        batch.dispatch(
            &self.kernel,
            &self.bind,
            [crate::gpu::workgroups_for(boxes.len()), 1, 1],
        );
        let ticket = batch.download(&self.out.buffer, &self.readback, DIM * boxes.len());
        Ok(Pending::Gpu(ticket, boxes.len()))
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.out
            .write(ctx, &vec![f32::NAN.to_bits(); self.out.words]);
    }
}

/// The camera's rotation (radians, content rotating counter-clockwise in image coordinates) and
/// log zoom in one frame-to-frame homography, from its Jacobian at the image centre.
pub fn view_change(h: &crate::geometry::Homography, width: usize, height: usize) -> (f32, f32) {
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let (Some(c), Some(px), Some(py)) = (
        h.apply(cx, cy),
        h.apply(cx + 1.0, cy),
        h.apply(cx, cy + 1.0),
    ) else {
        return (0.0, 0.0);
    };
    let (j00, j10) = (px.0 - c.0, px.1 - c.1);
    let (j01, j11) = (py.0 - c.0, py.1 - c.1);
    let rot = (j10 - j01).atan2(j00 + j11);
    let det = (j00 * j11 - j01 * j10).abs().max(1e-12);
    (rot as f32, (0.5 * det.ln()) as f32)
}

/// Descriptors from the words of the kernel's output.
fn unpack(words: &[u32]) -> Vec<[f32; DIM]> {
    words
        .chunks_exact(DIM)
        .map(|c| std::array::from_fn(|k| f32::from_bits(c[k])))
        .collect()
}

/// Descriptors for a frame's detections on the backend chosen once: the GPU kernel or the CPU
/// twin. Stage code records into a [`Batch`] and reads after it ran, on either backend.
pub enum Describer {
    /// The GPU kernel, built on first use.
    Gpu(Option<Box<GpuAppearance>>),
    /// The CPU twin.
    Cpu,
}

impl Describer {
    /// The describer for `compute`.
    pub fn new(compute: &crate::gpu::Compute) -> Self {
        match compute.gpu() {
            Some(_) => Describer::Gpu(None),
            None => Describer::Cpu,
        }
    }

    /// Descriptors of `boxes` (`view_rotation` is the camera's accumulated rotation): computed
    /// now on the CPU, recorded into `batch` on the GPU; [`Self::finish`] gives them.
    pub fn begin(
        &mut self,
        batch: &mut Batch,
        rgba: &[u32],
        width: usize,
        height: usize,
        boxes: &[Ltrb],
        view_rotation: f32,
    ) -> Result<Pending<Vec<Vec<f32>>>, GpuError> {
        // Undo the rotation: sample along the reference view's axes.
        let theta = -view_rotation;
        match (self, batch.gpu().cloned()) {
            (Describer::Gpu(g), Some(ctx)) => {
                let g =
                    g.get_or_insert_with(|| Box::new(GpuAppearance::new(&ctx, width, height, 256)));
                Ok(match g.encode(batch, rgba, width, height, boxes, theta)? {
                    Pending::Ready(v) => Pending::Ready(v.iter().map(|d| d.to_vec()).collect()),
                    Pending::Gpu(t, n) => Pending::Gpu(t, n),
                })
            }
            _ => Ok(Pending::Ready(
                describe_all_cpu(rgba, width, height, boxes, theta)
                    .iter()
                    .map(|d| d.to_vec())
                    .collect(),
            )),
        }
    }

    /// The descriptors of a [`Self::begin`] (running `batch` if it has not run).
    pub fn finish(batch: &mut Batch, p: Pending<Vec<Vec<f32>>>) -> Result<Vec<Vec<f32>>, GpuError> {
        match p {
            Pending::Ready(v) => Ok(v),
            Pending::Gpu(t, _) => Ok(unpack(&batch.take(t)?)
                .into_iter()
                .map(|d| d.to_vec())
                .collect()),
        }
    }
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

    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn params_mirror_the_shader() {
        assert_mirrors_wgsl!(
            AppearanceParams,
            include_str!("../../shaders/appearance.wgsl"),
            [width, height, count, _pad, cos_t, sin_t, _pad1, _pad2]
        );
    }
}
