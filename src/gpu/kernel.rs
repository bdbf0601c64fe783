//! The kernel harness: a compiled pipeline (from the registry), dispatches recorded into a
//! caller's encoder, and pooled buffers that live across frames and grow in place.

use super::pool::PooledBuffer;
use super::{GpuContext, GpuError};

/// Invocations per workgroup of the 1-D kernels; every shader mirrors it in its header as
/// `const WORKGROUP_SIZE: u32` (checked by `tests/shaders.rs`).
pub const WORKGROUP_SIZE: u32 = 64;

/// Workgroups covering `n` invocations of a 1-D kernel.
pub fn workgroups_for(n: usize) -> u32 {
    n.div_ceil(WORKGROUP_SIZE as usize) as u32
}

/// A compiled compute pipeline for one entry point of one WGSL module; cloning shares it.
/// Obtained from the registry with [`GpuContext::kernel`].
#[derive(Clone)]
pub struct Kernel {
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// Its label in errors and profiles.
    pub name: &'static str,
}

impl Kernel {
    /// Builds the pipeline with a layout derived from the shader (`layout: None`); only the
    /// registry calls it, once per kernel and device.
    pub(super) fn compile(ctx: &GpuContext, name: &'static str, source: &str, entry: &str) -> Self {
        let module = ctx
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = ctx
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(name),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: ctx.pipeline_cache(),
            });
        Self { pipeline, name }
    }

    /// A bind group for group 0: each (binding, buffer) pair binds the buffer at the
    /// `@binding(n)` of the shader's declaration.
    pub fn bind(&self, ctx: &GpuContext, buffers: &[(u32, &wgpu::Buffer)]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .map(|&(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// A bind group for group 0 where binding `uniform.0` sees `uniform.1` from byte `uniform.2`
    /// on (`size` bytes: one slot of a params array) and the other pairs whole buffers.
    pub fn bind_with_slot(
        &self,
        ctx: &GpuContext,
        buffers: &[(u32, &wgpu::Buffer)],
        uniform: (u32, &wgpu::Buffer, u64),
        size: u64,
    ) -> wgpu::BindGroup {
        let mut entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .map(|&(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        entries.push(wgpu::BindGroupEntry {
            binding: uniform.0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: uniform.1,
                offset: uniform.2,
                size: std::num::NonZeroU64::new(size),
            }),
        });
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.name),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// Records one dispatch into `encoder`.
    pub fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        workgroups: [u32; 3],
    ) {
        self.dispatch_timed(encoder, bind_group, workgroups, None, "")
    }

    /// Records one dispatch, timed under `label` when a profiler is given.
    pub fn dispatch_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        workgroups: [u32; 3],
        profiler: Option<&super::Profiler>,
        label: &'static str,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(self.name),
            timestamp_writes: profiler.and_then(|p| p.writes(label)),
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
    }
}

/// A storage (or uniform) buffer of 4-byte words from the device's pool, written from the host
/// (counted) and copied out; [`Self::ensure`] grows it in place.
pub struct StorageBuffer {
    /// The buffer.
    pub buffer: wgpu::Buffer,
    /// Its size in 4-byte words as asked for (the pooled buffer may be larger).
    pub words: usize,
    usage: wgpu::BufferUsages,
    label: &'static str,
    lease: PooledBuffer,
}

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::COPY_SRC)
    .union(wgpu::BufferUsages::COPY_DST);
const UNIFORM: wgpu::BufferUsages = wgpu::BufferUsages::UNIFORM.union(wgpu::BufferUsages::COPY_DST);

impl StorageBuffer {
    fn take(
        ctx: &GpuContext,
        label: &'static str,
        words: usize,
        usage: wgpu::BufferUsages,
    ) -> Self {
        let limit = ctx.limits.max_storage_buffer_binding_size;
        let lease = ctx
            .pool
            .take(&ctx.device, limit, label, (words.max(1) * 4) as u64, usage);
        Self {
            buffer: lease.buffer.clone(),
            words,
            usage,
            label,
            lease,
        }
    }

    /// A storage buffer of `words` 4-byte words (at least one).
    pub fn new(ctx: &GpuContext, label: &'static str, words: usize) -> Self {
        Self::take(ctx, label, words, STORAGE)
    }

    /// Makes room for `words` words: true when the buffer was replaced by a larger one (its
    /// contents are not kept; rebuild the bind groups that use it). Nothing is recompiled.
    pub fn ensure(&mut self, ctx: &GpuContext, words: usize) -> bool {
        if (words.max(1) * 4) as u64 <= self.lease.bytes() {
            self.words = self.words.max(words);
            return false;
        }
        *self = Self::take(ctx, self.label, words, self.usage);
        true
    }

    /// A uniform buffer for a kernel's parameters `T` (a `#[repr(C)]` mirror of the shader's
    /// `Params` struct), written with [`Self::write_params`].
    pub fn params<T: bytemuck::Pod>(ctx: &GpuContext, label: &'static str) -> Self {
        Self::uniform(ctx, label, std::mem::size_of::<T>().div_ceil(4))
    }

    /// A uniform buffer holding `params`.
    pub fn params_with<T: bytemuck::Pod>(
        ctx: &GpuContext,
        label: &'static str,
        params: &T,
    ) -> Self {
        let b = Self::params::<T>(ctx, label);
        b.write_params(ctx, params);
        b
    }

    /// Writes a kernel's parameters.
    pub fn write_params<T: bytemuck::Pod>(&self, ctx: &GpuContext, params: &T) {
        ctx.upload(&self.buffer, 0, bytemuck::bytes_of(params));
    }

    /// Writes a kernel's parameters into slot `slot` of a params array (slots `slot_bytes`
    /// apart, see [`Self::params_slot_bytes`]).
    pub fn write_params_slot<T: bytemuck::Pod>(
        &self,
        ctx: &GpuContext,
        slot: usize,
        slot_bytes: u64,
        params: &T,
    ) {
        ctx.upload(
            &self.buffer,
            slot as u64 * slot_bytes,
            bytemuck::bytes_of(params),
        );
    }

    /// The distance between params slots in one uniform buffer: the size of `T` rounded up to
    /// the device's uniform offset alignment.
    pub fn params_slot_bytes<T>(ctx: &GpuContext) -> u64 {
        let align = ctx.limits.min_uniform_buffer_offset_alignment as u64;
        (std::mem::size_of::<T>() as u64).div_ceil(align) * align
    }

    /// A uniform buffer of `words` words (at least four).
    pub fn uniform(ctx: &GpuContext, label: &'static str, words: usize) -> Self {
        Self::take(ctx, label, words.max(4), UNIFORM)
    }

    /// Writes `data` from the start of the buffer.
    pub fn write<T: bytemuck::Pod>(&self, ctx: &GpuContext, data: &[T]) {
        ctx.upload(&self.buffer, 0, bytemuck::cast_slice(data));
    }
}

/// A host-visible buffer for reading results back, reused across frames.
pub struct ReadbackBuffer {
    /// The buffer.
    pub buffer: wgpu::Buffer,
    /// Its size in bytes as asked for.
    pub bytes: u64,
    lease: PooledBuffer,
}

const READBACK: wgpu::BufferUsages =
    wgpu::BufferUsages::MAP_READ.union(wgpu::BufferUsages::COPY_DST);

impl ReadbackBuffer {
    /// A readback buffer of `bytes` bytes (at least four).
    pub fn new(ctx: &GpuContext, label: &'static str, bytes: u64) -> Self {
        let lease = ctx.pool.take(
            &ctx.device,
            ctx.limits.max_buffer_size,
            label,
            bytes.max(4),
            READBACK,
        );
        Self {
            buffer: lease.buffer.clone(),
            bytes,
            lease,
        }
    }

    /// Makes room for `bytes` bytes: true when the buffer was replaced.
    pub fn ensure(&mut self, ctx: &GpuContext, bytes: u64) -> bool {
        if bytes <= self.lease.bytes() {
            self.bytes = self.bytes.max(bytes);
            return false;
        }
        *self = Self::new(ctx, "readback", bytes);
        true
    }

    /// Records a copy of `bytes` bytes of `src` (from offset 0) into this buffer.
    pub fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, src: &wgpu::Buffer, bytes: u64) {
        encoder.copy_buffer_to_buffer(src, 0, &self.buffer, 0, bytes);
    }

    /// Records a copy of `bytes` bytes of `src` (from offset 0) into this buffer at `offset`.
    pub fn copy_from_at(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        src: &wgpu::Buffer,
        bytes: u64,
        offset: u64,
    ) {
        encoder.copy_buffer_to_buffer(src, 0, &self.buffer, offset, bytes);
    }

    /// Submits `encoder` (which copies into this buffer) and reads `out.len()` words back: one
    /// submission and one wait, shared with other streams' frames when the device gathers
    /// them (`gpu/gather.rs`), the same words either way.
    pub fn submit_and_read(
        &self,
        ctx: &GpuContext,
        encoder: wgpu::CommandEncoder,
        out: &mut [u32],
    ) -> Result<(), GpuError> {
        if !ctx.gather.on() {
            ctx.submit(encoder);
            return self.read_u32(ctx, out);
        }
        let words = ctx.gather.run(
            ctx,
            Some(encoder.finish()),
            vec![(self.buffer.clone(), out.len())],
        )?;
        let w = words
            .into_iter()
            .next()
            .ok_or(GpuError::Internal("a gathered read came back empty"))?;
        if !out.is_empty() {
            out.copy_from_slice(&w);
        }
        Ok(())
    }

    /// Maps, waits once and copies `out.len()` words out. Call after the copy was submitted.
    pub fn read_u32(&self, ctx: &GpuContext, out: &mut [u32]) -> Result<(), GpuError> {
        if out.is_empty() {
            return Ok(());
        }
        let mut read = read_mapped(ctx, &[(&self.buffer, out.len())])?;
        out.copy_from_slice(&read.swap_remove(0));
        Ok(())
    }
}

/// Maps the first `words` words of each readback buffer, waits once (one counted readback of
/// all their bytes), copies them out and unmaps: the one wait of a round trip. Call after the
/// copies into them were submitted.
pub(super) fn read_mapped(
    ctx: &GpuContext,
    buffers: &[(&wgpu::Buffer, usize)],
) -> Result<Vec<Vec<u32>>, GpuError> {
    let mut mapped = Vec::with_capacity(buffers.len());
    for &(buffer, words) in buffers {
        let (tx, rx) = std::sync::mpsc::channel();
        buffer
            .slice(0..(4 * words) as u64)
            .map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        mapped.push(rx);
    }
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    ctx.count_readback(buffers.iter().map(|&(_, w)| 4 * w as u64).sum());
    let mut out = Vec::with_capacity(buffers.len());
    for (&(buffer, words), rx) in buffers.iter().zip(mapped) {
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let slice = buffer.slice(0..(4 * words) as u64);
        let data = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(format!("{e:?}")))?;
            bytemuck::cast_slice(&view).to_vec()
        };
        buffer.unmap();
        out.push(data);
    }
    Ok(out)
}
