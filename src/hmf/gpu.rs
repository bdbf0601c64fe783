//! The GPU wrappers of `shaders/hmf.wgsl`: the dense matrix ([`GpuHmf`]) and the candidate
//! pairs ([`GpuHmfPairs`]), sharing their buffers' layout and the recording of chunks (one
//! params slot each, all chunks of a call in one submission).

use super::{Ltrb, TrackInput};
use crate::gpu::{
    Batch, GpuContext, GpuError, Kernel, KernelId, Pending, ReadbackBuffer, StorageBuffer,
};

/// 4-byte words of one track record.
const TRACK_WORDS: usize = std::mem::size_of::<TrackInput>() / 4;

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
            tracks: StorageBuffer::new(ctx, label, TRACK_WORDS * nt),
            dets: StorageBuffer::new(ctx, label, 4 * nd),
            out: StorageBuffer::new(ctx, label, out),
            readback: ReadbackBuffer::new(ctx, label, (4 * out) as u64),
            slot_bytes,
        }
    }

    /// Room for `nt` tracks, `nd` detections, `chunks` params slots and `total` output words;
    /// true when a bound buffer was replaced (the bind groups must be rebuilt).
    fn ensure(&mut self, ctx: &GpuContext, nt: usize, nd: usize, chunks: usize) -> bool {
        let a = self.tracks.ensure(ctx, TRACK_WORDS * nt);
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

    /// Records `parts` (first, count) of the output, `per_read` chunks per readback, `unit`
    /// output words per counted row or pair, `workgroups` per chunk's count; chunk `k` of a
    /// group takes params slot and bind group `k`. One group is left for the caller's batch to
    /// run; past one readback each group makes its own round trip now (before the next reuses
    /// the buffers) and the values are returned.
    fn record_groups(
        &self,
        ctx: &GpuContext,
        batch: &mut Batch,
        (kernel, binds): (&Kernel, &[wgpu::BindGroup]),
        (nt, nd): (usize, usize),
        (parts, per_read, unit): (&[(usize, usize)], usize, usize),
        workgroups: impl Fn(usize) -> [u32; 3],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        let groups: Vec<&[(usize, usize)]> = parts.chunks(per_read).collect();
        let mut out = Vec::new();
        for group in &groups {
            let first_of_group = group[0].0;
            for (k, &(first, count)) in group.iter().enumerate() {
                let params = HmfParams {
                    tracks: nt as u32,
                    dets: nd as u32,
                    first_track: first as u32,
                    rows: count as u32,
                };
                self.params
                    .write_params_slot(ctx, k, self.slot_bytes, &params);
                let enc = batch.encoder();
                kernel.dispatch(enc, &binds[k], workgroups(count));
                self.readback.copy_from_at(
                    enc,
                    &self.out.buffer,
                    (4 * count * unit) as u64,
                    (4 * (first - first_of_group) * unit) as u64,
                );
            }
            let words = group.iter().map(|c| c.1).sum::<usize>() * unit;
            let ticket = batch.expect(&self.readback, words);
            if groups.len() == 1 {
                return Ok(Pending::Gpu(ticket, words));
            }
            batch.run()?;
            out.extend(batch.take(ticket)?.into_iter().map(f32::from_bits));
        }
        Ok(Pending::Ready(out))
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
    /// Most output words one readback holds (the device's buffer limit).
    max_read_words: usize,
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
            max_read_words: ctx.limits.max_buffer_size as usize / 4,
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
        let max_rows_read = (self.max_read_words / nd).max(rows_per);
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
        b.record_groups(
            &ctx,
            batch,
            (&self.kernel, &self.binds),
            (nt, nd),
            (&parts, per_read, nd),
            |rows| {
                [
                    nd.div_ceil(TILE as usize) as u32,
                    rows.div_ceil(TILE as usize) as u32,
                    1,
                ]
            },
        )
    }

    /// Caps the entries per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.max(1);
    }

    /// Caps the output words per readback (tests of the several-round-trip path).
    #[doc(hidden)]
    pub fn set_max_read_words(&mut self, n: usize) {
        self.max_read_words = n.max(1);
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
    /// Most output words one readback holds (the device's buffer limit).
    max_read_words: usize,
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
            max_read_words: ctx.limits.max_buffer_size as usize / 4,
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
        let per_read = (self.max_read_words / per).max(1);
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
        b.record_groups(
            &ctx,
            batch,
            (&self.kernel, &self.binds),
            (nt, nd),
            (&parts, per_read, 1),
            |n| [crate::gpu::workgroups_for(n), 1, 1],
        )
    }

    /// Caps the pairs per dispatch (tests of the chunked path).
    #[doc(hidden)]
    pub fn set_max_entries(&mut self, n: usize) {
        self.max_entries = n.max(1);
    }

    /// Caps the output words per readback (tests of the several-round-trip path).
    #[doc(hidden)]
    pub fn set_max_read_words(&mut self, n: usize) {
        self.max_read_words = n.max(1);
    }

    /// Sentinel in the output (tests).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        let out = &self.buffers.out;
        out.write(ctx, &vec![f32::NAN.to_bits(); out.words]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;
    use crate::hmf::TrackInput;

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
