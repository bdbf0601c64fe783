//! The kernel registry: every WGSL compute entry point of `shaders/`, named once with the
//! wrapper that dispatches it and its CPU twin, compiled at most once per device (on first use)
//! and shared by every wrapper, sequence and thread on that device; through the driver's pipeline
//! cache, kept on disk where the backend has one, later runs compile faster.

use std::sync::OnceLock;

use super::{GpuContext, Kernel};

/// One registered kernel.
#[derive(Clone, Copy, Debug)]
pub struct KernelSpec {
    /// Its label in errors and profiles.
    pub name: &'static str,
    /// The WGSL file in `shaders/`.
    pub shader: &'static str,
    /// The file's text.
    pub source: &'static str,
    /// The `@compute` entry point.
    pub entry: &'static str,
    /// The Rust type that dispatches it.
    pub wrapper: &'static str,
    /// The CPU function that computes the same output (compared in the tests).
    pub cpu_twin: &'static str,
}

macro_rules! kernels {
    ($($id:ident: $name:literal, $file:literal, $entry:literal, $wrapper:literal, $twin:literal;)*) => {
        /// A kernel of the registry.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum KernelId {
            $(
                #[doc = concat!("`shaders/", $file, "`, entry `", $entry, "`.")]
                $id,
            )*
        }

        /// Every kernel, in [`KernelId`] order.
        pub const KERNELS: &[KernelSpec] = &[$(KernelSpec {
            name: $name,
            shader: $file,
            source: include_str!(concat!("../../shaders/", $file)),
            entry: $entry,
            wrapper: $wrapper,
            cpu_twin: $twin,
        }),*];
    };
}

kernels! {
    Gray: "gray", "gray.wgsl", "main", "features::pyramid::GpuPyramid", "features::pyramid::gray_cpu";
    Downsample: "downsample", "downsample.wgsl", "main", "features::pyramid::GpuPyramid", "features::pyramid::downsample_cpu";
    Fast: "fast", "fast.wgsl", "main", "features::fast::GpuCorners", "features::fast::fast_scores_cpu";
    Select: "select", "select.wgsl", "main", "features::fast::GpuCorners", "features::fast::select_cpu";
    SmoothHorizontal: "smooth h", "smooth.wgsl", "horizontal", "features::brief::GpuDescriptors", "features::brief::smooth_cpu";
    SmoothVertical: "smooth v", "smooth.wgsl", "vertical", "features::brief::GpuDescriptors", "features::brief::smooth_cpu";
    Brief: "brief", "brief.wgsl", "main", "features::brief::GpuDescriptors", "features::brief::describe_cpu";
    Hamming: "hamming", "hamming.wgsl", "main", "features::matcher::GpuMatcher", "features::matcher::match_cpu";
    Guided: "guided", "guided.wgsl", "main", "fhe::guided::GpuGuided", "fhe::guided::guided_cpu";
    Appearance: "appearance", "appearance.wgsl", "main", "appearance::GpuAppearance", "appearance::describe_cpu";
    Hmf: "hmf", "hmf.wgsl", "main", "hmf::GpuHmf", "hmf::hmf_matrix_cpu";
    HmfPairs: "hmf pairs", "hmf.wgsl", "pairs_main", "hmf::GpuHmfPairs", "hmf::hmf_pairs_cpu";
}

impl KernelId {
    /// Its entry in [`KERNELS`].
    pub fn spec(self) -> &'static KernelSpec {
        &KERNELS[self as usize]
    }
}

/// The compiled pipelines of one device, each built on first use.
#[derive(Default)]
pub struct Kernels {
    slots: [OnceLock<Kernel>; KERNELS.len()],
}

impl Kernels {
    /// Kernel `id`, compiled now if it never was on this device.
    pub(super) fn get(&self, ctx: &GpuContext, id: KernelId) -> Kernel {
        self.slots[id as usize]
            .get_or_init(|| {
                let s = id.spec();
                ctx.count_compiled();
                let k = Kernel::compile(ctx, s.name, s.source, s.entry);
                ctx.save_pipeline_cache();
                k
            })
            .clone()
    }
}
