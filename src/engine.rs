//! [`Engine`]: the compute device, its compiled kernels and buffer pools, opened once and shared
//! by any number of [`Tracker`]s on any threads (a ground station with several drones, one
//! GPU). Each tracker's results are the same as with an engine of its own: trackers share the
//! device's kernels and pooled buffers, never their state.

use crate::gpu::{Backend, Compute, GpuError};
use crate::run::Tracker;
use crate::track::{TrackOptions, TrackerConfig};

/// One compute device for many trackers (see the module documentation).
///
/// ```no_run
/// use homview::gpu::Backend;
/// use homview::track::TrackerConfig;
/// use homview::Engine;
///
/// let engine = Engine::open(Backend::Auto).unwrap();
/// std::thread::scope(|s| {
///     for _drone in 0..2 {
///         let engine = &engine;
///         s.spawn(move || {
///             let mut tracker = engine.tracker(TrackerConfig::default(), 1280, 720);
///             // tracker.step(&rgba, &detections) for each frame of this drone's feed
///             # let _ = &mut tracker;
///         });
///     }
/// });
/// ```
pub struct Engine {
    compute: Compute,
}

impl Engine {
    /// Opens the device `backend` names (`Auto`: a real GPU, else the CPU twins).
    pub fn open(backend: Backend) -> Result<Self, GpuError> {
        Ok(Self {
            compute: Compute::open(backend, None)?,
        })
    }

    /// The process's engine for `backend`, opened on first use and kept for the life of the
    /// process: every caller naming one backend (Python trackers, GStreamer elements, several
    /// pipelines) shares one device and its compiled kernels. A failed open is not kept (the
    /// next call tries again).
    pub fn shared(backend: Backend) -> Result<&'static Engine, GpuError> {
        static CPU: std::sync::OnceLock<Engine> = std::sync::OnceLock::new();
        static AUTO: std::sync::OnceLock<Engine> = std::sync::OnceLock::new();
        static GPU: std::sync::OnceLock<Engine> = std::sync::OnceLock::new();
        let cell = match backend {
            Backend::Cpu => {
                return Ok(CPU.get_or_init(|| Engine::from_compute(crate::gpu::CPU_TWINS.clone())))
            }
            Backend::Auto => &AUTO,
            Backend::Gpu => &GPU,
        };
        if let Some(e) = cell.get() {
            return Ok(e);
        }
        let e = Engine::open(backend)?;
        Ok(cell.get_or_init(|| e))
    }

    /// As [`Self::shared`], on the adapter whose name contains `adapter` (`None`: as
    /// [`Self::shared`]); one engine per backend and adapter name for the process, kept for its
    /// life.
    pub fn shared_on(backend: Backend, adapter: Option<&str>) -> Result<&'static Engine, GpuError> {
        let Some(name) = adapter else {
            return Self::shared(backend);
        };
        type Opened = std::collections::HashMap<(u8, String), &'static Engine>;
        static ON_ADAPTER: std::sync::Mutex<Option<Opened>> = std::sync::Mutex::new(None);
        let key = (backend as u8, name.to_string());
        let mut opened = ON_ADAPTER.lock().unwrap_or_else(|p| p.into_inner());
        let opened = opened.get_or_insert_with(Default::default);
        if let Some(e) = opened.get(&key) {
            return Ok(e);
        }
        let e: &'static Engine = Box::leak(Box::new(Self::from_compute(Compute::open(
            backend,
            Some(name),
        )?)));
        opened.insert(key, e);
        Ok(e)
    }

    /// An engine on an already opened [`Compute`] (for example one with a chosen adapter).
    pub fn from_compute(compute: Compute) -> Self {
        Self { compute }
    }

    /// Frames of up to `streams` trackers stepped on several threads at about the same time
    /// go to the device in one submission with one wait (on a GPU; nothing changes on the CPU
    /// twins): fewer round trips per frame, the same tracks. `window` bounds how long a frame
    /// waits for the others (a few hundred microseconds is right).
    pub fn batch_streams(&self, streams: usize, window: std::time::Duration) {
        if let Some(g) = self.compute.gpu() {
            g.gather_streams(streams, window);
        }
    }

    /// The device (or the CPU twins) the trackers run on.
    pub fn compute(&self) -> &Compute {
        &self.compute
    }

    /// A live tracker for `width` x `height` frames on this engine.
    pub fn tracker(&self, config: TrackerConfig, width: usize, height: usize) -> Tracker<'_> {
        Tracker::new(&self.compute, config, width, height)
    }

    /// A live tracker with every option (see [`Tracker::with_options`]) on this engine.
    pub fn tracker_with_options(
        &self,
        opts: &TrackOptions,
        width: usize,
        height: usize,
    ) -> Tracker<'_> {
        Tracker::with_options(&self.compute, opts, width, height)
    }
}

/// The engine is shared across threads: this fails to compile if it ever stops being so.
const _: fn() = || {
    fn shared<T: Send + Sync>() {}
    shared::<Engine>();
};
