//! `homview.Engine` (one device and its kernels shared by every `Tracker` given it) and
//! `homview.VideoSource` (a live stream read through ffmpeg, frame by frame).

use homview::gpu::Backend;
use homview::io::live::{LiveOptions, LiveSource};
use numpy::PyArray3;
use pyo3::exceptions::{PyStopIteration, PyValueError};
use pyo3::prelude::*;

/// One engine per backend for the process (`homview::Engine`: the device, its compiled kernels
/// and buffer pool); trackers borrow it for their whole life.
pub(crate) fn engine(backend: &str) -> PyResult<&'static homview::Engine> {
    let b = match backend {
        "cpu" => Backend::Cpu,
        "auto" => Backend::Auto,
        "gpu" => Backend::Gpu,
        other => {
            return Err(PyValueError::new_err(format!(
                "backend must be \"auto\", \"gpu\" or \"cpu\", got {other:?}"
            )))
        }
    };
    homview::Engine::shared(b).map_err(crate::err)
}

/// `homview.Engine`: wraps `homview::Engine`, one compute device and its compiled kernels,
/// shared by every `Tracker(..., engine=e)` on any thread. Engines of the same backend are the
/// same device.
#[pyclass(module = "homview", frozen)]
pub struct Engine {
    pub(crate) engine: &'static homview::Engine,
    backend: String,
}

#[pymethods]
impl Engine {
    #[new]
    #[pyo3(signature = (backend = "auto"))]
    fn new(backend: &str) -> PyResult<Self> {
        Ok(Self {
            engine: engine(backend)?,
            backend: backend.to_string(),
        })
    }

    /// The backend asked for ("auto", "gpu" or "cpu").
    #[getter]
    fn backend(&self) -> &str {
        &self.backend
    }

    /// What the engine runs on, in words (the adapter, or the CPU twins).
    #[getter]
    fn device(&self) -> String {
        match self.engine.compute().gpu() {
            Some(g) => format!("{} ({:?})", g.info.name, g.info.backend),
            None => "CPU twins".to_string(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Engine(backend={:?}, device={:?})",
            self.backend,
            self.device()
        )
    }
}

/// A live video source (rtsp://, udp://, tcp://, http(s)://, srt:// URLs, a V4L2 device such as
/// /dev/video0, "-" for standard input, or a file) read through ffmpeg. Iterating yields
/// `(number, time, frame)`: the frame number from 1 in arrival order, seconds since the first
/// frame, and an (H, W, 3) uint8 BGR array. A dropped network source is reopened for up to
/// `reconnect` seconds; with `max_lag=N` the oldest frames beyond N waiting are dropped
/// (counted in `dropped`).
#[pyclass(module = "homview")]
pub struct VideoSource {
    source: Option<LiveSource>,
}

#[pymethods]
impl VideoSource {
    #[new]
    #[pyo3(signature = (url, *, reconnect = 5.0, max_lag = None))]
    fn new(url: &str, reconnect: f64, max_lag: Option<usize>) -> PyResult<Self> {
        if !(reconnect.is_finite() && reconnect >= 0.0) {
            return Err(PyValueError::new_err(
                "reconnect must be a number of seconds >= 0",
            ));
        }
        let opts = LiveOptions {
            reconnect: std::time::Duration::from_secs_f64(reconnect),
            max_lag,
        };
        let source = LiveSource::open(url, opts).map_err(crate::err)?;
        Ok(Self {
            source: Some(source),
        })
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<(u32, f64, Bound<'py, PyArray3<u8>>)> {
        let Some(source) = &self.source else {
            return Err(PyStopIteration::new_err(()));
        };
        let next = py.allow_threads(|| source.next_frame());
        let f = match next {
            None => return Err(PyStopIteration::new_err(())),
            Some(Err(e)) => return Err(crate::err(e)),
            Some(Ok(f)) => f,
        };
        let (w, h) = (f.frame.width as usize, f.frame.height as usize);
        let array = crate::image_array(py, &f.frame.rgba, w, h, true)?;
        Ok((f.frame.number, f.time, array))
    }

    /// Frames dropped so far because more than `max_lag` were waiting.
    #[getter]
    fn dropped(&self) -> u64 {
        self.source.as_ref().map_or(0, |s| {
            s.counters()
                .dropped
                .load(std::sync::atomic::Ordering::Relaxed)
        })
    }

    /// The stream's frame rate as its decoder reports it (None until the first frame came).
    #[getter]
    fn frame_rate(&self) -> Option<f64> {
        self.source.as_ref().and_then(LiveSource::frame_rate)
    }

    /// Stops reading (ffmpeg is stopped; iteration ends).
    fn close(&mut self) {
        self.source = None;
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (_t = None, _v = None, _tb = None))]
    fn __exit__(
        &mut self,
        _t: Option<&Bound<'_, PyAny>>,
        _v: Option<&Bound<'_, PyAny>>,
        _tb: Option<&Bound<'_, PyAny>>,
    ) {
        self.close();
    }
}
