//! The element's implementation: its properties, caps, events and the per-buffer step.

use std::sync::{LazyLock, Mutex};

use gst::glib;
use gst::prelude::*;
use gst::subclass::prelude::*;
use gst_base::subclass::prelude::*;
use gst_video::prelude::*;
use gst_video::VideoRegionOfInterestMeta;

use homview::gpu::Backend;
use homview::io::det_stream::DetSource;
use homview::io::detections::{DetFormat, FrameSpace};
use homview::run::Tracker;
use homview::track::TrackOptions;
use homview::{Detection, Engine, TrackRow};

use crate::rois::{self, TrackOut};

static CAT: LazyLock<gst::DebugCategory> = LazyLock::new(|| {
    gst::DebugCategory::new(
        "homviewtrack",
        gst::DebugColorFlags::empty(),
        Some("HomView multi-object tracker"),
    )
});

/// The properties, as set.
#[derive(Clone, Debug)]
struct Settings {
    config: Option<String>,
    backend: String,
    adapter: Option<String>,
    detections: Option<String>,
    results: Option<String>,
    raw_boxes: bool,
    classes: Option<String>,
    draw: bool,
    latency: u32,
    det_wait_ms: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            config: None,
            backend: "auto".into(),
            adapter: None,
            detections: None,
            results: None,
            raw_boxes: false,
            classes: None,
            draw: false,
            latency: 0,
            det_wait_ms: 1000,
        }
    }
}

/// What a running element keeps (from `start` to `stop`).
struct State {
    settings: Settings,
    config: homview::Config,
    engine: &'static Engine,
    classes: Option<Vec<i32>>,
    info: Option<gst_video::VideoInfo>,
    /// Made at the first buffer of a size; dropped by a flush or a size change.
    tracker: Option<Tracker<'static>>,
    /// Where the `detections` property's come from: a file read whole, or a detector streaming
    /// them (FIFO, tcp, udp), opened at the first caps.
    source: Option<DetSource>,
    /// The 0-based frame number of the next buffer (`None` after a flush: from its timestamp).
    next_frame: Option<u64>,
    /// Rows for the `results` file.
    rows: Vec<TrackRow>,
    /// A bad ROI meta was said once already.
    warned_meta: bool,
    /// With `draw`: the last [`TRAIL`] + 1 frames' rows and H(t-1 -> t), for the trails.
    drawn: std::collections::VecDeque<(Vec<TrackRow>, homview::geometry::Homography)>,
    /// Buffers tracked whose rows are not decided yet (`latency`).
    held: std::collections::VecDeque<Held>,
    /// Buffers whose rows are decided, to go out.
    ready: std::collections::VecDeque<(Held, Vec<TrackRow>)>,
}

/// How long a frame waits for other elements' frames to share a GPU submission (as
/// `homview track --jobs` waits).
const GATHER_WINDOW: std::time::Duration = std::time::Duration::from_micros(500);

/// Started `homviewtrack` elements per engine (by its address): on a GPU their frames are
/// gathered into shared submissions ([`Engine::batch_streams`]).
static STARTED: LazyLock<Mutex<std::collections::HashMap<usize, usize>>> =
    LazyLock::new(Default::default);

/// One more (`+1`) or one fewer (`-1`) element on `engine`; tells the engine how many streams
/// to gather.
fn started(engine: &'static Engine, change: isize) {
    let mut m = STARTED.lock().unwrap();
    let n = m.entry(engine as *const Engine as usize).or_default();
    *n = n.saturating_add_signed(change);
    engine.batch_streams((*n).max(1), GATHER_WINDOW);
}

/// Frames of trail drawn behind each track (as `homview track --render` draws them).
const TRAIL: usize = 30;

/// The `homviewtrack` element.
#[derive(Default)]
pub struct HomViewTrack {
    settings: Mutex<Settings>,
    state: Mutex<Option<State>>,
}

impl HomViewTrack {
    /// The frame number of a buffer at `pts` after a flush: its time times the frame rate.
    fn frame_at(info: &gst_video::VideoInfo, pts: Option<gst::ClockTime>) -> u64 {
        let fps = info.fps();
        match pts {
            Some(t) if fps.numer() > 0 && fps.denom() > 0 => {
                let n = t.nseconds() as u128 * fps.numer() as u128;
                let d = 1_000_000_000u128 * fps.denom() as u128;
                ((n + d / 2) / d) as u64
            }
            _ => 0,
        }
    }

    /// The detections of the `detections` property for a `width` x `height` stream: a
    /// detector's stream (`-`, a FIFO, `tcp://`, `udp://`), each frame waiting at most
    /// `wait_ms` for its line, or a file in any format `homview track --det` reads.
    fn open_source(
        path: &str,
        width: u32,
        height: u32,
        classes: Option<&[i32]>,
        wait_ms: u32,
    ) -> Result<DetSource, String> {
        let spec = std::path::Path::new(path);
        if homview::io::det_stream::is_stream(spec) {
            let stream = homview::io::det_stream::DetStream::open(spec, 1)?;
            return Ok(DetSource::Stream {
                stream: std::sync::Arc::new(stream),
                index: 1,
                wait: std::time::Duration::from_millis(u64::from(wait_ms)),
                classes: classes.map(<[i32]>::to_vec),
            });
        }
        let space = FrameSpace {
            frames: u32::MAX,
            width,
            height,
        };
        let read = homview::run::input::read_detections(spec, DetFormat::Auto, space, classes)
            .map_err(|e| e.to_string())?;
        let mut rows = read.rows;
        // By frame, each frame's in the file's order (the order the command line tracks).
        rows.sort_by_key(|d| d.frame);
        Ok(DetSource::File(rows))
    }
}

#[glib::object_subclass]
impl ObjectSubclass for HomViewTrack {
    const NAME: &'static str = "GstHomViewTrack";
    type Type = super::HomViewTrack;
    type ParentType = gst_base::BaseTransform;
}

impl ObjectImpl for HomViewTrack {
    fn properties() -> &'static [glib::ParamSpec] {
        static PROPERTIES: LazyLock<Vec<glib::ParamSpec>> = LazyLock::new(|| {
            vec![
                glib::ParamSpecString::builder("config")
                    .nick("Settings file")
                    .blurb("A TOML settings file, as homview track --config reads (homview config prints every setting)")
                    .build(),
                glib::ParamSpecString::builder("backend")
                    .nick("Backend")
                    .blurb("auto (a GPU when one exists, else the CPU twins), gpu or cpu")
                    .default_value(Some("auto"))
                    .build(),
                glib::ParamSpecString::builder("adapter")
                    .nick("Adapter")
                    .blurb("The GPU adapter to use: a substring of its name (homview info lists it); default: the first, or HOMVIEW_ADAPTER")
                    .build(),
                glib::ParamSpecString::builder("detections")
                    .nick("Detections file")
                    .blurb("Detections for pipelines without a detector element: any file homview track --det reads, matched by frame number, or a detector's stream of JSON lines (-, a FIFO, tcp://HOST:PORT[?listen], udp://HOST:PORT) matched by frame number or time (ROI metas are then not read)")
                    .build(),
                glib::ParamSpecString::builder("results")
                    .nick("Results file")
                    .blurb("Write the tracks as MOTChallenge rows to this file at the end of the stream (written whole, then renamed)")
                    .build(),
                glib::ParamSpecBoolean::builder("raw-boxes")
                    .nick("Raw boxes")
                    .blurb("Report the detections' boxes instead of the motion model's placed boxes")
                    .default_value(false)
                    .build(),
                glib::ParamSpecBoolean::builder("draw")
                    .nick("Draw")
                    .blurb("Draw the tracks onto the frames: boxes, ids and classes, trails that stay on the ground, as homview track --render draws them (packed RGB formats: put videoconvert before it for YUV)")
                    .default_value(false)
                    .build(),
                glib::ParamSpecUInt::builder("latency")
                    .nick("Latency")
                    .blurb("Frames each buffer is held so that it leaves with its decided tracks (a track missed and found again within them filled in, as homview track --online --latency N); timestamps kept; 0: as tracked")
                    .maximum(1000)
                    .default_value(0)
                    .build(),
                glib::ParamSpecUInt::builder("det-wait")
                    .nick("Detections wait")
                    .blurb("Streamed detections: how long (ms) a frame waits for its line; a frame whose line does not come in time is tracked with none")
                    .maximum(600_000)
                    .default_value(1000)
                    .build(),
                glib::ParamSpecString::builder("classes")
                    .nick("Classes")
                    .blurb("Track only these classes, e.g. 1,4 (of the detections file's class numbers)")
                    .build(),
            ]
        });
        PROPERTIES.as_ref()
    }

    fn set_property(&self, _id: usize, value: &glib::Value, pspec: &glib::ParamSpec) {
        let mut s = self.settings.lock().unwrap();
        let text = || value.get::<Option<String>>().ok().flatten();
        match pspec.name() {
            "config" => s.config = text(),
            "backend" => s.backend = text().unwrap_or_else(|| "auto".into()),
            "adapter" => s.adapter = text(),
            "detections" => s.detections = text(),
            "results" => s.results = text(),
            "raw-boxes" => s.raw_boxes = value.get().unwrap_or(false),
            "classes" => s.classes = text(),
            "draw" => s.draw = value.get().unwrap_or(false),
            "latency" => s.latency = value.get().unwrap_or(0),
            "det-wait" => s.det_wait_ms = value.get().unwrap_or(1000),
            other => gst::warning!(CAT, imp = self, "no property {other}"),
        }
    }

    fn property(&self, _id: usize, pspec: &glib::ParamSpec) -> glib::Value {
        let s = self.settings.lock().unwrap();
        match pspec.name() {
            "config" => s.config.to_value(),
            "backend" => s.backend.to_value(),
            "adapter" => s.adapter.to_value(),
            "detections" => s.detections.to_value(),
            "results" => s.results.to_value(),
            "raw-boxes" => s.raw_boxes.to_value(),
            "classes" => s.classes.to_value(),
            "draw" => s.draw.to_value(),
            "latency" => s.latency.to_value(),
            "det-wait" => s.det_wait_ms.to_value(),
            _ => None::<String>.to_value(),
        }
    }
}

impl GstObjectImpl for HomViewTrack {}

impl ElementImpl for HomViewTrack {
    fn metadata() -> Option<&'static gst::subclass::ElementMetadata> {
        static META: LazyLock<gst::subclass::ElementMetadata> = LazyLock::new(|| {
            gst::subclass::ElementMetadata::new(
                "HomView tracker",
                "Filter/Analyzer/Video",
                "Tracks the objects of a video from a moving camera: detections from ROI metas or a file in, track ids on the ROI metas and an element message per frame out",
                "HomView developers",
            )
        });
        Some(&*META)
    }

    fn pad_templates() -> &'static [gst::PadTemplate] {
        static TEMPLATES: LazyLock<Vec<gst::PadTemplate>> = LazyLock::new(|| {
            let caps = gst_video::VideoCapsBuilder::new()
                .format_list(crate::frame::FORMATS.iter().copied())
                .build();
            vec![
                gst::PadTemplate::new(
                    "src",
                    gst::PadDirection::Src,
                    gst::PadPresence::Always,
                    &caps,
                )
                .unwrap(),
                gst::PadTemplate::new(
                    "sink",
                    gst::PadDirection::Sink,
                    gst::PadPresence::Always,
                    &caps,
                )
                .unwrap(),
            ]
        });
        TEMPLATES.as_ref()
    }
}

impl BaseTransformImpl for HomViewTrack {
    const MODE: gst_base::subclass::BaseTransformMode =
        gst_base::subclass::BaseTransformMode::AlwaysInPlace;
    const PASSTHROUGH_ON_SAME_CAPS: bool = false;
    const TRANSFORM_IP_ON_PASSTHROUGH: bool = false;

    fn start(&self) -> Result<(), gst::ErrorMessage> {
        let settings = self.settings.lock().unwrap().clone();
        let mut config = match &settings.config {
            Some(p) => homview::Config::from_toml_file(std::path::Path::new(p))
                .map_err(|e| gst::error_msg!(gst::ResourceError::Settings, ["config: {e}"]))?,
            None => homview::Config::default(),
        };
        if settings.raw_boxes {
            config.track.filtered_boxes = false;
        }
        let backend = match settings.backend.as_str() {
            "auto" => Backend::Auto,
            "gpu" => Backend::Gpu,
            "cpu" => Backend::Cpu,
            other => {
                return Err(gst::error_msg!(
                    gst::ResourceError::Settings,
                    ["backend {other:?}: expected auto, gpu or cpu"]
                ))
            }
        };
        let classes = match &settings.classes {
            None => None,
            Some(c) => Some(
                c.split(',')
                    .map(|x| x.trim().parse::<i32>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|_| {
                        gst::error_msg!(
                            gst::ResourceError::Settings,
                            ["classes {c:?}: expected whole numbers separated by commas, e.g. 1,4"]
                        )
                    })?,
            ),
        };
        let engine = Engine::shared_on(backend, settings.adapter.as_deref())
            .map_err(|e| gst::error_msg!(gst::ResourceError::OpenRead, ["backend: {e}"]))?;
        started(engine, 1);
        *self.state.lock().unwrap() = Some(State {
            settings,
            config,
            engine,
            classes,
            info: None,
            tracker: None,
            source: None,
            next_frame: Some(0),
            rows: Vec::new(),
            warned_meta: false,
            drawn: Default::default(),
            held: Default::default(),
            ready: Default::default(),
        });
        Ok(())
    }

    fn stop(&self) -> Result<(), gst::ErrorMessage> {
        if let Some(State {
            source: Some(DetSource::Stream { stream, .. }),
            ..
        }) = self.state.lock().unwrap().as_ref()
        {
            // Nothing waits for a line any more.
            stream.cancel();
        }
        if let Some(state) = self.state.lock().unwrap().take() {
            started(state.engine, -1);
        }
        Ok(())
    }

    fn set_caps(&self, incaps: &gst::Caps, _outcaps: &gst::Caps) -> Result<(), gst::LoggableError> {
        let info = gst_video::VideoInfo::from_caps(incaps)
            .map_err(|_| gst::loggable_error!(CAT, "caps {incaps} are not raw video"))?;
        let mut guard = self.state.lock().unwrap();
        let state = guard
            .as_mut()
            .ok_or_else(|| gst::loggable_error!(CAT, "caps before start"))?;
        if let Some(old) = &state.info {
            if (old.width(), old.height()) != (info.width(), info.height()) {
                gst::element_imp_warning!(
                    self,
                    gst::StreamError::Format,
                    [
                        "the frame size changed from {}x{} to {}x{}: tracking starts again (tracks and ids reset, never rescaled)",
                        old.width(),
                        old.height(),
                        info.width(),
                        info.height()
                    ]
                );
                state.tracker = None;
                state.drawn.clear();
            }
        }
        if state.settings.draw && crate::draw::channels(info.format()).is_none() {
            gst::element_imp_error!(
                self,
                gst::CoreError::Negotiation,
                ["draw=true draws on packed RGB frames, not {:?}: put videoconvert ! video/x-raw,format=RGBA before homviewtrack", info.format()]
            );
            return Err(gst::loggable_error!(CAT, "draw on {:?}", info.format()));
        }
        if state.source.is_none() {
            if let Some(path) = state.settings.detections.clone() {
                let opened = Self::open_source(
                    &path,
                    info.width(),
                    info.height(),
                    state.classes.as_deref(),
                    state.settings.det_wait_ms,
                );
                match opened {
                    Ok(f) => state.source = Some(f),
                    Err(e) => {
                        gst::element_imp_error!(
                            self,
                            gst::ResourceError::Read,
                            ["detections: {e}"]
                        );
                        return Err(gst::loggable_error!(CAT, "detections: {e}"));
                    }
                }
            }
        }
        state.info = Some(info);
        Ok(())
    }

    fn sink_event(&self, event: gst::Event) -> bool {
        match event.view() {
            gst::EventView::FlushStop(_) => {
                if let Some(state) = self.state.lock().unwrap().as_mut() {
                    // A seek or a flush: the frames that come are not the next ones.
                    state.tracker = None;
                    state.next_frame = None;
                    state.drawn.clear();
                    state.held.clear();
                    state.ready.clear();
                }
            }
            gst::EventView::Caps(c) => {
                // Frames of the old size still held leave, decided, before the new size.
                let resized = gst_video::VideoInfo::from_caps(c.caps())
                    .ok()
                    .is_some_and(|new| {
                        let guard = self.state.lock().unwrap();
                        guard
                            .as_ref()
                            .and_then(|s| s.info.as_ref())
                            .is_some_and(|old| {
                                (old.width(), old.height()) != (new.width(), new.height())
                            })
                    });
                if resized && self.drain().is_err() {
                    return false;
                }
            }
            gst::EventView::Eos(_) => {
                if self.drain().is_err() {
                    return false;
                }
                let written = match self.state.lock().unwrap().as_ref() {
                    Some(State {
                        settings:
                            Settings {
                                results: Some(path),
                                ..
                            },
                        rows,
                        ..
                    }) => homview::io::write::write_mot_results(std::path::Path::new(path), rows)
                        .map_err(|e| format!("results: {e}")),
                    _ => Ok(()),
                };
                if let Err(e) = written {
                    gst::element_imp_error!(self, gst::ResourceError::Write, ["{e}"]);
                }
            }
            _ => {}
        }
        self.parent_sink_event(event)
    }

    fn query(&self, direction: gst::PadDirection, query: &mut gst::QueryRef) -> bool {
        // With a latency, every buffer leaves `latency` frames late: a live pipeline's sink
        // must know, or it drops them as late.
        if direction == gst::PadDirection::Src {
            if let gst::QueryViewMut::Latency(q) = query.view_mut() {
                let mut upstream = gst::query::Latency::new();
                let sink = self.obj().static_pad("sink").expect("a sink pad");
                if !sink.peer_query(&mut upstream) {
                    return false;
                }
                let (live, min, max) = upstream.result();
                let held = {
                    let guard = self.state.lock().unwrap();
                    guard.as_ref().map_or(gst::ClockTime::ZERO, |s| {
                        let frames = u64::from(s.settings.latency);
                        let fps = s.info.as_ref().map(|i| i.fps());
                        match fps {
                            Some(f) if f.numer() > 0 && f.denom() > 0 => {
                                gst::ClockTime::from_nseconds(
                                    frames * 1_000_000_000 * f.denom() as u64 / f.numer() as u64,
                                )
                            }
                            _ => gst::ClockTime::ZERO,
                        }
                    })
                };
                q.set(live, min + held, max.map(|m| m + held));
                return true;
            }
        }
        BaseTransformImplExt::parent_query(self, direction, query)
    }

    fn submit_input_buffer(
        &self,
        _is_discont: bool,
        inbuf: gst::Buffer,
    ) -> Result<gst::FlowSuccess, gst::FlowError> {
        let mut guard = self.state.lock().unwrap();
        let state = guard.as_mut().ok_or(gst::FlowError::NotNegotiated)?;
        let held = self.track(state, inbuf)?;
        state.held.push_back(held);
        // With a latency of N, the rows just decided are those of the buffer N frames back.
        let decided = state.tracker.as_ref().map(|t| t.delayed().to_vec());
        if state.held.len() > state.settings.latency as usize {
            let front = state.held.pop_front().expect("one held");
            let rows = decided.unwrap_or_default();
            state.ready.push_back((front, rows));
        }
        Ok(gst::FlowSuccess::Ok)
    }

    fn generate_output(
        &self,
    ) -> Result<gst_base::subclass::base_transform::GenerateOutputSuccess, gst::FlowError> {
        use gst_base::subclass::base_transform::GenerateOutputSuccess;
        let mut guard = self.state.lock().unwrap();
        let state = guard.as_mut().ok_or(gst::FlowError::NotNegotiated)?;
        let Some((held, rows)) = state.ready.pop_front() else {
            return Ok(GenerateOutputSuccess::NoOutput);
        };
        let buf = self.decided(state, held, rows)?;
        drop(guard);
        Ok(GenerateOutputSuccess::Buffer(buf))
    }
}

/// One buffer tracked and waiting for its rows to be decided (`latency` frames later).
pub(super) struct Held {
    buffer: gst::Buffer,
    frame_no: u64,
    /// (track id, the place of its detection's ROI meta on the buffer) for every track that
    /// matched a meta in this frame.
    matches: Vec<(u32, usize)>,
    /// H(t-1 -> t) of this frame, for the drawn trails.
    to_prev: homview::geometry::Homography,
}

impl HomViewTrack {
    /// Tracks one buffer: its pixels and detections through the tracker.
    fn track(&self, state: &mut State, buf: gst::Buffer) -> Result<Held, gst::FlowError> {
        let info = state.info.clone().ok_or(gst::FlowError::NotNegotiated)?;
        let (w, h) = (info.width(), info.height());
        let frame_no = state
            .next_frame
            .unwrap_or_else(|| Self::frame_at(&info, buf.pts()));
        state.next_frame = Some(frame_no + 1);

        // The tracker, made at the first buffer of a size.
        let fps = info.fps();
        let rate =
            (fps.numer() > 0 && fps.denom() > 0).then(|| fps.numer() as f32 / fps.denom() as f32);
        let (config, engine, latency) = (&state.config, state.engine, state.settings.latency);
        let tracker = state.tracker.get_or_insert_with(|| {
            let opts = TrackOptions::from_config(config, rate);
            let t = engine.tracker_with_options(&opts, w as usize, h as usize);
            if latency > 0 {
                t.with_latency(latency as usize)
            } else {
                t
            }
        });

        // The pixels, packed for the tracker; converted only when it looks at them (without
        // homographies and appearance it does not).
        let packed = if !tracker.needs_frames() {
            Vec::new()
        } else {
            let frame =
                gst_video::VideoFrameRef::from_buffer_ref_readable(&buf, &info).map_err(|_| {
                    gst::element_imp_error!(
                        self,
                        gst::StreamError::Failed,
                        ["cannot map frame {}", frame_no + 1]
                    );
                    gst::FlowError::Error
                })?;
            let planes: Vec<&[u8]> = (0..frame.n_planes())
                .map(|p| frame.plane_data(p).unwrap_or(&[]))
                .collect();
            let strides: Vec<usize> = frame
                .plane_stride()
                .iter()
                .map(|&s| s.max(0) as usize)
                .collect();
            crate::frame::packed_rgba(info.format(), w as usize, h as usize, &planes, &strides)
                .ok_or_else(|| {
                    gst::element_imp_error!(
                        self,
                        gst::StreamError::Format,
                        [
                            "frame {}: format {:?} not taken",
                            frame_no + 1,
                            info.format()
                        ]
                    );
                    gst::FlowError::NotNegotiated
                })?
        };

        // The detections: the file's for this frame, else the buffer's ROI metas (told apart by
        // their place on the buffer: a detector may leave every id 0).
        let mut meta_at = Vec::new();
        let detections: Vec<Detection> = match &state.source {
            Some(source) => {
                // Lines keyed by time pair within half a frame interval.
                let fps = info.fps();
                let rate = if fps.numer() > 0 && fps.denom() > 0 {
                    fps.numer() as f64 / fps.denom() as f64
                } else {
                    30.0
                };
                let pts = buf.pts().map(|t| t.nseconds() as f64 * 1e-9);
                match source.frame(frame_no as u32 + 1, pts, 0.5 / rate) {
                    Some(d) => d.into_owned(),
                    None => {
                        gst::debug!(
                            CAT,
                            imp = self,
                            "frame {}: its detections did not come in time",
                            frame_no + 1
                        );
                        Vec::new()
                    }
                }
            }
            None => {
                let mut out = Vec::new();
                for (k, meta) in buf.iter_meta::<VideoRegionOfInterestMeta>().enumerate() {
                    match rois::detection_of(&meta) {
                        Ok(d) if state.classes.as_ref().is_none_or(|c| c.contains(&d.class)) => {
                            meta_at.push(k);
                            out.push(d);
                        }
                        Ok(_) => {}
                        Err(why) => {
                            if !state.warned_meta {
                                state.warned_meta = true;
                                gst::element_imp_warning!(
                                    self,
                                    gst::StreamError::Decode,
                                    [
                                        "frame {}: {why} (left out; later ones only in the debug log)",
                                        frame_no + 1
                                    ]
                                );
                            }
                            gst::debug!(CAT, imp = self, "frame {}: {why}", frame_no + 1);
                        }
                    }
                }
                out
            }
        };

        let tracker = state.tracker.as_mut().expect("made above");
        let matches = match tracker.step_packed(packed, &detections) {
            Ok(tracks) => tracks
                .iter()
                .filter_map(|t| Some((t.id, *meta_at.get(t.detection?)?)))
                .collect(),
            Err(e) => {
                gst::element_imp_error!(
                    self,
                    gst::StreamError::Failed,
                    ["frame {}: {e}", frame_no + 1]
                );
                return Err(gst::FlowError::Error);
            }
        };
        Ok(Held {
            buffer: buf,
            frame_no,
            matches,
            to_prev: tracker.homography(),
        })
    }

    /// A held buffer with its decided `rows`: the rows onto its metas (a matched detection's
    /// meta takes its track's id and, unless raw boxes are asked for, the track's placed box;
    /// every other row a meta of its own), drawn when asked, a message for the frame, and the
    /// rows kept for the results file.
    fn decided(
        &self,
        state: &mut State,
        held: Held,
        mut rows: Vec<TrackRow>,
    ) -> Result<gst::Buffer, gst::FlowError> {
        let info = state.info.clone().ok_or(gst::FlowError::NotNegotiated)?;
        let (w, h) = (info.width(), info.height());
        // In id order within the frame, as `homview track` writes its files.
        rows.sort_by_key(|r| r.id);
        let tracks: Vec<TrackOut> = rows
            .iter()
            .map(|r| {
                let matched = held.matches.iter().any(|m| m.0 == r.id);
                let b = r.bbox;
                TrackOut {
                    id: r.id,
                    class: r.class,
                    score: r.score,
                    state: match (matched, r.score > 0.0) {
                        (true, _) => "tracked",
                        (false, false) => "coasted",
                        (false, true) => "filled",
                    },
                    ltrb: [
                        b.left as f32,
                        b.top as f32,
                        (b.left + b.width) as f32,
                        (b.top + b.height) as f32,
                    ],
                }
            })
            .collect();
        let drawing = state.settings.draw.then(|| {
            state.drawn.push_back((rows.clone(), held.to_prev));
            // The newest frame and the TRAIL before it, as the renderer's trails reach back.
            if state.drawn.len() > TRAIL + 1 {
                state.drawn.pop_front();
            }
            crate::draw::renderer(&state.drawn, TRAIL)
        });
        if state.settings.results.is_some() {
            state.rows.extend(rows);
        }
        let raw = state.settings.raw_boxes;
        let frame_no = held.frame_no;
        let mut buffer = held.buffer;
        let buf = buffer.make_mut();
        if let Some((renderer, t)) = drawing {
            let mut frame = gst_video::VideoFrameRef::from_buffer_ref_writable(buf, &info)
                .map_err(|_| {
                    gst::element_imp_error!(
                        self,
                        gst::StreamError::Failed,
                        ["cannot map frame {} to draw", frame_no + 1]
                    );
                    gst::FlowError::Error
                })?;
            let stride = frame.plane_stride()[0].max(0) as usize;
            if let Ok(plane) = frame.plane_data_mut(0) {
                crate::draw::draw(plane, stride, info.format(), w, h, |img| {
                    renderer.draw(t, img)
                });
            }
        }
        let mut on_meta: Vec<Option<usize>> = Vec::new();
        let mut own_meta = vec![false; tracks.len()];
        for (t, tr) in tracks.iter().enumerate() {
            if let Some(&(_, k)) = held.matches.iter().find(|m| m.0 == tr.id) {
                if on_meta.len() <= k {
                    on_meta.resize(k + 1, None);
                }
                on_meta[k] = Some(t);
                own_meta[t] = true;
            }
        }
        for (k, mut meta) in buf.iter_meta_mut::<VideoRegionOfInterestMeta>().enumerate() {
            let Some(t) = on_meta.get(k).copied().flatten() else {
                continue;
            };
            for s in rois::track_params(&tracks[t]) {
                meta.add_param(s);
            }
            if let (false, Some(r)) = (raw, rois::rect_of(&tracks[t].ltrb, w, h)) {
                meta.set_rect(r);
            }
        }
        for (t, tr) in tracks.iter().enumerate() {
            if own_meta[t] {
                continue;
            }
            if let Some(r) = rois::rect_of(&tr.ltrb, w, h) {
                let mut meta = VideoRegionOfInterestMeta::add(buf, rois::TRACK_ROI_TYPE, r);
                for s in rois::track_params(tr) {
                    meta.add_param(s);
                }
            }
        }

        // One message per frame for applications that do not read metas.
        let f = |k: usize| -> gst::Array {
            gst::Array::new(tracks.iter().map(|t| f64::from(t.ltrb[k])))
        };
        let s = gst::Structure::builder("homview-tracks")
            .field("frame", frame_no + 1)
            .field("pts", buf.pts().map(|t| t.nseconds()).unwrap_or(u64::MAX))
            .field("ids", gst::Array::new(tracks.iter().map(|t| t.id as i32)))
            .field("classes", gst::Array::new(tracks.iter().map(|t| t.class)))
            .field(
                "scores",
                gst::Array::new(tracks.iter().map(|t| f64::from(t.score))),
            )
            .field("states", gst::Array::new(tracks.iter().map(|t| t.state)))
            .field("left", f(0))
            .field("top", f(1))
            .field("right", f(2))
            .field("bottom", f(3))
            .build();
        let _ = self
            .obj()
            .post_message(gst::message::Element::builder(s).src(&*self.obj()).build());
        Ok(buffer)
    }

    /// The buffers still held (a latency), decided with what is known, pushed downstream: at
    /// the end of the stream, and before a size change.
    fn drain(&self) -> Result<(), gst::FlowError> {
        let out = {
            let mut guard = self.state.lock().unwrap();
            let Some(state) = guard.as_mut() else {
                return Ok(());
            };
            let mut late = state
                .tracker
                .as_mut()
                .map(|t| t.finish_delayed())
                .unwrap_or_default()
                .into_iter();
            let held: Vec<Held> = state.held.drain(..).collect();
            let mut out = Vec::with_capacity(held.len());
            for hb in held {
                let rows = late.next().unwrap_or_default();
                out.push(self.decided(state, hb, rows)?);
            }
            out
        };
        let src = self.obj().static_pad("src").expect("a src pad");
        for b in out {
            src.push(b)?;
        }
        Ok(())
    }
}
