use std::fmt;

use super::counters::{GpuCounters, GpuCounts};
use super::pool::BufferPool;
use super::registry::{KernelId, Kernels};
use super::Kernel;

/// Which compute backend the user asked for (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Backend {
    /// The GPU when an adapter exists, else the CPU twins (said once, clearly).
    #[default]
    Auto,
    /// A GPU adapter is required; it is an error when none is found.
    Gpu,
    /// The CPU twins of every kernel, no adapter needed.
    Cpu,
}

/// Why GPU work could not be done.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found{0}; install a Vulkan driver (Debian: apt-get install mesa-vulkan-drivers libvulkan1) or use --backend cpu")]
    /// No adapter at all (the text says which were looked for).
    NoAdapter(String),
    #[error("no adapter name contains {wanted:?}; adapters present: {present}")]
    /// No adapter name contains the requested substring.
    AdapterNotFound {
        /// The substring asked for.
        wanted: String,
        /// The adapters there are.
        present: String,
    },
    #[error("could not create a device on {adapter}: {source}")]
    /// The adapter refused a device.
    Device {
        /// The adapter's name.
        adapter: String,
        /// wgpu's error.
        source: wgpu::RequestDeviceError,
    },
    #[error("GPU readback failed: {0}")]
    /// Mapping a readback buffer failed.
    Readback(String),
    /// An internal state error: a bug, not bad input or the device.
    #[error("internal error (a bug in HomView, please report it): {0}")]
    Internal(&'static str),
}

impl GpuContext {
    /// Whether a buffer of `bytes` bytes can be created and bound whole as storage.
    pub fn fits(&self, bytes: usize) -> bool {
        let l = &self.limits;
        (bytes as u64) <= l.max_buffer_size && (bytes as u64) <= l.max_storage_buffer_binding_size
    }
}

/// One adapter's device and queue with what every user of it shares: the compiled kernels, the
/// buffer pool and the process-wide counters. Reached through a [`GpuContext`] handle.
pub struct GpuDevice {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue; private so that every upload and submission goes through the counted helpers
    /// of [`GpuContext`].
    queue: wgpu::Queue,
    /// Name, backend and driver of the adapter.
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with.
    pub limits: wgpu::Limits,
    /// Whether timestamp queries work (per-kernel timings).
    pub timestamps: bool,
    /// The driver's pipeline cache, where the backend has one, with the file it is kept in
    /// between runs.
    pub(super) pipeline_cache: Option<(wgpu::PipelineCache, std::path::PathBuf)>,
    /// Every WGSL entry point, compiled at most once on this device.
    kernels: Kernels,
    /// Buffers by size class and usage, reused across wrappers and sequences.
    pub(super) pool: std::sync::Arc<BufferPool>,
    /// What the whole process did on this device.
    process: GpuCounters,
    /// Several streams' frame batches in one submission (see [`super::gather`]).
    pub(super) gather: super::gather::Gatherer,
}

/// A cheap handle on a [`GpuDevice`] (cloning shares the device, its kernels and its pool) with
/// counters of its own: [`GpuContext::scoped`] gives one per sequence, so a profile can say what
/// each sequence cost while the process's totals keep counting.
#[derive(Clone)]
pub struct GpuContext {
    shared: std::sync::Arc<GpuDevice>,
    scope: std::sync::Arc<GpuCounters>,
}

impl std::ops::Deref for GpuContext {
    type Target = GpuDevice;
    fn deref(&self) -> &GpuDevice {
        &self.shared
    }
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "GpuContext({} / {:?})",
            self.info.name, self.info.backend
        )
    }
}

impl GpuContext {
    /// Opens a device. `wanted` is a case-insensitive substring of the adapter name; when `None`,
    /// `HOMVIEW_ADAPTER` is read, and without it the system's default adapter is taken.
    pub fn new(wanted: Option<&str>) -> Result<Self, GpuError> {
        let env_wanted = std::env::var("HOMVIEW_ADAPTER")
            .ok()
            .filter(|s| !s.is_empty());
        let wanted = wanted.map(str::to_owned).or(env_wanted);
        quiet_window_system_probe();
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN));
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter(String::new()));
        }
        let adapter = match &wanted {
            Some(w) => {
                let lw = w.to_lowercase();
                let present: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                match adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&lw))
                {
                    Some(a) => a,
                    None => {
                        return Err(GpuError::AdapterNotFound {
                            wanted: w.clone(),
                            present: present.join(", "),
                        })
                    }
                }
            }
            None => {
                // Prefer a real GPU over a software one when both exist.
                let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu => 2,
                    wgpu::DeviceType::Other => 3,
                    wgpu::DeviceType::Cpu => 4,
                };
                let mut v = adapters;
                v.sort_by_key(rank);
                v.into_iter().next().expect("non-empty")
            }
        };
        let info = adapter.get_info();
        let adapter_limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = wgpu::Features::empty();
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let cache_file = adapter
            .features()
            .contains(wgpu::Features::PIPELINE_CACHE)
            .then(|| pipeline_cache_file(&info))
            .flatten();
        if cache_file.is_some() {
            required_features |= wgpu::Features::PIPELINE_CACHE;
        }
        // Ask for the adapter's own storage limits: HMF matrices and image pyramids are large.
        let required_limits = wgpu::Limits {
            max_storage_buffer_binding_size: adapter_limits.max_storage_buffer_binding_size,
            max_buffer_size: adapter_limits.max_buffer_size,
            max_compute_workgroups_per_dimension: adapter_limits
                .max_compute_workgroups_per_dimension,
            max_storage_buffers_per_shader_stage: adapter_limits
                .max_storage_buffers_per_shader_stage
                .min(16),
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("homview"),
            required_features,
            required_limits: required_limits.clone(),
            ..Default::default()
        }))
        .map_err(|source| GpuError::Device {
            adapter: info.name.clone(),
            source,
        })?;
        let pipeline_cache = cache_file.map(|file| {
            // A missing, stale or damaged file only means compiling from scratch.
            let data = std::fs::read(&file).ok().filter(|d| d.len() < (256 << 20));
            // SAFETY: the data is what `PipelineCache::get_data` returned on an adapter with the
            // same `pipeline_cache_key` (the file is named after it and written only by
            // `save_pipeline_cache`); wgpu checks its header, and `fallback` makes data it cannot
            // use an empty cache instead of an error.
            let cache = unsafe {
                device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                    label: Some("homview pipelines"),
                    data: data.as_deref(),
                    fallback: true,
                })
            };
            (cache, file)
        });
        Ok(Self {
            shared: std::sync::Arc::new(GpuDevice {
                device,
                pipeline_cache,
                queue,
                info,
                limits: required_limits,
                timestamps,
                kernels: Kernels::default(),
                pool: Default::default(),
                process: GpuCounters::default(),
                gather: Default::default(),
            }),
            scope: Default::default(),
        })
    }

    /// A handle on the same device, kernels and pool whose own counters start at zero.
    pub fn scoped(&self) -> GpuContext {
        GpuContext {
            shared: self.shared.clone(),
            scope: Default::default(),
        }
    }

    /// What was done through this handle and the handles cloned from it.
    pub fn counters(&self) -> GpuCounts {
        self.scope.get()
    }

    /// What the whole process did on this device (every handle).
    pub fn process_counters(&self) -> GpuCounts {
        self.process.get()
    }

    /// The compiled pipeline of kernel `id`, compiled on first use and shared from then on.
    pub fn kernel(&self, id: KernelId) -> Kernel {
        self.kernels.get(self, id)
    }

    /// Counts one compiled pipeline (the registry calls it).
    pub(super) fn count_compiled(&self) {
        self.process.add(|c| &c.pipelines_compiled, 1);
        self.scope.add(|c| &c.pipelines_compiled, 1);
    }

    /// Writes `bytes` into `buffer` at `offset` (queued before the next submission), counted.
    pub fn upload(&self, buffer: &wgpu::Buffer, offset: u64, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        self.queue.write_buffer(buffer, offset, bytes);
        let n = bytes.len() as u64;
        self.process.add(|c| &c.bytes_uploaded, n);
        self.scope.add(|c| &c.bytes_uploaded, n);
    }

    /// Submits one recorded encoder, counted.
    pub fn submit(&self, encoder: wgpu::CommandEncoder) {
        self.submit_buffers(vec![encoder.finish()]);
    }

    /// Submits finished command buffers (several streams' frames) as one submission.
    pub(super) fn submit_buffers(&self, buffers: Vec<wgpu::CommandBuffer>) {
        self.queue.submit(buffers);
        self.process.add(|c| &c.submissions, 1);
        self.scope.add(|c| &c.submissions, 1);
    }

    /// Frame batches of up to `streams` streams sharing this device, ready within `window` of
    /// each other, go in one submission with one wait (see `gpu/gather.rs`); 1 (the default)
    /// submits each at once. The results are the same either way.
    pub fn gather_streams(&self, streams: usize, window: std::time::Duration) {
        self.gather.set(streams, window);
    }

    /// Counts one blocking wait for results of `bytes` bytes (readback buffers call it).
    pub(crate) fn count_readback(&self, bytes: u64) {
        self.process.add(|c| &c.readbacks, 1);
        self.scope.add(|c| &c.readbacks, 1);
        self.process.add(|c| &c.bytes_read_back, bytes);
        self.scope.add(|c| &c.bytes_read_back, bytes);
    }

    /// The pipeline cache to compile with, where the backend has one.
    pub(super) fn pipeline_cache(&self) -> Option<&wgpu::PipelineCache> {
        self.pipeline_cache.as_ref().map(|c| &c.0)
    }

    /// Writes the pipeline cache to its file (after a compilation), atomically; a failure only
    /// means the next run compiles again.
    pub(super) fn save_pipeline_cache(&self) {
        if let Some((cache, file)) = &self.pipeline_cache {
            if let (Some(data), Some(dir)) = (cache.get_data(), file.parent()) {
                if std::fs::create_dir_all(dir).is_ok() {
                    let _ = crate::io::write_atomic(file, &data);
                }
            }
        }
    }

    /// The file the pipeline cache is kept in, when there is one.
    pub fn pipeline_cache_path(&self) -> Option<&std::path::Path> {
        self.pipeline_cache.as_ref().map(|c| c.1.as_path())
    }

    /// Nanoseconds per timestamp tick.
    pub fn timestamp_period(&self) -> f32 {
        self.queue.get_timestamp_period()
    }

    /// True for a software rasterizer such as Mesa lavapipe.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Human-readable description for `homview info` and run summaries.
    pub fn describe(&self) -> String {
        let l = &self.limits;
        format!(
            "adapter:  {}\nbackend:  {:?}\ntype:     {:?}\ndriver:   {} {}\nlimits:   max_storage_buffer_binding_size = {} MiB, max_buffer_size = {} MiB, \
             max_compute_workgroups_per_dimension = {}, max_compute_invocations_per_workgroup = {}, \
             max_compute_workgroup_storage_size = {} KiB\ntimestamp queries: {}\npipeline cache: {}",
            self.info.name,
            self.info.backend,
            self.info.device_type,
            self.info.driver,
            self.info.driver_info,
            l.max_storage_buffer_binding_size >> 20,
            l.max_buffer_size >> 20,
            l.max_compute_workgroups_per_dimension,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroup_storage_size >> 10,
            if self.timestamps { "yes" } else { "no" },
            match self.pipeline_cache_path() {
                Some(p) => format!("yes, {}", p.display()),
                None => "no (the backend has none, or HOMVIEW_CACHE_DIR is empty)".into(),
            }
        )
    }
}

/// Where kernels run: on a GPU device, or through their CPU twins.
#[derive(Clone, Debug)]
pub enum Compute {
    /// Kernels run as WGSL compute shaders on this device.
    Gpu(GpuContext),
    /// Kernels run as their CPU twins.
    Cpu,
}

/// Where the pipeline cache of adapter `info` is kept: `$HOMVIEW_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/homview`, else `~/.cache/homview`, named after wgpu's cache key for the
/// adapter and driver. `None` without a key or a home, or with `HOMVIEW_CACHE_DIR` empty (off).
fn pipeline_cache_file(info: &wgpu::AdapterInfo) -> Option<std::path::PathBuf> {
    let key = wgpu::util::pipeline_cache_key(info)?;
    let dir = match std::env::var_os("HOMVIEW_CACHE_DIR") {
        Some(d) if d.is_empty() => return None,
        Some(d) => std::path::PathBuf::from(d),
        None => match std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
            Some(x) => std::path::PathBuf::from(x).join("homview"),
            None => std::path::PathBuf::from(std::env::var_os("HOME")?)
                .join(".cache")
                .join("homview"),
        },
    };
    let safe: String = key
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Some(dir.join(format!("pipelines-{safe}.bin")))
}

/// Mesa's Vulkan drivers probe for a Wayland display when loaded; with `XDG_RUNTIME_DIR` unset
/// (any headless machine, CI) libwayland prints "error: XDG_RUNTIME_DIR is invalid or not set"
/// twice, which reads as a failure. HomView computes without a window system, so when the
/// variable is unset or not a folder it points it at a private empty folder, where the probe
/// finds no display and stays quiet. Nothing else reads it.
fn quiet_window_system_probe() {
    let ok = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if ok {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("homview-runtime-{user}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// The device nodes (under `/dev`, by name prefix) a hardware GPU's Vulkan driver opens on Linux:
/// DRM (AMD, Intel, Nouveau, NVIDIA's DRM module, virtio), NVIDIA's own, NVIDIA Jetson's, WSL's,
/// Adreno's and Mali's.
const GPU_DEVICE_NODES: [&str; 8] = [
    "dri", "nvidia", "nvhost", "nvgpu", "nvmap", "dxg", "kgsl", "mali",
];

/// Whether `auto` can tell, without loading the Vulkan drivers, that no hardware GPU is here: on
/// Linux with none of [`GPU_DEVICE_NODES`] in `/dev` and no adapter named (`HOMVIEW_ADAPTER`
/// unset), every adapter would be a software one, which `auto` does not take. Loading the
/// drivers to find that out (lavapipe links LLVM) costs 80 ms of a two-frame run's 100 ms here.
/// Elsewhere (or where `/dev` cannot be read) `false`: the drivers are asked.
fn no_gpu_device_node() -> bool {
    if !cfg!(target_os = "linux") || std::env::var("HOMVIEW_ADAPTER").is_ok_and(|s| !s.is_empty()) {
        return false;
    }
    let Ok(entries) = std::fs::read_dir("/dev") else {
        return false;
    };
    !entries.flatten().any(|e| {
        let name = e.file_name();
        let name = name.to_string_lossy();
        GPU_DEVICE_NODES.iter().any(|p| name.starts_with(p))
    })
}

/// The CPU twins, for stages that must not use the GPU (a frame beyond its buffer limits).
pub static CPU_TWINS: Compute = Compute::Cpu;

impl Compute {
    /// Resolves `--backend` and `--adapter`. `Auto` takes a real GPU, else the CPU twins (a
    /// software Vulkan adapter only when `adapter` names it); see [`Self::explain_auto`].
    pub fn open(backend: Backend, adapter: Option<&str>) -> Result<Self, GpuError> {
        Self::open_explained(backend, adapter).map(|(c, _)| c)
    }

    /// As [`Self::open`], with the reason when `Auto` fell back to the CPU twins (for the
    /// caller to show; the library prints nothing).
    pub fn open_explained(
        backend: Backend,
        adapter: Option<&str>,
    ) -> Result<(Self, Option<String>), GpuError> {
        match backend {
            Backend::Cpu => Ok((Compute::Cpu, None)),
            Backend::Gpu => GpuContext::new(adapter).map(|c| (Compute::Gpu(c), None)),
            // A software Vulkan adapter (lavapipe, SwiftShader, WARP) is slower than the CPU
            // twins; auto takes it only when asked for by name.
            Backend::Auto if adapter.is_none() && no_gpu_device_node() => Ok((Compute::Cpu, None)),
            Backend::Auto => match GpuContext::new(adapter) {
                Ok(ctx) if ctx.is_software() && adapter.is_none() => Ok((Compute::Cpu, None)),
                Ok(ctx) => Ok((Compute::Gpu(ctx), None)),
                Err(e @ GpuError::AdapterNotFound { .. }) => Err(e),
                Err(e) => Ok((
                    Compute::Cpu,
                    Some(format!("{e}; running the CPU backend instead")),
                )),
            },
        }
    }

    /// The backend to use for `width` x `height` frames: this one, or the CPU twins when a
    /// frame's buffers (its RGBA upload, the largest) exceed what the GPU can bind. The limit
    /// differs per GPU; the twins give the same results.
    pub fn for_frame(&self, width: usize, height: usize) -> &Compute {
        match self {
            Compute::Gpu(ctx) if !ctx.fits(width * height * 4) => &CPU_TWINS,
            _ => self,
        }
    }

    /// What `--backend auto` picks here and why, in one line (for `homview info`).
    pub fn explain_auto(adapter: Option<&str>) -> String {
        if adapter.is_none() && no_gpu_device_node() {
            return format!(
                "auto: the CPU twins, because this machine has no GPU device node ({}), so its \
                 only Vulkan adapters can be software ones (--backend gpu or --adapter looks \
                 anyway)",
                GPU_DEVICE_NODES.join(", ")
            );
        }
        match GpuContext::new(adapter) {
            Ok(ctx) if ctx.is_software() && adapter.is_none() => format!(
                "auto: the CPU twins, because the only adapter, {}, is software Vulkan (slower \
                 than the twins; --backend gpu or --adapter uses it)",
                ctx.info.name
            ),
            Ok(ctx) => format!(
                "auto: the GPU, {} ({:?})",
                ctx.info.name, ctx.info.device_type
            ),
            Err(e) => format!("auto: the CPU twins, because {e}"),
        }
    }

    /// The same backend with counters of its own (see [`GpuContext::scoped`]).
    pub fn scoped(&self) -> Compute {
        match self {
            Compute::Gpu(c) => Compute::Gpu(c.scoped()),
            Compute::Cpu => Compute::Cpu,
        }
    }

    /// The GPU context, when kernels run on a GPU.
    pub fn gpu(&self) -> Option<&GpuContext> {
        match self {
            Compute::Gpu(c) => Some(c),
            Compute::Cpu => None,
        }
    }

    /// The adapter's name, or "CPU twins".
    pub fn name(&self) -> String {
        match self {
            Compute::Gpu(c) => format!("{} ({:?})", c.info.name, c.info.backend),
            Compute::Cpu => "CPU twins".to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shortcut never hides a hardware adapter: where it says no GPU device node exists,
    /// the drivers themselves find none but software ones (or none at all); and `auto` then
    /// takes the CPU twins, as it does after asking them.
    #[test]
    fn no_device_node_means_no_hardware_adapter() {
        if !no_gpu_device_node() {
            // A device node exists (or this is not Linux): `auto` asks the drivers as before,
            // and there is no shortcut to check here.
            eprintln!("a GPU device node exists: auto asks the Vulkan drivers");
            return;
        }
        match GpuContext::new(None) {
            Ok(ctx) => assert!(
                ctx.is_software(),
                "no GPU device node in /dev, yet the drivers found {} ({:?})",
                ctx.info.name,
                ctx.info.device_type
            ),
            Err(e) => eprintln!("no adapter at all: {e}"),
        }
        assert!(matches!(
            Compute::open(Backend::Auto, None),
            Ok(Compute::Cpu)
        ));
        assert!(Compute::explain_auto(None).contains("no GPU device node"));
    }
}
