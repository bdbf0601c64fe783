//! The kernel harness: one WGSL file per kernel, a pipeline built once, dispatches recorded into a
//! caller's encoder, and buffers that live across frames.

use super::{GpuContext, GpuError};

/// A compiled compute pipeline for one entry point of one WGSL module.
pub struct Kernel {
    pub pipeline: wgpu::ComputePipeline,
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

    /// A bind group for group 0 with the given buffers bound at bindings 0, 1, 2...
    pub fn bind(&self, ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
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
    pub buffer: wgpu::Buffer,
    pub words: usize,
}

impl StorageBuffer {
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

    pub fn uniform(ctx: &GpuContext, label: &str, words: usize) -> Self {
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (words.max(4) * 4) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer, words }
    }

    pub fn write<T: bytemuck::Pod>(&self, ctx: &GpuContext, data: &[T]) {
        ctx.queue
            .write_buffer(&self.buffer, 0, bytemuck::cast_slice(data));
    }
}

/// A host-visible buffer for reading results back, reused across frames.
pub struct ReadbackBuffer {
    pub buffer: wgpu::Buffer,
    pub bytes: u64,
}

impl ReadbackBuffer {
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
