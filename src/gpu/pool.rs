//! Buffers by size class and usage: a wrapper that grows takes a larger buffer from the pool and
//! gives its old one back, and a finished sequence's buffers serve the next one. Nothing is
//! compiled when a buffer grows.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Smallest buffer handed out, bytes (a uniform binding needs 16; 256 keeps classes few).
const MIN_CLASS_BYTES: u64 = 256;
/// Free buffers kept per class; beyond that a returned buffer is dropped.
const KEEP_PER_CLASS: usize = 8;

/// Free buffers keyed by (usage bits, size class in bytes).
#[derive(Default)]
pub struct BufferPool {
    free: Mutex<HashMap<(u32, u64), Vec<wgpu::Buffer>>>,
}

impl BufferPool {
    /// The size class of a request: the next power of two, at least `MIN_CLASS_BYTES`; a
    /// power of two beyond `limit` (what the device can bind) is not taken, the request is
    /// rounded to 256 bytes instead.
    pub fn class_of(bytes: u64, limit: u64) -> u64 {
        let pow2 = bytes.max(MIN_CLASS_BYTES).next_power_of_two();
        if pow2 <= limit {
            pow2
        } else {
            bytes.div_ceil(256) * 256
        }
    }

    /// A buffer of at least `bytes` bytes with `usage`, from the pool or new.
    pub(super) fn take(
        self: &Arc<Self>,
        device: &wgpu::Device,
        limit: u64,
        label: &str,
        bytes: u64,
        usage: wgpu::BufferUsages,
    ) -> PooledBuffer {
        let class = Self::class_of(bytes, limit);
        let key = (usage.bits(), class);
        let reused = self
            .free
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_mut(&key)
            .and_then(Vec::pop);
        let buffer = reused.unwrap_or_else(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: class,
                usage,
                mapped_at_creation: false,
            })
        });
        PooledBuffer {
            buffer,
            key,
            pool: self.clone(),
        }
    }

    /// Free buffers held now (tests).
    pub fn free_buffers(&self) -> usize {
        self.free
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .values()
            .map(Vec::len)
            .sum()
    }
}

/// A buffer lent by the pool; it goes back when dropped.
pub struct PooledBuffer {
    /// The buffer (its size is the class, at least what was asked for).
    pub buffer: wgpu::Buffer,
    key: (u32, u64),
    pool: Arc<BufferPool>,
}

impl PooledBuffer {
    /// Capacity in bytes (the size class).
    pub fn bytes(&self) -> u64 {
        self.key.1
    }
}

impl Drop for PooledBuffer {
    fn drop(&mut self) {
        let mut free = self.pool.free.lock().unwrap_or_else(|p| p.into_inner());
        let list = free.entry(self.key).or_default();
        if list.len() < KEEP_PER_CLASS {
            list.push(self.buffer.clone());
        }
    }
}
