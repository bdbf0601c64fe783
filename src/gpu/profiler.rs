//! GPU timestamp queries around compute passes, summed per label (for benchmarks).

use std::cell::{Cell, RefCell};

use super::{GpuContext, GpuError, ReadbackBuffer};

/// GPU timestamps per compute pass, summed per label.
pub struct Profiler {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: ReadbackBuffer,
    capacity: u32,
    next: Cell<u32>,
    labels: RefCell<Vec<(&'static str, u32)>>,
}

impl Profiler {
    /// Room for `passes` timed passes per read. `None` when the adapter has no timestamps.
    pub fn new(ctx: &GpuContext, passes: u32) -> Option<Self> {
        if !ctx.timestamps {
            return None;
        }
        let capacity = 2 * passes;
        let set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("profiler"),
            ty: wgpu::QueryType::Timestamp,
            count: capacity,
        });
        let resolve = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("profiler resolve"),
            size: capacity as u64 * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = ReadbackBuffer::new(ctx, "profiler readback", capacity as u64 * 8);
        Some(Self {
            set,
            resolve,
            readback,
            capacity,
            next: Cell::new(0),
            labels: RefCell::new(Vec::new()),
        })
    }

    /// Timestamp writes for one pass labelled `label`; `None` when the set is full.
    pub fn writes(&self, label: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let i = self.next.get();
        if i + 2 > self.capacity {
            return None;
        }
        self.next.set(i + 2);
        self.labels.borrow_mut().push((label, i));
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Records the resolve and copy; call once after the timed passes of a submission.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let n = self.next.get();
        if n == 0 {
            return;
        }
        encoder.resolve_query_set(&self.set, 0..n, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback.buffer, 0, n as u64 * 8);
    }

    /// Milliseconds per label (summed), after the submission; resets for the next frame.
    pub fn read(&self, ctx: &GpuContext) -> Result<Vec<(&'static str, f64)>, GpuError> {
        let n = self.next.get() as usize;
        let mut words = vec![0u32; 2 * n];
        if n > 0 {
            self.readback.read_u32(ctx, &mut words)?;
        }
        let period_ms = ctx.timestamp_period() as f64 * 1e-6;
        let ts = |i: usize| words[2 * i] as u64 | (words[2 * i + 1] as u64) << 32;
        let mut out: Vec<(&'static str, f64)> = Vec::new();
        for &(label, i) in self.labels.borrow().iter() {
            let ms = ts(i as usize + 1).saturating_sub(ts(i as usize)) as f64 * period_ms;
            match out.iter_mut().find(|(l, _)| *l == label) {
                Some(e) => e.1 += ms,
                None => out.push((label, ms)),
            }
        }
        self.next.set(0);
        self.labels.borrow_mut().clear();
        Ok(out)
    }
}
