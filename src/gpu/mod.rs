//! GPU runtime: adapter selection, device creation and the kernel harness.
//!
//! This module knows no pipeline stage. Stages own their kernels (a WGSL file in `shaders/`, a
//! Rust wrapper built on [`Kernel`] and a CPU twin); this module only gives them a device, a way to
//! build a pipeline once and helpers for buffers and readback.

mod context;
mod kernel;
#[cfg(test)]
pub(crate) mod layout;
mod profiler;

pub use context::{Backend, Compute, GpuContext, GpuError, CPU_TWINS};
pub use kernel::{workgroups_for, Kernel, ReadbackBuffer, StorageBuffer, WORKGROUP_SIZE};
pub use profiler::Profiler;
