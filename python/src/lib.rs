//! Python bindings of HomView: `homview.Tracker` (the live `Tracker::step` path, BoxMOT's array
//! conventions), `track_sequence`, `evaluate`, `homography` and `load_image`. The engine runs with
//! the GIL released; errors become Python exceptions carrying the Rust message (`ValueError` for
//! bad arrays).

mod live;

use std::path::PathBuf;

use homview::gpu::Compute;
use homview::run::Tracker as RustTracker;
use homview::track::TrackOptions;
use homview::Detection;
use numpy::{
    PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn err(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// The device behind `backend` (see [`live::engine`]).
fn compute(backend: &str) -> PyResult<&'static Compute> {
    Ok(live::engine(backend)?.compute())
}

/// A Python value as a TOML value for a `table.key=value` override: NaN and infinities as TOML
/// spells them, so the range checks (not a JSON parser) judge them.
fn setting_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(if let Ok(b) = v.extract::<bool>() {
        b.to_string()
    } else if let Ok(n) = v.extract::<i64>() {
        n.to_string()
    } else if let Ok(x) = v.extract::<f64>() {
        if x.is_nan() {
            "nan".into()
        } else if x.is_infinite() {
            if x > 0.0 { "inf" } else { "-inf" }.into()
        } else {
            format!("{x:?}")
        }
    } else if let Ok(t) = v.extract::<String>() {
        toml::Value::String(t).to_string()
    } else {
        return Err(PyValueError::new_err(format!(
            "setting {key}: unsupported value {v} (numbers, booleans and strings only)"
        )));
    })
}

/// Settings from None, a dict (tables or bare [track] keys) or a TOML file path. Every value
/// goes through the same range checks as the command line's `--set` (a ValueError names the
/// setting and its range).
fn config(config: Option<&Bound<'_, PyAny>>) -> PyResult<homview::Config> {
    let Some(c) = config.filter(|c| !c.is_none()) else {
        return Ok(homview::Config::default());
    };
    if let Ok(d) = c.downcast::<PyDict>() {
        let mut sets = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyValueError::new_err("config keys must be strings"))?;
            if let Ok(table) = v.downcast::<PyDict>() {
                for (k2, v2) in table.iter() {
                    let k2: String = k2
                        .extract()
                        .map_err(|_| PyValueError::new_err("config keys must be strings"))?;
                    let full = format!("{key}.{k2}");
                    sets.push(format!("{full}={}", setting_value(&full, &v2)?));
                }
            } else {
                sets.push(format!("{key}={}", setting_value(&key, &v)?));
            }
        }
        return homview::Config::default()
            .with_overrides(&sets)
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    let path: PathBuf = c.extract().map_err(|_| {
        PyValueError::new_err("config must be None, a dict or the path of a TOML file")
    })?;
    homview::Config::from_toml_file(&path).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A row decided late as `update` gives rows: x1, y1, x2, y2, id, score, class, -1 (the
/// detection index belongs to an earlier call).
fn late_row(r: &homview::detection::TrackRow) -> [f64; 8] {
    let b = &r.bbox;
    [
        b.left,
        b.top,
        b.left + b.width,
        b.top + b.height,
        r.id as f64,
        r.score as f64,
        r.class as f64,
        -1.0,
    ]
}

/// BGR (or RGB) straight to packed RGBA words (R in the low byte), from a contiguous buffer
/// when the array is one (the usual case): one pass, no second copy.
fn pack_frame(
    frame: &PyReadonlyArray3<'_, u8>,
    width: usize,
    height: usize,
    rgb: bool,
) -> Vec<u32> {
    let word = |r: u8, g: u8, b: u8| u32::from_le_bytes([r, g, b, 255]);
    // `as_slice` also accepts Fortran order: only a C-ordered array is read as one buffer.
    let c_order = if frame.is_c_contiguous() {
        frame.as_slice().ok()
    } else {
        None
    };
    match c_order {
        Some(px) => {
            use rayon::prelude::*;
            px.par_chunks_exact(3)
                .with_min_len(4096)
                .map(|p| {
                    if rgb {
                        word(p[0], p[1], p[2])
                    } else {
                        word(p[2], p[1], p[0])
                    }
                })
                .collect()
        }
        None => {
            let px = frame.as_array();
            (0..width * height)
                .map(|i| {
                    let (y, x) = (i / width, i % width);
                    let (a, b, c) = (px[[y, x, 0]], px[[y, x, 1]], px[[y, x, 2]]);
                    if rgb {
                        word(a, b, c)
                    } else {
                        word(c, b, a)
                    }
                })
                .collect()
        }
    }
}

/// What a `Tracker` changes frame by frame, behind its lock.
struct TrackerState {
    inner: RustTracker<'static>,
    frames: u32,
}

/// The live tracker (online FHE, no look-ahead), with BoxMOT's conventions. Usable from any
/// thread, one call at a time (a second thread's `update` waits for the first). A matched
/// track's box is its filtered box (`track.filtered_boxes`); `raw_boxes=True` reports the
/// detections' boxes (the detection index is in every row either way).
#[pyclass(module = "homview")]
struct Tracker {
    state: std::sync::Mutex<TrackerState>,
    width: usize,
    height: usize,
    /// Frames each frame's tracks are held back (`latency=`; 0: given out at once).
    latency: usize,
    /// Whether `update` needs a frame (fixed at construction: read here, not under the lock,
    /// so a second thread never holds the GIL while waiting for the first's step).
    needs_frames: bool,
}

impl Tracker {
    /// The state, under the lock (a panic in an earlier call leaves it usable: every update
    /// either succeeds or changes nothing).
    fn lock(&self) -> std::sync::MutexGuard<'_, TrackerState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Tracker {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (width, height, *, frame_rate = 30.0, backend = "auto", config = None, latency = 0, engine = None, raw_boxes = false, frameless = false))]
    fn new(
        width: usize,
        height: usize,
        frame_rate: f32,
        backend: &str,
        config: Option<&Bound<'_, PyAny>>,
        latency: usize,
        engine: Option<PyRef<'_, live::Engine>>,
        raw_boxes: bool,
        frameless: bool,
    ) -> PyResult<Self> {
        if latency > 10_000 {
            return Err(PyValueError::new_err(format!(
                "latency {latency} frames: at most 10000"
            )));
        }
        if width < 16 || height < 16 || width > 16384 || height > 16384 {
            return Err(PyValueError::new_err(format!(
                "frame size {width}x{height} out of range (16 to 16384)"
            )));
        }
        if !(frame_rate.is_finite() && frame_rate > 0.0) {
            return Err(PyValueError::new_err(
                "frame_rate must be a positive number",
            ));
        }
        let mut cfg = self::config(config)?;
        if raw_boxes {
            cfg.track.filtered_boxes = false;
        }
        let engine = match &engine {
            Some(e) => e.engine,
            None => live::engine(backend)?,
        };
        let opts = TrackOptions {
            latency,
            frameless,
            ..TrackOptions::from_config(&cfg, Some(frame_rate))
        };
        let inner = engine.tracker_with_options(&opts, width, height);
        let needs_frames = inner.needs_frames();
        Ok(Self {
            state: std::sync::Mutex::new(TrackerState { inner, frames: 0 }),
            width,
            height,
            latency,
            needs_frames,
        })
    }

    /// Tracks one frame. `dets`: (N, 6) float array x1, y1, x2, y2, score, class; `frame`:
    /// (H, W, 3) uint8, BGR unless `rgb=True`. Returns (M, 8) float64: x1, y1, x2, y2, id, score,
    /// class, det_index (-1 for a coasting track, whose score is 0). With `latency=N` the rows
    /// are those of the frame given N calls earlier, decided late (det_index -1; empty for the
    /// first N calls; `flush()` gives the rest at the end). Scores outside [0, 1] are
    /// clamped with a warning; a class must be a whole number that fits 32 bits. A failed
    /// update changes nothing: the same frame can be given again. `frame` may be `None` when
    /// nothing looks at the pixels (`frameless=True`: the camera motion from the boxes); a
    /// frame given to such a tracker is not read.
    #[pyo3(signature = (dets, frame = None, *, rgb = false))]
    fn update<'py>(
        &self,
        py: Python<'py>,
        dets: &Bound<'py, PyAny>,
        frame: Option<&Bound<'py, PyAny>>,
        rgb: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let needs_frames = self.needs_frames;
        let frame: Option<PyReadonlyArray3<'py, u8>> = match frame {
            Some(f) if needs_frames && !f.is_none() => Some(f.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "frame must be a ({}, {}, 3) uint8 array",
                    self.height, self.width
                ))
            })?),
            _ if needs_frames => {
                return Err(PyValueError::new_err(
                    "frame is None, but this tracker looks at the pixels (homographies or the \
                     built-in appearance); Tracker(..., frameless=True) tracks from the boxes \
                     alone",
                ))
            }
            _ => None,
        };
        if let Some(frame) = &frame {
            let shape = frame.shape();
            if shape != [self.height, self.width, 3] {
                return Err(PyValueError::new_err(format!(
                    "frame must be ({}, {}, 3) uint8, got {shape:?}",
                    self.height, self.width
                )));
            }
        }
        let dets: PyReadonlyArray2<'py, f64> = dets
            .call_method1("astype", ("float64",))
            .and_then(|a| a.extract())
            .map_err(|_| PyValueError::new_err("dets must be a 2-D numeric array (N, 6)"))?;
        let ds = dets.shape();
        // (N, 5) without a class column, as ByteTrack and BoxMOT users pass them: class 0.
        if ds.len() != 2 || (ds[0] > 0 && ds[1] != 6 && ds[1] != 5) {
            return Err(PyValueError::new_err(format!(
                "dets must be (N, 6): x1, y1, x2, y2, score, class, or (N, 5) without the \
                 class (class 0); got {ds:?}"
            )));
        }
        let d = dets.as_array();
        let mut detections = Vec::with_capacity(ds[0]);
        let mut clamped = Vec::new();
        for (k, r) in d.rows().into_iter().enumerate() {
            // The rule every input follows (NaN or infinite values, x2 < x1, beyond 1e6 px;
            // a score outside [0, 1] clamped and said).
            let class = (r.len() > 5).then(|| r[5]);
            let (d, note) = Detection::from_corners(0, [r[0], r[1], r[2], r[3]], r[4], class)
                .map_err(|why| PyValueError::new_err(format!("dets row {k}: {why}")))?;
            if note.is_some() {
                clamped.push(k);
            }
            detections.push(d);
        }
        if !clamped.is_empty() {
            let first: Vec<String> = clamped.iter().take(5).map(|k| k.to_string()).collect();
            let msg = std::ffi::CString::new(format!(
                "homview: {} detection scores outside [0, 1] clamped (rows {}{})",
                clamped.len(),
                first.join(", "),
                if clamped.len() > 5 { ", ..." } else { "" }
            ))
            .unwrap_or_default();
            PyErr::warn(
                py,
                &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                &msg,
                1,
            )?;
        }
        // Without pixels to look at (frameless) the tracker takes an empty frame.
        let packed = frame
            .as_ref()
            .map_or_else(Vec::new, |f| pack_frame(f, self.width, self.height, rgb));
        // The lock is taken without the GIL, so a second thread waits here without blocking
        // the first's return.
        let rows: Vec<[f64; 8]> = py
            .allow_threads(|| {
                let mut state = self.lock();
                let frame_no = state.frames + 1;
                for d in &mut detections {
                    d.frame = frame_no;
                }
                let latency = self.latency;
                let r = state.inner.step_packed(packed, &detections).map(|tracks| {
                    tracks
                        .iter()
                        .map(|t| {
                            [
                                t.reported[0] as f64,
                                t.reported[1] as f64,
                                t.reported[2] as f64,
                                t.reported[3] as f64,
                                t.id as f64,
                                t.score as f64,
                                t.class as f64,
                                t.detection.map_or(-1.0, |d| d as f64),
                            ]
                        })
                        .collect::<Vec<_>>()
                });
                let r = match r {
                    Ok(_) if latency > 0 => {
                        Ok(state.inner.delayed().iter().map(late_row).collect())
                    }
                    other => other,
                };
                if r.is_ok() {
                    state.frames += 1;
                }
                r
            })
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let out = numpy::PyArray1::from_vec(py, flat);
        out.reshape([rows.len(), 8])
    }

    /// With `latency=N`: the frames still held back at the end of the stream, decided with
    /// what is known, as a list of (M, 8) arrays in frame order (empty without a latency).
    fn flush<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        let frames = self.lock().inner.finish_delayed();
        frames
            .into_iter()
            .map(|rows| {
                let flat: Vec<f64> = rows.iter().flat_map(late_row).collect();
                numpy::PyArray1::from_vec(py, flat).reshape([rows.len(), 8])
            })
            .collect()
    }

    /// Frames each frame's tracks are held back (`latency=`).
    #[getter]
    fn latency(&self) -> usize {
        self.latency
    }

    /// The last frame-to-frame homography H(t-1 -> t), 3x3.
    #[getter]
    fn homography<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.lock().inner.homography().to_row_major();
        numpy::PyArray1::from_vec(py, m.to_vec()).reshape([3, 3])
    }

    /// Frames stepped so far.
    #[getter]
    fn frames(&self) -> u32 {
        self.lock().frames
    }

    /// The detector's share of duplicate boxes (a part beside the whole, a loose box around a
    /// tight one) when they are being left out, as measured over its first boxes
    /// (`track.duplicates = "auto"`), or with `duplicates="on"`; None when they are not.
    #[getter]
    fn duplicates_left_out(&self) -> Option<f64> {
        self.lock().inner.duplicates_left_out()
    }

    /// The detector's share of distinct boxes with a shifted copy beside them (a tile seam's or
    /// a sliding window's neighbour), when births beside matched boxes are being held back
    /// (`track.birth_overlap_weak`, once measured over its first boxes); None when they are not.
    #[getter]
    fn shifted_copies_held_back(&self) -> Option<f64> {
        self.lock().inner.shifted_copies_held_back()
    }

    /// The score a detection needs to start a track now: the settings' `new_track_score`, or
    /// higher once the tracker's calibration to the detector raised it (`birth="auto"`: from
    /// what became of the tracks it started).
    #[getter]
    fn birth_score(&self) -> f32 {
        self.lock().inner.birth_score()
    }
}

/// Tracks a sequence folder or video offline (or online with `online=True`) and writes
/// `out_dir/<seq>.txt` (existing results are an error unless `force=True`, as on the command
/// line); `det` gives detections (a file or folder), other keyword arguments are
/// settings (`h=20`, `track_high_thresh=0.6`, `fhe__h=20` for table `fhe`). Returns a summary
/// dict.
#[pyfunction]
#[pyo3(signature = (path, out_dir, *, backend = "auto", det = None, online = false, force = false, **settings))]
#[allow(clippy::too_many_arguments)]
fn track_sequence(
    py: Python<'_>,
    path: PathBuf,
    out_dir: PathBuf,
    backend: &str,
    det: Option<PathBuf>,
    online: bool,
    force: bool,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyDict>> {
    let mut sets = Vec::new();
    if let Some(s) = settings {
        for (k, v) in s.iter() {
            let key: String = k.extract()?;
            let key = key.replacen("__", ".", 1);
            let value = setting_value(&key, &v)?;
            sets.push(format!("{key}={value}"));
        }
    }
    let cfg = homview::Config::default()
        .with_overrides(&sets)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let compute = compute(backend)?;
    let (rows, summary, out) = py
        .allow_threads(|| -> homview::Result<_> {
            let seq = homview::io::Sequence::open(&path)?;
            // Each sequence's frame rate is applied by the job, as on the command line.
            let opts = TrackOptions::from_config(&cfg, None);
            // The command line's rule: det= or the sequence's own det/det.txt (MOTChallenge).
            let detections = homview::run::input::locate_detections(
                &seq,
                det.as_deref(),
                homview::io::detections::DetFormat::Auto,
                true,
            )
            .map_err(|e| homview::Error::Input(format!("{}: {e}", path.display())))?;
            let file = homview::io::results_file_name(&seq.name).map_err(homview::Error::Input)?;
            let out = out_dir.join(file);
            // The command line's rule: existing results are an error unless replaced on purpose.
            if out.exists() && !force {
                return Err(homview::Error::Input(format!(
                    "{}: results exist (force=True replaces them)",
                    out.display()
                )));
            }
            let job = homview::run::job::TrackJob {
                seq: &seq,
                detections,
                classes: None,
                out: out.clone(),
                replace: if force {
                    homview::io::Replace::Yes
                } else {
                    homview::io::Replace::No
                },
                online,
            };
            let done = homview::run::job::track_to_file(compute, &job, &opts, &mut |_, _| {})?;
            Ok((done.rows.len(), done.summary, out))
        })
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("results", out.to_string_lossy().into_owned())?;
    d.set_item("rows", rows)?;
    d.set_item("frames", summary.frames)?;
    d.set_item("fps", summary.fps())?;
    d.set_item("tracks", summary.tracks)?;
    d.set_item("fallbacks", summary.fallbacks)?;
    d.set_item("from_boxes", summary.from_boxes)?;
    // Offline: the frames whose camera motion was refit from the tracks and smoothed.
    let path = PyDict::new(py);
    path.set_item("every_frame", summary.camera_path.every_frame)?;
    path.set_item("refit", summary.camera_path.refit)?;
    path.set_item("smoothed", summary.camera_path.smoothed)?;
    d.set_item("camera_path", path)?;
    Ok(d.unbind())
}

/// `homview eval --json` as a JSON string (the Python wrapper parses it).
#[pyfunction]
#[pyo3(signature = (gt_root, res_dir, protocol = "default", seqs = None))]
fn evaluate_json(
    py: Python<'_>,
    gt_root: PathBuf,
    res_dir: PathBuf,
    protocol: &str,
    seqs: Option<Vec<String>>,
) -> PyResult<String> {
    let protocol = match protocol {
        "default" => homview::eval::Protocol::Default,
        "mot17" => homview::eval::Protocol::Mot17,
        "visdrone" => homview::eval::Protocol::Visdrone,
        p => {
            return Err(PyValueError::new_err(format!(
                "protocol must be default, mot17 or visdrone, got {p:?}"
            )))
        }
    };
    py.allow_threads(|| {
        let report = homview::eval::evaluate_dirs(&homview::eval::EvalRequest {
            gt_root,
            res_dir,
            seqs,
            protocol,
            allow_missing: false,
        })?;
        serde_json::to_string_pretty(&report).map_err(|e| homview::Error::Input(e.to_string()))
    })
    .map_err(err)
}

/// Packs an (H, W, 3) uint8 RGB array as the engine's RGBA words.
fn packed(img: &PyReadonlyArray3<'_, u8>) -> PyResult<(Vec<u32>, usize, usize)> {
    let s = img.shape();
    if s.len() != 3 || s[2] != 3 || s[0] < 16 || s[1] < 16 {
        return Err(PyValueError::new_err(format!(
            "image must be (H, W, 3) uint8 RGB, got {s:?}"
        )));
    }
    let a = img.as_array();
    let mut rgba = Vec::with_capacity(s[0] * s[1] * 4);
    for y in 0..s[0] {
        for x in 0..s[1] {
            rgba.extend_from_slice(&[a[[y, x, 0]], a[[y, x, 1]], a[[y, x, 2]], 255]);
        }
    }
    Ok((homview::features::pyramid::pack_rgba(&rgba), s[1], s[0]))
}

/// Key-frame homography from RGB image A to B: (3x3 array, info dict).
#[pyfunction]
#[pyo3(signature = (img_a, img_b, *, backend = "auto"))]
fn homography<'py>(
    py: Python<'py>,
    img_a: PyReadonlyArray3<'py, u8>,
    img_b: PyReadonlyArray3<'py, u8>,
    backend: &str,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Py<PyDict>)> {
    let (a, wa, ha) = packed(&img_a)?;
    let (b, wb, hb) = packed(&img_b)?;
    let compute = compute(backend)?;
    let e = py
        .allow_threads(|| -> homview::Result<_> {
            let mut he = homview::fhe::KeyframeEstimator::new(compute, Default::default());
            let fa = he.features(&a, wa, ha)?;
            let fb = he.features(&b, wb, hb)?;
            Ok(he.estimate(&fa, &fb, &[], &[], wa, ha)?)
        })
        .map_err(err)?;
    let h = numpy::PyArray1::from_vec(py, e.h.to_row_major().to_vec()).reshape([3, 3])?;
    let info = PyDict::new(py);
    info.set_item("ok", e.ok())?;
    info.set_item("inliers", e.inliers)?;
    info.set_item("matches", e.matches)?;
    info.set_item("reason", e.rejection.as_ref().map(|r| r.to_string()))?;
    Ok((h, info.unbind()))
}

/// Reads an image file as an (H, W, 3) uint8 array, RGB (or BGR with `bgr=True`).
#[pyfunction]
#[pyo3(signature = (path, *, bgr = false))]
fn load_image<'py>(
    py: Python<'py>,
    path: PathBuf,
    bgr: bool,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let f = homview::io::frames::decode_image(&path, None).map_err(err)?;
    image_array(py, &f.rgba, f.width as usize, f.height as usize, bgr)
}

/// RGBA8 pixels as an (H, W, 3) uint8 array, RGB (or BGR with `bgr`).
pub(crate) fn image_array<'py>(
    py: Python<'py>,
    rgba: &[u8],
    w: usize,
    h: usize,
    bgr: bool,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let mut out = vec![0u8; w * h * 3];
    for (o, px) in out.chunks_exact_mut(3).zip(rgba.chunks_exact(4)) {
        if bgr {
            o.copy_from_slice(&[px[2], px[1], px[0]]);
        } else {
            o.copy_from_slice(&px[..3]);
        }
    }
    numpy::PyArray1::from_vec(py, out).reshape([h, w, 3])
}

/// The extension module behind the `homview` package.
#[pymodule]
fn _homview(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Tracker>()?;
    m.add_class::<live::Engine>()?;
    m.add_class::<live::VideoSource>()?;
    m.add_function(wrap_pyfunction!(track_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_json, m)?)?;
    m.add_function(wrap_pyfunction!(homography, m)?)?;
    m.add_function(wrap_pyfunction!(load_image, m)?)?;
    Ok(())
}
