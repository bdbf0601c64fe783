//! The kernel harness: one WGSL file per kernel, a pipeline built once, dispatches recorded into a
//! caller's encoder, and buffers that live across frames.

use super::{GpuContext, GpuError};

/// Invocations per workgroup of the 1-D kernels; every shader mirrors it in its header as
/// `const WORKGROUP_SIZE: u32` (checked by `tests/shaders.rs`).
pub const WORKGROUP_SIZE: u32 = 64;

/// Workgroups covering `n` invocations of a 1-D kernel.
pub fn workgroups_for(n: usize) -> u32 {
    n.div_ceil(WORKGROUP_SIZE as usize) as u32
}

/// A compiled compute pipeline for one entry point of one WGSL module.
pub struct Kernel {
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// Its label in errors and profiles.
    pub name: &'static str,
}

impl Kernel {
    /// Builds the pipeline with a layout derived from the shader (`layout: None`).
    pub fn new(ctx: &GpuContext, name: &'static str, source: &str, entry: &str) -> Self {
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
                cache: None,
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

/// A storage buffer of `u32` words that can be written from the host and copied out.
pub struct StorageBuffer {
    /// The buffer.
    pub buffer: wgpu::Buffer,
    /// Its size in 4-byte words.
    pub words: usize,
}

impl StorageBuffer {
    /// A storage buffer of `words` 4-byte words (at least one).
    pub fn new(ctx: &GpuContext, label: &str, words: usize) -> Self {
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (words.max(1) * 4) as u64,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, words }
    }

    /// A uniform buffer for a kernel's parameters `T` (a `#[repr(C)]` mirror of the shader's
    /// `Params` struct), written with [`Self::write_params`].
    pub fn params<T: bytemuck::Pod>(ctx: &GpuContext, label: &str) -> Self {
        Self::uniform(ctx, label, std::mem::size_of::<T>().div_ceil(4))
    }

    /// A uniform buffer holding `params`.
    pub fn params_with<T: bytemuck::Pod>(ctx: &GpuContext, label: &str, params: &T) -> Self {
        let b = Self::params::<T>(ctx, label);
        b.write_params(ctx, params);
        b
    }

    /// Writes a kernel's parameters.
    pub fn write_params<T: bytemuck::Pod>(&self, ctx: &GpuContext, params: &T) {
        ctx.queue
            .write_buffer(&self.buffer, 0, bytemuck::bytes_of(params));
    }

    /// A uniform buffer of `words` words (at least four).
    pub fn uniform(ctx: &GpuContext, label: &str, words: usize) -> Self {
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (words.max(4) * 4) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, words }
    }

    /// Writes `data` from the start of the buffer.
    pub fn write<T: bytemuck::Pod>(&self, ctx: &GpuContext, data: &[T]) {
        ctx.queue
            .write_buffer(&self.buffer, 0, bytemuck::cast_slice(data));
    }
}

/// A host-visible buffer for reading results back, reused across frames.
pub struct ReadbackBuffer {
    /// The buffer.
    pub buffer: wgpu::Buffer,
    /// Its size in bytes.
    pub bytes: u64,
}

impl ReadbackBuffer {
    /// A readback buffer of `bytes` bytes (at least four).
    pub fn new(ctx: &GpuContext, label: &str, bytes: u64) -> Self {
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, bytes }
    }

    /// Records a copy of `bytes` bytes of `src` (from offset 0) into this buffer.
    pub fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, src: &wgpu::Buffer, bytes: u64) {
        encoder.copy_buffer_to_buffer(src, 0, &self.buffer, 0, bytes);
    }

    /// Maps, waits once and copies `out.len()` words out. Call after the copy was submitted.
    pub fn read_u32(&self, ctx: &GpuContext, out: &mut [u32]) -> Result<(), GpuError> {
        let bytes = (out.len() * 4) as u64;
        let slice = self.buffer.slice(0..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(format!("{e:?}")))?;
            out.copy_from_slice(bytemuck::cast_slice(&view));
        }
        self.buffer.unmap();
        Ok(())
    }
}
