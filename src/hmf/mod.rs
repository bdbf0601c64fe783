//! HMF, the homographic matching filter (`shaders/hmf.wgsl`): the pairwise matrix of
//! (IoU(H(s->t) B_track, B_det) + IoU(H(t->s) B_det, B_track)) / 2 for tracks last seen in frame s
//! and detections of frame t, with exact quadrilateral-box IoU. The CPU twin uses f32 in the same
//! order of operations as the kernel.

use crate::geometry::Homography;
use crate::gpu::{
    Batch, GpuContext, GpuError, Kernel, KernelId, Pending, ReadbackBuffer, StorageBuffer,
};

pub use crate::geometry::Ltrb;

/// One track's input: its box in its own frame and the homographies to and from the current.
/// Also the kernel's per-track record (`TrackRecord` in `shaders/hmf.wgsl`, checked field by
/// field through naga), uploaded as it is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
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

/// Buffers shared by both HMF wrappers: the track records and detection boxes of one call, a
/// params slot per chunk, the chunk output and one readback for the whole call.
struct HmfBuffers {
    params: StorageBuffer,
    tracks: StorageBuffer,
    dets: StorageBuffer,
    out: StorageBuffer,
    readback: ReadbackBuffer,
    /// Bytes between params slots (the uniform offset alignment).
    slot_bytes: u64,
}

impl HmfBuffers {
    fn new(ctx: &GpuContext, label: &'static str, nt: usize, nd: usize, out: usize) -> Self {
        let slot_bytes = StorageBuffer::params_slot_bytes::<HmfParams>(ctx);
        Self {
            params: StorageBuffer::uniform(ctx, label, slot_bytes as usize / 4),
            tracks: StorageBuffer::new(ctx, label, 22 * nt),
            dets: StorageBuffer::new(ctx, label, 4 * nd),
            out: StorageBuffer::new(ctx, label, out),
            readback: ReadbackBuffer::new(ctx, label, (4 * out) as u64),
            slot_bytes,
        }
    }

    /// Room for `nt` tracks, `nd` detections, `chunks` params slots and `total` output words;
    /// true when a bound buffer was replaced (the bind groups must be rebuilt).
    fn ensure(&mut self, ctx: &GpuContext, nt: usize, nd: usize, chunks: usize) -> bool {
        let a = self.tracks.ensure(ctx, 22 * nt);
        let b = self.dets.ensure(ctx, 4 * nd);
        let c = self
            .params
            .ensure(ctx, chunks * self.slot_bytes as usize / 4);
        a | b | c
    }

    /// Uploads the records.
    fn upload(&self, ctx: &GpuContext, tracks: &[TrackInput], dets: &[Ltrb]) {
        self.tracks.write(ctx, tracks);
        self.dets.write(ctx, dets);
    }

    /// Records chunk `k` (params in slot `k`, dispatch, copy of `words` output words into the
    /// readback at word `at`), with the bind group of slot `k`.
    #[allow(clippy::too_many_arguments)]
    fn record_chunk(
        &self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        kernel: &Kernel,
        bind: &wgpu::BindGroup,
        k: usize,
        params: HmfParams,
        workgroups: [u32; 3],
        words: usize,
        at: usize,
    ) {
        self.params
            .write_params_slot(ctx, k, self.slot_bytes, &params);
        kernel.dispatch(enc, bind, workgroups);
        self.readback
            .copy_from_at(enc, &self.out.buffer, (4 * words) as u64, (4 * at) as u64);
    }
}

/// The HMF values of a [`GpuHmf::encode`] or [`GpuHmfPairs::encode`], after `batch` ran (it
/// runs here if it has not).
pub fn finish(batch: &mut Batch, p: Pending<Vec<f32>>) -> Result<Vec<f32>, GpuError> {
    match p {
        Pending::Ready(v) => Ok(v),
        Pending::Gpu(ticket, _) => Ok(batch
            .take(ticket)?
            .into_iter()
            .map(f32::from_bits)
            .collect()),
    }
}

/// Bind groups, one per params slot, rebuilt when a buffer is replaced.
fn bind_slots(
    ctx: &GpuContext,
    kernel: &Kernel,
    b: &HmfBuffers,
    pairs: Option<&StorageBuffer>,
    slots: usize,
) -> Vec<wgpu::BindGroup> {
    (0..slots)
        .map(|k| {
            let mut whole = vec![
                (1, &b.tracks.buffer),
                (2, &b.dets.buffer),
                (3, &b.out.buffer),
            ];
            if let Some(p) = pairs {
                whole.push((4, &p.buffer));
            }
            kernel.bind_with_slot(
                ctx,
                &whole,
                (0, &b.params.buffer, k as u64 * b.slot_bytes),
                std::mem::size_of::<HmfParams>() as u64,
            )
        })
        .collect()
}

/// Chunks of `total` output entries, `per` at a time: (first, count).
fn chunks(total: usize, per: usize) -> Vec<(usize, usize)> {
    (0..total.div_ceil(per))
        .map(|k| (k * per, per.min(total - k * per)))
        .collect()
}

/// The GPU HMF with buffers that grow in place and are reused across frames; every chunk of one
/// matrix goes in one submission with one readback.
pub struct GpuHmf {
    kernel: Kernel,
    buffers: HmfBuffers,
    binds: Vec<wgpu::BindGroup>,
    /// Largest number of matrix entries one dispatch may write (storage binding limit).
    max_entries: usize,
}

impl GpuHmf {
    /// Buffers for 256 tracks x 256 detections (they grow as needed).
    pub fn new(ctx: &GpuContext) -> Self {
        let max_entries = (ctx.limits.max_storage_buffer_binding_size as usize / 4).min(1 << 24);
        Self {
            kernel: ctx.kernel(KernelId::Hmf),
            buffers: HmfBuffers::new(ctx, "hmf", 256, 256, 256 * 256),
            binds: Vec::new(),
            max_entries,
        }
    }

    /// The tracks x detections HMF matrix, row-major. Large matrices are done in chunks of
    /// track rows so no binding exceeds the device limit, all in one submission.
    pub fn compute(
        &mut self,
        ctx: &GpuContext,
        tracks: &[TrackInput],
        dets: &[Ltrb],
    ) -> Result<Vec<f32>, GpuError> {
        let mut batch = Batch::on(ctx, "hmf");
        let p = self.encode(&mut batch, tracks, dets)?;
        finish(&mut batch, p)
    }

    /// Records the matrix into `batch` (read it with [`finish`] after the batch runs). A matrix
    /// whose readback passes the device's buffer limit is computed now, in several round trips.
    pub fn encode(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        let ctx = batch
            .gpu()
            .ok_or(GpuError::Internal("GPU HMF on a CPU batch"))?
            .clone();
        let (nt, nd) = (tracks.len(), dets.len());
        if nt == 0 || nd == 0 {
            return Ok(Pending::Ready(Vec::new()));
        }
        let rows_per = (self.max_entries / nd).max(1).min(nt);
        // One readback holds the whole matrix unless it passes the buffer limit; then several
        // round trips, each of as many chunks as fit.
        let max_rows_read = ((ctx.limits.max_buffer_size as usize / 4) / nd).max(rows_per);
        let per_read = max_rows_read / rows_per;
        let parts = chunks(nt, rows_per);
        let slots = per_read.min(parts.len());
        let b = &mut self.buffers;
        let mut rebind = b.ensure(&ctx, nt, nd, slots);
        rebind |= b.out.ensure(&ctx, rows_per * nd);
        b.readback.ensure(&ctx, (4 * slots * rows_per * nd) as u64);
        if rebind || self.binds.len() < slots {
            self.binds = bind_slots(&ctx, &self.kernel, b, None, slots);
        }
        b.upload(&ctx, tracks, dets);
        let groups: Vec<&[(usize, usize)]> = parts.chunks(per_read).collect();
        let mut out = Vec::new();
        for group in &groups {
            let first_row = group[0].0;
            for (k, &(first, rows)) in group.iter().enumerate() {
                let params = HmfParams {
                    tracks: nt as u32,
                    dets: nd as u32,
                    first_track: first as u32,
                    rows: rows as u32,
                };
                let wg = [
                    nd.div_ceil(TILE as usize) as u32,
                    rows.div_ceil(TILE as usize) as u32,
                    1,
                ];
                b.record_chunk(
                    &ctx,
                    batch.encoder(),
                    &self.kernel,
                    &self.binds[k],
                    k,
                    params,
                    wg,
                    rows * nd,
                    (first - first_row) * nd,
                );
            }
            let words = group.iter().map(|c| c.1).sum::<usize>() * nd;
            let ticket = batch.expect(&b.readback, words);
            if groups.len() == 1 {
                return Ok(Pending::Gpu(ticket, words));
            }
            // Beyond one readback: this group's round trip now, before the next reuses the
            // buffers.
            batch.run()?;
            out.extend(batch.take(ticket)?.into_iter().map(f32::from_bits));
        }
        Ok(Pending::Ready(out))
    }

    /// Caps the entries per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.max(1);
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        let out = &self.buffers.out;
        out.write(ctx, &vec![f32::NAN.to_bits(); out.words]);
    }
}

/// The GPU HMF over a list of candidate pairs (the sparse association): one invocation per
/// pair, buffers growing in place, chunked so no binding exceeds the device limit, every chunk
/// in one submission.
pub struct GpuHmfPairs {
    kernel: Kernel,
    buffers: HmfBuffers,
    pairs: StorageBuffer,
    binds: Vec<wgpu::BindGroup>,
    /// Largest number of pairs one dispatch writes.
    max_entries: usize,
}

impl GpuHmfPairs {
    /// Buffers for 256 tracks, 256 detections and 4096 pairs (they grow as needed).
    pub fn new(ctx: &GpuContext) -> Self {
        let max_entries = (ctx.limits.max_storage_buffer_binding_size as usize / 8).min(1 << 24);
        Self {
            kernel: ctx.kernel(KernelId::HmfPairs),
            buffers: HmfBuffers::new(ctx, "hmf pairs", 256, 256, 4096),
            pairs: StorageBuffer::new(ctx, "hmf pairs", 2 * 4096),
            binds: Vec::new(),
            max_entries,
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
        let mut batch = Batch::on(ctx, "hmf pairs");
        let p = self.encode(&mut batch, tracks, dets, pairs)?;
        finish(&mut batch, p)
    }

    /// Records the HMF of every pair into `batch` (read it with [`finish`] after the batch
    /// runs); beyond one readback's limit it is computed now, in several round trips.
    pub fn encode(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
        pairs: &[(u32, u32)],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        let ctx = batch
            .gpu()
            .ok_or(GpuError::Internal("GPU HMF on a CPU batch"))?
            .clone();
        let (nt, nd, np) = (tracks.len(), dets.len(), pairs.len());
        if np == 0 || nt == 0 || nd == 0 {
            return Ok(Pending::Ready(vec![0.0; np]));
        }
        let per = self.max_entries.min(np);
        let per_read = ((ctx.limits.max_buffer_size as usize / 4) / per).max(1);
        let parts = chunks(np, per);
        let slots = per_read.min(parts.len());
        let b = &mut self.buffers;
        let mut rebind = b.ensure(&ctx, nt, nd, slots);
        rebind |= b.out.ensure(&ctx, per);
        rebind |= self.pairs.ensure(&ctx, 2 * np);
        b.readback.ensure(&ctx, (4 * per * slots) as u64);
        if rebind || self.binds.len() < slots {
            self.binds = bind_slots(&ctx, &self.kernel, b, Some(&self.pairs), slots);
        }
        b.upload(&ctx, tracks, dets);
        let flat_p: Vec<u32> = pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
        self.pairs.write(&ctx, &flat_p);
        let groups: Vec<&[(usize, usize)]> = parts.chunks(per_read).collect();
        let mut out = Vec::new();
        for group in &groups {
            let first_pair = group[0].0;
            for (k, &(first, n)) in group.iter().enumerate() {
                let params = HmfParams {
                    tracks: nt as u32,
                    dets: nd as u32,
                    first_track: first as u32,
                    rows: n as u32,
                };
                let wg = [crate::gpu::workgroups_for(n), 1, 1];
                b.record_chunk(
                    &ctx,
                    batch.encoder(),
                    &self.kernel,
                    &self.binds[k],
                    k,
                    params,
                    wg,
                    n,
                    first - first_pair,
                );
            }
            let words: usize = group.iter().map(|c| c.1).sum();
            let ticket = batch.expect(&b.readback, words);
            if groups.len() == 1 {
                return Ok(Pending::Gpu(ticket, words));
            }
            batch.run()?;
            out.extend(batch.take(ticket)?.into_iter().map(f32::from_bits));
        }
        Ok(Pending::Ready(out))
    }

    /// Caps the pairs per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.max(1);
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        let out = &self.buffers.out;
        out.write(ctx, &vec![f32::NAN.to_bits(); out.words]);
    }
}

/// HMF on the backend chosen once: the GPU kernels (the dense matrix and the candidate pairs,
/// each built on first use) or the CPU twins. Stage code records into a [`Batch`] and reads
/// with [`finish`] after it ran, on either backend.
pub enum Hmf {
    /// The WGSL kernels.
    Gpu {
        /// The matrix kernel's wrapper.
        dense: Option<Box<GpuHmf>>,
        /// The pairs kernel's wrapper.
        pairs: Option<Box<GpuHmfPairs>>,
    },
    /// The CPU twins.
    Cpu,
}

impl Hmf {
    /// HMF on `compute`.
    pub fn new(compute: &crate::gpu::Compute) -> Self {
        match compute.gpu() {
            Some(_) => Hmf::Gpu {
                dense: None,
                pairs: None,
            },
            None => Hmf::Cpu,
        }
    }

    /// The tracks x detections matrix, row-major.
    pub fn matrix(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        match (self, batch.gpu().cloned()) {
            (Hmf::Gpu { dense, .. }, Some(ctx)) => dense
                .get_or_insert_with(|| Box::new(GpuHmf::new(&ctx)))
                .encode(batch, tracks, dets),
            _ => Ok(Pending::Ready(hmf_matrix_cpu(tracks, dets))),
        }
    }

    /// The HMF of each (track, detection) pair, in order.
    pub fn pairs(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
        pairs: &[(u32, u32)],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        match (self, batch.gpu().cloned()) {
            (Hmf::Gpu { pairs: p, .. }, Some(ctx)) => p
                .get_or_insert_with(|| Box::new(GpuHmfPairs::new(&ctx)))
                .encode(batch, tracks, dets, pairs),
            _ => Ok(Pending::Ready(hmf_pairs_cpu(tracks, dets, pairs))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn track_records_mirror_the_shader() {
        crate::gpu::layout::assert_struct_mirrors_wgsl!(
            TrackInput,
            "TrackRecord",
            include_str!("../../shaders/hmf.wgsl"),
            [bbox, fwd, bwd]
        );
    }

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
