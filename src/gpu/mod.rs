//! GPU runtime: adapter selection, device creation and the kernel harness.
//!
//! This module knows no pipeline stage. Stages own their wrappers (a Rust type that dispatches a
//! kernel, beside its CPU twin); this module gives them a device ([`GpuContext`], a cheap handle
//! with counters of its own), the registry that compiles every WGSL entry point once per device
//! ([`KernelId`], [`KERNELS`]), pooled buffers that grow in place, and counted uploads,
//! submissions and readbacks ([`GpuCounts`]).

mod batch;
mod context;
mod counters;
mod gather;
mod kernel;
#[cfg(test)]
pub(crate) mod layout;
mod pool;
mod profiler;
mod registry;

pub use batch::{Batch, Pending, Ticket};
pub use context::{Backend, Compute, GpuContext, GpuDevice, GpuError, CPU_TWINS};
pub use counters::GpuCounts;
pub use kernel::{workgroups_for, Kernel, ReadbackBuffer, StorageBuffer, WORKGROUP_SIZE};
pub use pool::BufferPool;
pub use profiler::Profiler;
pub use registry::{KernelId, KernelSpec, KERNELS};
