//! HMF, the homographic matching filter (`shaders/hmf.wgsl`): the pairwise matrix of
//! (IoU(H(s->t) B_track, B_det) + IoU(H(t->s) B_det, B_track)) / 2 for tracks last seen in frame s
//! and detections of frame t, with exact quadrilateral-box IoU. The CPU twin uses f32 in the same
//! order of operations as the kernel.

use crate::geometry::Homography;
use crate::gpu::{GpuContext, GpuError, Kernel, KernelId, ReadbackBuffer, StorageBuffer};

pub use crate::geometry::Ltrb;

/// One track's input: its box in its own frame and the homographies to and from the current.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackInput {
    /// The track's box in its own frame s.
    pub bbox: Ltrb,
    /// H(s -> t), row-major.
    pub fwd: [f32; 9],
    /// H(t -> s), row-major.
    pub bwd: [f32; 9],
}

impl TrackInput {
    /// A track with box `bbox` in frame s and `fwd` = H(s -> t) (its inverse is computed here).
    pub fn new(bbox: Ltrb, fwd: &Homography) -> Self {
        let inv = fwd.inverse().unwrap_or_else(Homography::identity);
        let f = fwd.normalized().to_row_major().map(|v| v as f32);
        let b = inv.to_row_major().map(|v| v as f32);
        Self {
            bbox,
            fwd: f,
            bwd: b,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Quad {
    p: [(f32, f32); 4],
    ok: bool,
}

fn cross2(o: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

fn finite(v: (f32, f32)) -> bool {
    v.0.abs() < 1e30 && v.1.abs() < 1e30
}

/// Projects a box's corners (l,t), (r,t), (r,b), (l,b). Not `ok` when a corner is at or behind
/// the horizon, non-finite, or the quad is not convex with the box's orientation.
fn project_box(h: &[f32; 9], b: &Ltrb) -> Quad {
    let corners = [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])];
    let mut q = Quad {
        p: [(0.0, 0.0); 4],
        ok: true,
    };
    let mut ws = [0f32; 4];
    let mut uv = [(0f32, 0f32); 4];
    for (k, (x, y)) in corners.iter().enumerate() {
        let u = h[0] * x + h[1] * y + h[2];
        let v = h[3] * x + h[4] * y + h[5];
        let w = h[6] * x + h[7] * y + h[8];
        ws[k] = w;
        uv[k] = (u, v);
    }
    if !ws.iter().all(|&w| w > 1e-6) {
        q.ok = false;
        return q;
    }
    for k in 0..4 {
        q.p[k] = (uv[k].0 / ws[k], uv[k].1 / ws[k]);
    }
    q.ok = q.p.iter().all(|&v| finite(v))
        && cross2(q.p[0], q.p[1], q.p[2]) > 0.0
        && cross2(q.p[1], q.p[2], q.p[3]) > 0.0
        && cross2(q.p[2], q.p[3], q.p[0]) > 0.0
        && cross2(q.p[3], q.p[0], q.p[1]) > 0.0;
    q
}

fn shoelace4(q: &Quad) -> f32 {
    let p = &q.p;
    0.5 * ((p[0].0 * p[1].1 - p[1].0 * p[0].1)
        + (p[1].0 * p[2].1 - p[2].0 * p[1].1)
        + (p[2].0 * p[3].1 - p[3].0 * p[2].1)
        + (p[3].0 * p[0].1 - p[0].0 * p[3].1))
}

fn inside(v: (f32, f32), k: usize, b: &Ltrb) -> f32 {
    match k {
        0 => v.0 - b[0],
        1 => b[2] - v.0,
        2 => v.1 - b[1],
        _ => b[3] - v.1,
    }
}

fn clipped_area(q: &Quad, b: &Ltrb) -> f32 {
    let mut poly: Vec<(f32, f32)> = q.p.to_vec();
    for k in 0..4 {
        let mut next = Vec::with_capacity(8);
        let n = poly.len();
        for i in 0..n {
            let a = poly[i];
            let c = poly[(i + 1) % n];
            let da = inside(a, k, b);
            let dc = inside(c, k, b);
            if da >= 0.0 && next.len() < 8 {
                next.push(a);
            }
            if (da >= 0.0) != (dc >= 0.0) && next.len() < 8 {
                let s = da / (da - dc);
                next.push((a.0 + (c.0 - a.0) * s, a.1 + (c.1 - a.1) * s));
            }
        }
        poly = next;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let n = poly.len();
    let mut area = 0.0f32;
    for i in 0..n {
        let (a, c) = (poly[i], poly[(i + 1) % n]);
        area += a.0 * c.1 - c.0 * a.1;
    }
    (0.5 * area).max(0.0)
}

/// Exact IoU of a projected quad with an axis-aligned box (0 for a degenerate projection).
fn quad_iou(q: &Quad, b: &Ltrb) -> f32 {
    if !q.ok {
        return 0.0;
    }
    // Most pairs are far apart: no overlap of the bounding boxes, no clipping needed.
    let lo = q.p.iter().fold((f32::INFINITY, f32::INFINITY), |a, p| {
        (a.0.min(p.0), a.1.min(p.1))
    });
    let hi =
        q.p.iter()
            .fold((f32::NEG_INFINITY, f32::NEG_INFINITY), |a, p| {
                (a.0.max(p.0), a.1.max(p.1))
            });
    if hi.0 <= b[0] || hi.1 <= b[1] || lo.0 >= b[2] || lo.1 >= b[3] {
        return 0.0;
    }
    let inter = clipped_area(q, b);
    let uni = shoelace4(q) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if !(uni > 0.0) {
        return 0.0;
    }
    (inter / uni).clamp(0.0, 1.0)
}

/// HMF of one pair.
pub fn hmf_pair(t: &TrackInput, d: &Ltrb) -> f32 {
    let fwd = project_box(&t.fwd, &t.bbox);
    let bwd = project_box(&t.bwd, d);
    0.5 * (quad_iou(&fwd, d) + quad_iou(&bwd, &t.bbox))
}

/// CPU twin of `hmf.wgsl`: tracks x detections, row-major.
pub fn hmf_matrix_cpu(tracks: &[TrackInput], dets: &[Ltrb]) -> Vec<f32> {
    let mut out = Vec::with_capacity(tracks.len() * dets.len());
    for t in tracks {
        for d in dets {
            out.push(hmf_pair(t, d));
        }
    }
    out
}

/// CPU twin of `hmf.wgsl`'s `pairs_main`: HMF of each (track, detection) pair.
pub fn hmf_pairs_cpu(tracks: &[TrackInput], dets: &[Ltrb], pairs: &[(u32, u32)]) -> Vec<f32> {
    use rayon::prelude::*;
    // Pairs are independent: data-parallel, the same values as one at a time.
    pairs
        .par_iter()
        .map(|&(i, j)| hmf_pair(&tracks[i as usize], &dets[j as usize]))
        .collect()
}

/// Plain IoU of two axis-aligned boxes (the `--no-hmf` ablation).
pub fn iou(a: &Ltrb, b: &Ltrb) -> f32 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if uni > 0.0 {
        inter / uni
    } else {
        0.0
    }
}

/// Side of the square workgroup of `shaders/hmf.wgsl` (its `TILE`): detections x tracks.
pub const TILE: u32 = 16;

/// Parameters of `shaders/hmf.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct HmfParams {
    tracks: u32,
    dets: u32,
    /// Chunking: this dispatch covers tracks `first_track .. first_track + rows`.
    first_track: u32,
    rows: u32,
}

/// The kernel's inputs: per track 22 floats (box, H(s -> t), H(t -> s)), per detection 4.
fn flatten(tracks: &[TrackInput], dets: &[Ltrb]) -> (Vec<f32>, Vec<f32>) {
    let mut flat_t: Vec<f32> = Vec::with_capacity(22 * tracks.len());
    for t in tracks {
        flat_t.extend_from_slice(&t.bbox);
        flat_t.extend_from_slice(&t.fwd);
        flat_t.extend_from_slice(&t.bwd);
    }
    let flat_d: Vec<f32> = dets.iter().flat_map(|d| d.iter().copied()).collect();
    (flat_t, flat_d)
}

/// The GPU HMF with buffers that grow as needed and are reused across frames.
pub struct GpuHmf {
    kernel: Kernel,
    params: StorageBuffer,
    tracks: StorageBuffer,
    dets: StorageBuffer,
    out: StorageBuffer,
    readback: ReadbackBuffer,
    bind: wgpu::BindGroup,
    cap: (usize, usize),
    /// Largest number of matrix entries one dispatch may write (storage binding limit).
    max_entries: usize,
}

impl GpuHmf {
    /// Buffers for 256 tracks x 256 detections (they grow as needed).
    pub fn new(ctx: &GpuContext) -> Self {
        Self::with_capacity(ctx, 256, 256)
    }

    fn with_capacity(ctx: &GpuContext, nt: usize, nd: usize) -> Self {
        let kernel = ctx.kernel(KernelId::Hmf);
        let max_entries = (ctx.limits.max_storage_buffer_binding_size as usize / 4).min(1 << 24);
        let rows = nt.min((max_entries / nd.max(1)).max(1));
        let params = StorageBuffer::params::<HmfParams>(ctx, "hmf params");
        let tracks = StorageBuffer::new(ctx, "hmf tracks", 22 * nt);
        let dets = StorageBuffer::new(ctx, "hmf dets", 4 * nd);
        let out = StorageBuffer::new(ctx, "hmf out", rows * nd);
        let readback = ReadbackBuffer::new(ctx, "hmf readback", (4 * rows * nd) as u64);
        let bind = kernel.bind(
            ctx,
            &[
                (0, &params.buffer),
                (1, &tracks.buffer),
                (2, &dets.buffer),
                (3, &out.buffer),
            ],
        );
        Self {
            kernel,
            params,
            tracks,
            dets,
            out,
            readback,
            bind,
            cap: (nt, nd),
            max_entries,
        }
    }

    /// The tracks x detections HMF matrix, row-major. Large matrices are done in chunks of
    /// track rows so no binding exceeds the device limit.
    pub fn compute(
        &mut self,
        ctx: &GpuContext,
        tracks: &[TrackInput],
        dets: &[Ltrb],
    ) -> Result<Vec<f32>, GpuError> {
        let (nt, nd) = (tracks.len(), dets.len());
        if nt == 0 || nd == 0 {
            return Ok(Vec::new());
        }
        if nt > self.cap.0 || nd > self.cap.1 {
            *self = Self::with_capacity(
                ctx,
                nt.max(self.cap.0).next_power_of_two(),
                nd.max(self.cap.1).next_power_of_two(),
            );
        }
        let (flat_t, flat_d) = flatten(tracks, dets);
        self.tracks.write(ctx, &flat_t);
        self.dets.write(ctx, &flat_d);
        let rows_per = (self.max_entries / nd)
            .max(1)
            .min(self.out.words / nd)
            .max(1);
        let mut out = Vec::with_capacity(nt * nd);
        let mut first = 0;
        while first < nt {
            let rows = rows_per.min(nt - first);
            self.params.write_params(
                ctx,
                &HmfParams {
                    tracks: nt as u32,
                    dets: nd as u32,
                    first_track: first as u32,
                    rows: rows as u32,
                },
            );
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("hmf") });
            self.kernel.dispatch(
                &mut enc,
                &self.bind,
                [
                    nd.div_ceil(TILE as usize) as u32,
                    rows.div_ceil(TILE as usize) as u32,
                    1,
                ],
            );
            self.readback
                .copy_from(&mut enc, &self.out.buffer, (4 * rows * nd) as u64);
            ctx.submit(enc);
            let mut words = vec![0u32; rows * nd];
            self.readback.read_u32(ctx, &mut words)?;
            out.extend(words.iter().map(|&w| f32::from_bits(w)));
            first += rows;
        }
        Ok(out)
    }

    /// Caps the entries per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.max(1);
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.out
            .write(ctx, &vec![f32::NAN.to_bits(); self.out.words]);
    }
}

/// The GPU HMF over a list of candidate pairs (the sparse association): one invocation per
/// pair, buffers growing as needed, chunked so no binding exceeds the device limit.
pub struct GpuHmfPairs {
    kernel: Kernel,
    params: StorageBuffer,
    tracks: StorageBuffer,
    dets: StorageBuffer,
    pairs: StorageBuffer,
    out: StorageBuffer,
    readback: ReadbackBuffer,
    bind: wgpu::BindGroup,
    /// Capacity: tracks, detections, pairs.
    cap: (usize, usize, usize),
    /// Largest number of pairs one dispatch writes.
    max_entries: usize,
}

impl GpuHmfPairs {
    /// Buffers for 256 tracks, 256 detections and 4096 pairs (they grow as needed).
    pub fn new(ctx: &GpuContext) -> Self {
        Self::with_capacity(ctx, 256, 256, 4096)
    }

    fn with_capacity(ctx: &GpuContext, nt: usize, nd: usize, np: usize) -> Self {
        let kernel = ctx.kernel(KernelId::HmfPairs);
        let max_entries = (ctx.limits.max_storage_buffer_binding_size as usize / 8).min(1 << 24);
        let chunk = np.min(max_entries);
        let params = StorageBuffer::params::<HmfParams>(ctx, "hmf pairs params");
        let tracks = StorageBuffer::new(ctx, "hmf pairs tracks", 22 * nt);
        let dets = StorageBuffer::new(ctx, "hmf pairs dets", 4 * nd);
        let pairs = StorageBuffer::new(ctx, "hmf pairs", 2 * np);
        let out = StorageBuffer::new(ctx, "hmf pairs out", chunk);
        let readback = ReadbackBuffer::new(ctx, "hmf pairs readback", (4 * chunk) as u64);
        let bind = kernel.bind(
            ctx,
            &[
                (0, &params.buffer),
                (1, &tracks.buffer),
                (2, &dets.buffer),
                (3, &out.buffer),
                (4, &pairs.buffer),
            ],
        );
        Self {
            kernel,
            params,
            tracks,
            dets,
            pairs,
            out,
            readback,
            bind,
            cap: (nt, nd, np),
            max_entries: chunk.max(1),
        }
    }

    /// HMF of every (track, detection) pair, in order.
    pub fn compute(
        &mut self,
        ctx: &GpuContext,
        tracks: &[TrackInput],
        dets: &[Ltrb],
        pairs: &[(u32, u32)],
    ) -> Result<Vec<f32>, GpuError> {
        let (nt, nd, np) = (tracks.len(), dets.len(), pairs.len());
        if np == 0 || nt == 0 || nd == 0 {
            return Ok(vec![0.0; np]);
        }
        if nt > self.cap.0 || nd > self.cap.1 || np > self.cap.2 {
            *self = Self::with_capacity(
                ctx,
                nt.max(self.cap.0).next_power_of_two(),
                nd.max(self.cap.1).next_power_of_two(),
                np.max(self.cap.2).next_power_of_two(),
            );
        }
        let (flat_t, flat_d) = flatten(tracks, dets);
        let flat_p: Vec<u32> = pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
        self.tracks.write(ctx, &flat_t);
        self.dets.write(ctx, &flat_d);
        self.pairs.write(ctx, &flat_p);
        let mut out = Vec::with_capacity(np);
        let mut first = 0;
        while first < np {
            let n = self.max_entries.min(np - first);
            self.params.write_params(
                ctx,
                &HmfParams {
                    tracks: nt as u32,
                    dets: nd as u32,
                    first_track: first as u32,
                    rows: n as u32,
                },
            );
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("hmf pairs"),
                });
            self.kernel
                .dispatch(&mut enc, &self.bind, [crate::gpu::workgroups_for(n), 1, 1]);
            self.readback
                .copy_from(&mut enc, &self.out.buffer, (4 * n) as u64);
            ctx.submit(enc);
            let mut words = vec![0u32; n];
            self.readback.read_u32(ctx, &mut words)?;
            out.extend(words.iter().map(|&w| f32::from_bits(w)));
            first += n;
        }
        Ok(out)
    }

    /// Caps the pairs per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.clamp(1, self.cap.2.min(self.out.words));
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.out
            .write(ctx, &vec![f32::NAN.to_bits(); self.out.words]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn params_mirror_the_shader() {
        assert_mirrors_wgsl!(
            HmfParams,
            include_str!("../../shaders/hmf.wgsl"),
            [tracks, dets, first_track, rows]
        );
        let src = include_str!("../../shaders/hmf.wgsl");
        assert!(src.contains(&format!("const TILE: u32 = {TILE}u;")));
    }
}
