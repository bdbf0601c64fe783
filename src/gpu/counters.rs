//! What the engine did on a device, counted where it happens (compile, upload, submit, wait),
//! never estimated: the figures of `--profile` and `homview bench`.

use std::sync::atomic::{AtomicU64, Ordering};

/// Live counters, shared by the handles that count into them.
#[derive(Debug, Default)]
pub struct GpuCounters {
    pub(super) pipelines_compiled: AtomicU64,
    pub(super) submissions: AtomicU64,
    pub(super) readbacks: AtomicU64,
    pub(super) bytes_uploaded: AtomicU64,
    pub(super) bytes_read_back: AtomicU64,
}

impl GpuCounters {
    /// Adds `n` to the counter `field` picks.
    pub(super) fn add(&self, field: impl Fn(&Self) -> &AtomicU64, n: u64) {
        field(self).fetch_add(n, Ordering::Relaxed);
    }

    /// The values now.
    pub fn get(&self) -> GpuCounts {
        let v = |a: &AtomicU64| a.load(Ordering::Relaxed);
        GpuCounts {
            pipelines_compiled: v(&self.pipelines_compiled),
            submissions: v(&self.submissions),
            readbacks: v(&self.readbacks),
            bytes_uploaded: v(&self.bytes_uploaded),
            bytes_read_back: v(&self.bytes_read_back),
        }
    }
}

/// A reading of the counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct GpuCounts {
    /// Compute pipelines compiled (each WGSL entry point at most once per device).
    pub pipelines_compiled: u64,
    /// Command buffers submitted to the queue.
    pub submissions: u64,
    /// Times the host waited for mapped results (one wait may read several buffers).
    pub readbacks: u64,
    /// Bytes written from the host into GPU buffers.
    pub bytes_uploaded: u64,
    /// Bytes copied back from the GPU to the host.
    pub bytes_read_back: u64,
}

impl GpuCounts {
    /// What happened between `earlier` and `self`.
    pub fn since(&self, earlier: &GpuCounts) -> GpuCounts {
        GpuCounts {
            pipelines_compiled: self.pipelines_compiled - earlier.pipelines_compiled,
            submissions: self.submissions - earlier.submissions,
            readbacks: self.readbacks - earlier.readbacks,
            bytes_uploaded: self.bytes_uploaded - earlier.bytes_uploaded,
            bytes_read_back: self.bytes_read_back - earlier.bytes_read_back,
        }
    }
}
