//! VCIL, view-centric identity without training: a view-rectified appearance descriptor per
//! detection (`shaders/appearance.wgsl`, its CPU twin in `describe.rs`) and per-track view slots with
//! softmax attention ([`slots`]). External embeddings from a user's own ReID model can replace
//! the built-in descriptor ([`embeddings`]); [`contrast`] says when a frame is too dark or flat
//! to describe.

pub mod contrast;
mod describe;
mod describe_rows;
pub mod embeddings;
pub mod slots;

use describe::describe_all_cpu;
pub use describe::describe_cpu;
pub use describe_rows::describe_cpu_by_rows;

use crate::geometry::Ltrb;
use crate::gpu::{
    Batch, GpuContext, GpuError, Kernel, KernelId, Pending, ReadbackBuffer, StorageBuffer,
};

/// Length of the built-in descriptor.
pub const DIM: usize = 56;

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
