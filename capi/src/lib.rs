//! The C ABI of HomView (`libhomview.so`, `libhomview.a`, `include/homview.h`): an engine (one
//! device and its kernels, shared), trackers made on it, each stepped with one frame and its
//! detections, and the rows it decided read back into a buffer the caller owns.
//!
//! Every call returns an [`HvStatus`]; on an error [`hv_last_error`] gives the message (per
//! thread). Nothing panics across the boundary: a panic inside is caught and returned as
//! `HV_ERROR_INTERNAL`. Threads: an engine may be used by any number of threads at once (its
//! trackers share it); one tracker by one thread at a time (trackers of one engine on
//! different threads at once is the intended use). A tracker keeps its engine's device alive,
//! so engine and trackers may be freed in any order.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use homview_core::detection::{Detection, TrackRow};
use homview_core::geometry::BoxLTWH;
use homview_core::gpu::{Backend, Compute};
use homview_core::run::Tracker;
use homview_core::track::TrackOptions;

mod batch;
pub use batch::{hv_engine_batch_streams, hv_trackers_step, HvStepItem};

/// What a call did.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HvStatus {
    /// Done.
    HvOk = 0,
    /// A required pointer was null.
    HvErrorNull = 1,
    /// An argument is out of range or malformed (a size, a stride, a box, a setting).
    HvErrorInvalid = 2,
    /// The device could not be opened or failed.
    HvErrorDevice = 3,
    /// The caller's buffer is too small; the count needed was written.
    HvErrorBufferTooSmall = 4,
    /// A bug in HomView (a caught panic); the object should not be used further.
    HvErrorInternal = 5,
}

/// How a frame's pixels are laid out: 8 bits a channel, rows `stride` bytes apart.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HvPixelFormat {
    /// R, G, B.
    HvRgb = 0,
    /// B, G, R (OpenCV's order).
    HvBgr = 1,
    /// R, G, B, A (alpha ignored).
    HvRgba = 2,
}

/// One detection: its box in pixels (left, top, width, height, as MOTChallenge files and
/// DeepStream's `NvMOTRect` give it), a score in [0, 1], a class id.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct HvDetection {
    /// Left edge.
    pub left: f64,
    /// Top edge.
    pub top: f64,
    /// Width.
    pub width: f64,
    /// Height.
    pub height: f64,
    /// Confidence.
    pub score: f32,
    /// Class id (any integer; 0 when the detector has one class).
    pub class_id: i32,
}

/// The library's detection for `d` (its frame is set by the step).
fn detection_of(d: &HvDetection) -> Detection {
    Detection {
        frame: 0,
        bbox: BoxLTWH {
            left: d.left,
            top: d.top,
            width: d.width,
            height: d.height,
        },
        score: d.score,
        class: d.class_id,
    }
}

/// One row the tracker decided: the frame it is for (1-based, in step order), the track id,
/// the box as HomView reports it, the detection's score and class.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct HvTrack {
    /// The frame, counted from 1 in the order frames were stepped.
    pub frame: u32,
    /// The track's id (from 1).
    pub id: u32,
    /// Left.
    pub left: f64,
    /// Top.
    pub top: f64,
    /// Width.
    pub width: f64,
    /// Height.
    pub height: f64,
    /// The score of the detection matched (0 for a track reported while briefly missed).
    pub score: f32,
    /// Class id.
    pub class_id: i32,
}

/// An open device (or the CPU twins) with its compiled kernels.
pub struct HvEngine {
    compute: Compute,
}

/// A live tracker (online camera motion, no look-ahead) for one stream.
pub struct HvTracker {
    // Declared first, dropped first: it borrows `compute` below.
    tracker: Tracker<'static>,
    /// The engine's device, owned here too so the tracker outlives a freed engine.
    compute: Box<Compute>,
    opts: TrackOptions,
    size: (usize, usize),
    /// The rows the last step decided, sorted by id.
    rows: Vec<TrackRow>,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(message: &str) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
}

/// Runs `f`, turning its error and any panic into a status (the message kept for
/// [`hv_last_error`]).
fn guarded(f: impl FnOnce() -> Result<(), (HvStatus, String)>) -> HvStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => {
            set_error("");
            HvStatus::HvOk
        }
        Ok(Err((status, message))) => {
            set_error(&message);
            status
        }
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            set_error(&format!(
                "internal error (a bug in HomView, please report it): {what}"
            ));
            HvStatus::HvErrorInternal
        }
    }
}

fn invalid(message: impl Into<String>) -> (HvStatus, String) {
    (HvStatus::HvErrorInvalid, message.into())
}

fn null(what: &str) -> (HvStatus, String) {
    (HvStatus::HvErrorNull, format!("{what} is a null pointer"))
}

/// # Safety
/// `s` is null or a NUL-terminated string.
unsafe fn opt_str<'a>(s: *const c_char, what: &str) -> Result<Option<&'a str>, (HvStatus, String)> {
    if s.is_null() {
        return Ok(None);
    }
    CStr::from_ptr(s)
        .to_str()
        .map(Some)
        .map_err(|_| invalid(format!("{what} is not UTF-8")))
}

/// The message of the last failed call on this thread ("" after a success). The pointer stays
/// valid until the next call on this thread.
#[no_mangle]
pub extern "C" fn hv_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Opens an engine: `backend` "auto" (a real GPU, else the CPU twins), "gpu" or "cpu" (null:
/// "auto"); `adapter` a substring of the adapter's name, or null. Free with
/// [`hv_engine_free`].
///
/// # Safety
/// `backend` and `adapter` are null or NUL-terminated strings; `out` points to writable
/// storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn hv_engine_open(
    backend: *const c_char,
    adapter: *const c_char,
    out: *mut *mut HvEngine,
) -> HvStatus {
    guarded(|| {
        if out.is_null() {
            return Err(null("out"));
        }
        let backend = match opt_str(backend, "backend")?.unwrap_or("auto") {
            "auto" => Backend::Auto,
            "gpu" => Backend::Gpu,
            "cpu" => Backend::Cpu,
            other => {
                return Err(invalid(format!(
                    "backend {other:?}: expected auto, gpu or cpu"
                )))
            }
        };
        let adapter = opt_str(adapter, "adapter")?;
        let compute = Compute::open(backend, adapter)
            .map_err(|e| (HvStatus::HvErrorDevice, e.to_string()))?;
        *out = Box::into_raw(Box::new(HvEngine { compute }));
        Ok(())
    })
}

/// Frees an engine (null: nothing). Its trackers stay usable until freed.
///
/// # Safety
/// `engine` is null or came from [`hv_engine_open`] and is not used again.
#[no_mangle]
pub unsafe extern "C" fn hv_engine_free(engine: *mut HvEngine) {
    if !engine.is_null() {
        drop(Box::from_raw(engine));
    }
}

/// Makes a tracker for `width` x `height` frames at `fps` frames per second on `engine`, with
/// the settings of `config_toml` (TOML text as `homview config` prints it, or the path of such
/// a file, as `homview tune --out` writes; null for the defaults) and each frame decided
/// `latency` frames late (0: at once). Free with [`hv_tracker_free`].
///
/// # Safety
/// `engine` came from [`hv_engine_open`]; `config_toml` is null or a NUL-terminated string;
/// `out` points to writable storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_new(
    engine: *const HvEngine,
    width: u32,
    height: u32,
    fps: f64,
    config_toml: *const c_char,
    latency: u32,
    out: *mut *mut HvTracker,
) -> HvStatus {
    tracker_new(
        engine,
        (width, height),
        fps,
        config_toml,
        latency,
        false,
        out,
    )
}

/// As [`hv_tracker_new`], for detections without frames (a ground station that receives the
/// drone's boxes but not its video): the camera's motion comes from the boxes, there is no
/// built-in appearance, and [`hv_tracker_step`] takes null `pixels` (pixels given are not
/// read). The rows are those of `homview track --det FILE --size WxH --online`.
///
/// # Safety
/// As [`hv_tracker_new`].
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_new_frameless(
    engine: *const HvEngine,
    width: u32,
    height: u32,
    fps: f64,
    config_toml: *const c_char,
    latency: u32,
    out: *mut *mut HvTracker,
) -> HvStatus {
    tracker_new(
        engine,
        (width, height),
        fps,
        config_toml,
        latency,
        true,
        out,
    )
}

/// [`hv_tracker_new`] and [`hv_tracker_new_frameless`]: `frameless` says which.
///
/// # Safety
/// As [`hv_tracker_new`].
unsafe fn tracker_new(
    engine: *const HvEngine,
    (width, height): (u32, u32),
    fps: f64,
    config_toml: *const c_char,
    latency: u32,
    frameless: bool,
    out: *mut *mut HvTracker,
) -> HvStatus {
    guarded(|| {
        if engine.is_null() {
            return Err(null("engine"));
        }
        if out.is_null() {
            return Err(null("out"));
        }
        if !(16..=16384).contains(&width) || !(16..=16384).contains(&height) {
            return Err(invalid(format!(
                "frame size {width}x{height}: expected 16 to 16384 pixels a side"
            )));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(invalid(format!("fps {fps}: expected a positive number")));
        }
        if latency > 10_000 {
            return Err(invalid(format!("latency {latency} frames: at most 10000")));
        }
        let config = match opt_str(config_toml, "config_toml")? {
            // One line naming a file: the settings file.
            Some(text) if !text.contains('\n') && std::path::Path::new(text).is_file() => {
                homview_core::Config::from_toml_file(std::path::Path::new(text))
                    .map_err(|e| invalid(format!("config_toml: {e}")))?
            }
            // One line that reads as a path, not as settings (no `=`, no `[table]`): a file
            // that is not there.
            Some(text) if looks_like_path(text) => {
                return Err(invalid(format!(
                    "config_toml: {text}: no such settings file (give TOML text or the path \
                     of a file that exists)"
                )))
            }
            Some(text) => homview_core::Config::from_toml_str(text)
                .map_err(|e| invalid(format!("config_toml: {e}")))?,
            None => homview_core::Config::default(),
        };
        let opts = TrackOptions {
            latency: latency as usize,
            frameless,
            ..TrackOptions::from_config(&config, Some(fps as f32))
        };
        let compute = Box::new((*engine).compute.clone());
        let size = (width as usize, height as usize);
        let tracker = new_tracker(&compute, &opts, size);
        *out = Box::into_raw(Box::new(HvTracker {
            tracker,
            compute,
            opts,
            size,
            rows: Vec::new(),
        }));
        Ok(())
    })
}

/// Whether `text` is one line that names a file rather than holding settings: no `=` and no
/// `[table]` header, and something a path has (a `/`, or a `.toml` ending).
fn looks_like_path(text: &str) -> bool {
    let t = text.trim();
    !t.is_empty()
        && !t.contains(['\n', '='])
        && !t.starts_with('[')
        && (t.contains('/') || t.ends_with(".toml"))
}

/// A tracker borrowing `compute`, which its owner keeps at a fixed address (a box) for as
/// long as the tracker lives.
fn new_tracker(compute: &Compute, opts: &TrackOptions, (w, h): (usize, usize)) -> Tracker<'static> {
    // SAFETY: the compute lives in a Box owned by the same HvTracker, dropped after the
    // tracker (field order), and never moved or replaced while the tracker exists.
    let compute: &'static Compute = unsafe { &*(compute as *const Compute) };
    Tracker::with_options(compute, opts, w, h)
}

/// Frees a tracker (null: nothing).
///
/// # Safety
/// `tracker` is null or came from [`hv_tracker_new`] and is not used again.
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_free(tracker: *mut HvTracker) {
    if !tracker.is_null() {
        drop(Box::from_raw(tracker));
    }
}

/// Tracks one frame: `pixels` (`height` rows of `stride` bytes each, laid out as `format`, an
/// `HvPixelFormat` value; any other number is refused)
/// and its `count` detections. Afterwards `*decided` (when not null) holds how many rows the
/// frame decided (with a latency, those of the frame `latency` steps back; none while the
/// window fills); read them with [`hv_tracker_rows`]. A failed step changes nothing: the same
/// frame may be stepped again. A tracker from [`hv_tracker_new_frameless`] takes null `pixels`
/// (and does not read any given).
///
/// # Safety
/// `tracker` came from [`hv_tracker_new`] or [`hv_tracker_new_frameless`]; `pixels` points to
/// `stride * height` readable bytes (or is null for a frameless tracker); `detections` to
/// `count` readable detections (may be null when `count` is 0); `decided` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_step(
    tracker: *mut HvTracker,
    pixels: *const u8,
    stride: usize,
    format: u32,
    detections: *const HvDetection,
    count: usize,
    decided: *mut usize,
) -> HvStatus {
    guarded(|| step_one(tracker, pixels, stride, format, detections, count, decided))
}

/// The pixel format a caller passed as its number (C lets any integer through an enum
/// parameter), or the error naming it.
fn pixel_format(raw: u32) -> Result<HvPixelFormat, (HvStatus, String)> {
    match raw {
        0 => Ok(HvPixelFormat::HvRgb),
        1 => Ok(HvPixelFormat::HvBgr),
        2 => Ok(HvPixelFormat::HvRgba),
        n => Err(invalid(format!(
            "pixel format {n}: expected HV_RGB (0), HV_BGR (1) or HV_RGBA (2)"
        ))),
    }
}

/// [`hv_tracker_step`]'s work, its errors as (status, message).
///
/// # Safety
/// As [`hv_tracker_step`].
unsafe fn step_one(
    tracker: *mut HvTracker,
    pixels: *const u8,
    stride: usize,
    format: u32,
    detections: *const HvDetection,
    count: usize,
    decided: *mut usize,
) -> Result<(), (HvStatus, String)> {
    {
        if tracker.is_null() {
            return Err(null("tracker"));
        }
        if detections.is_null() && count > 0 {
            return Err(null("detections"));
        }
        let t = &mut *tracker;
        let packed = if t.tracker.needs_frames() {
            if pixels.is_null() {
                return Err((
                    HvStatus::HvErrorNull,
                    "pixels is null, but this tracker looks at the pixels (homographies or the \
                     built-in appearance); hv_tracker_new_frameless makes one that tracks from \
                     the boxes alone"
                        .into(),
                ));
            }
            packed_frame(t, pixels, stride, format)?
        } else {
            // Nothing looks at the pixels (frameless): an empty frame, `pixels` not read.
            Vec::new()
        };
        let dets: Vec<Detection> = if count == 0 {
            Vec::new()
        } else {
            std::slice::from_raw_parts(detections, count)
                .iter()
                .map(detection_of)
                .collect()
        };
        t.tracker
            .step_packed(packed, &dets)
            .map_err(|e| invalid(e.to_string()))?;
        let mut rows = t.tracker.delayed().to_vec();
        rows.sort_by_key(|r| r.id);
        t.rows = rows;
        if !decided.is_null() {
            *decided = t.rows.len();
        }
        Ok(())
    }
}

/// The frame at `pixels` (rows `stride` bytes apart, laid out as `format`) checked against the
/// tracker's size and packed as the tracker takes it.
///
/// # Safety
/// `pixels` points to `stride * height` readable bytes.
unsafe fn packed_frame(
    t: &HvTracker,
    pixels: *const u8,
    stride: usize,
    format: u32,
) -> Result<Vec<u32>, (HvStatus, String)> {
    let (w, h) = t.size;
    let format = pixel_format(format)?;
    let channels = match format {
        HvPixelFormat::HvRgb | HvPixelFormat::HvBgr => 3,
        HvPixelFormat::HvRgba => 4,
    };
    if stride < w * channels {
        return Err(invalid(format!(
            "stride {stride} bytes: a row of {w} pixels of {channels} bytes needs at least {}",
            w * channels
        )));
    }
    // The frame's extent in bytes, in checked arithmetic: an absurd stride is an error.
    let extent = stride
        .checked_mul(h - 1)
        .and_then(|b| b.checked_add(w * channels))
        .filter(|&b| b <= isize::MAX as usize)
        .ok_or_else(|| {
            invalid(format!(
                "stride {stride} bytes: {h} rows of it do not fit in memory"
            ))
        })?;
    let src = std::slice::from_raw_parts(pixels, extent);
    Ok(to_packed(src, stride, format, (w, h)))
}

/// The frame `src` (rows `stride` bytes apart, laid out as `format`) packed one RGBA pixel
/// per `u32` (R in the low byte, alpha 255), as the tracker takes it: one pass, no second
/// copy.
fn to_packed(src: &[u8], stride: usize, format: HvPixelFormat, (w, h): (usize, usize)) -> Vec<u32> {
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &src[y * stride..];
        match format {
            HvPixelFormat::HvRgb => out.extend(
                row[..w * 3]
                    .chunks_exact(3)
                    .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 255])),
            ),
            HvPixelFormat::HvBgr => out.extend(
                row[..w * 3]
                    .chunks_exact(3)
                    .map(|p| u32::from_le_bytes([p[2], p[1], p[0], 255])),
            ),
            HvPixelFormat::HvRgba => out.extend(
                row[..w * 4]
                    .chunks_exact(4)
                    .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 255])),
            ),
        }
    }
    out
}

/// Copies the rows the last step decided into `out` (room for `capacity`), sorted by id, and
/// writes how many to `*written`. With too little room nothing is copied, `*written` is the
/// count needed and the status `HV_ERROR_BUFFER_TOO_SMALL`.
///
/// # Safety
/// `tracker` came from [`hv_tracker_new`]; `out` points to `capacity` writable rows (may be
/// null when `capacity` is 0); `written` is writable.
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_rows(
    tracker: *const HvTracker,
    out: *mut HvTrack,
    capacity: usize,
    written: *mut usize,
) -> HvStatus {
    guarded(|| {
        if tracker.is_null() {
            return Err(null("tracker"));
        }
        if written.is_null() {
            return Err(null("written"));
        }
        let rows = &(*tracker).rows;
        *written = rows.len();
        if rows.len() > capacity {
            return Err((
                HvStatus::HvErrorBufferTooSmall,
                format!("{} rows, room for {capacity}", rows.len()),
            ));
        }
        if rows.is_empty() {
            return Ok(());
        }
        if out.is_null() {
            return Err(null("out"));
        }
        let dst = std::slice::from_raw_parts_mut(out, rows.len());
        for (d, r) in dst.iter_mut().zip(rows) {
            *d = HvTrack {
                frame: r.frame,
                id: r.id,
                left: r.bbox.left,
                top: r.bbox.top,
                width: r.bbox.width,
                height: r.bbox.height,
                score: r.score,
                class_id: r.class,
            };
        }
        Ok(())
    })
}

/// At the end of a stream with a latency: decides the frames still held back, with what is
/// known, and leaves all their rows (frame by frame, each sorted by id) for
/// [`hv_tracker_rows`]; `*decided` gets how many.
///
/// # Safety
/// `tracker` came from [`hv_tracker_new`]; `decided` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_flush(
    tracker: *mut HvTracker,
    decided: *mut usize,
) -> HvStatus {
    guarded(|| {
        if tracker.is_null() {
            return Err(null("tracker"));
        }
        let t = &mut *tracker;
        let mut rows = Vec::new();
        for mut frame in t.tracker.finish_delayed() {
            frame.sort_by_key(|r| r.id);
            rows.extend(frame);
        }
        t.rows = rows;
        if !decided.is_null() {
            *decided = t.rows.len();
        }
        Ok(())
    })
}

/// Starts the tracker over (no tracks, frame numbering from 1), with the same settings.
///
/// # Safety
/// `tracker` came from [`hv_tracker_new`].
#[no_mangle]
pub unsafe extern "C" fn hv_tracker_reset(tracker: *mut HvTracker) -> HvStatus {
    guarded(|| {
        if tracker.is_null() {
            return Err(null("tracker"));
        }
        let t = &mut *tracker;
        t.tracker = new_tracker(&t.compute, &t.opts, t.size);
        t.rows.clear();
        Ok(())
    })
}

#[cfg(test)]
mod tests;
