//! `homview track URL...`: live sources (see [`homview::io::live`]) tracked as frames arrive,
//! each stream on its own thread with its own run ([`homview::run::Run`], the camera stage
//! overlapping association) on one shared engine. Each frame's rows are written and flushed as the frame completes, into
//! `OUT_DIR/stream<k>.txt.live` (or `.jsonl.live`), renamed to `stream<k>.txt` when the stream
//! ends or the run is stopped by SIGINT / SIGTERM (exit 130 / 143); `--out-dir -` writes one
//! stream to standard output.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context};
use homview::gpu::Compute;
use homview::io::det_stream::DetSource;
use homview::io::live::{LiveOptions, LiveSource};
use homview::run::overlap::{drive, CameraFrame, StageWaits};
use homview::run::profile::{LatencyHistogram, StageMs};
use homview::run::{input, Run};

pub use super::live_out::OutFormat;
use super::live_out::{Sink, StreamOut};
use super::live_render::LiveRender;
use super::live_report::StreamReport;
use homview::track::TrackOptions;

/// What the live path needs of `homview track`'s arguments.
pub struct LiveArgs {
    /// The sources.
    pub inputs: Vec<String>,
    /// Output folder, or `-` for standard output.
    pub out_dir: PathBuf,
    /// Detections: a file (one stream) or a folder with `stream<k>.txt`, or a detection
    /// stream (`-`, a FIFO, `tcp://`, `udp://`: JSON lines, one per frame).
    pub det: Option<PathBuf>,
    /// How long a frame waits for its streamed detections, milliseconds (`--det-wait`).
    pub det_wait_ms: u64,
    /// Keep only detections of these classes (`--classes`).
    pub classes: Option<Vec<i32>>,
    /// How detection files are read (`--det-format`).
    pub det_format: homview::io::detections::DetFormat,
    /// External embeddings: a file (one stream) or a folder of `stream<k>.txt`.
    pub embeddings: Option<PathBuf>,
    /// How rows are written.
    pub format: OutFormat,
    /// Seconds to keep reopening a dropped source.
    pub reconnect: f64,
    /// Frames that may wait; the oldest beyond are dropped.
    pub max_lag: Option<usize>,
    /// Replace results that exist.
    pub force: bool,
    /// Where the profile JSON goes.
    pub profile: Option<PathBuf>,
    /// `--render DIR`: each stream drawn into `DIR/stream<k>.mp4` as it goes.
    pub render: Option<PathBuf>,
    /// How the rendered labels name classes.
    pub class_names: homview::render::ClassNames,
}

/// The signal that stopped the run (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
}

/// SIGINT and SIGTERM set [`SIGNAL`] instead of killing the process, so the current frame is
/// finished and every file closed complete.
fn catch_signals() {
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// The file path's flags a live run cannot honour, in the order `given` lists them, with why.
const FILE_ONLY: [(&str, &str); 3] = [
    ("--visdrone", "VisDrone results are written for files"),
    ("--shard", "a shard splits a dataset of files"),
    (
        "--skip-existing",
        "a live stream's results are new by nature",
    ),
];

/// An error naming the first flag of [`FILE_ONLY`] that was `given`.
pub fn refuse_file_only(given: [bool; FILE_ONLY.len()]) -> anyhow::Result<()> {
    if let Some((flag, why)) = FILE_ONLY
        .iter()
        .zip(given)
        .find(|(_, g)| *g)
        .map(|(f, _)| f)
    {
        bail!("{flag} is not available for live sources: {why}");
    }
    Ok(())
}

/// Tracks every live input at once; see the module documentation.
pub fn run(compute: &Compute, opts: &TrackOptions, a: &LiveArgs) -> anyhow::Result<ExitCode> {
    let stdout = a.out_dir == Path::new("-");
    if stdout && a.inputs.len() > 1 {
        bail!("--out-dir - writes one stream to standard output; give a folder for several");
    }
    if !stdout {
        std::fs::create_dir_all(&a.out_dir)
            .with_context(|| format!("--out-dir {}: cannot create it", a.out_dir.display()))?;
    }
    // One detection stream carries the lines of every video stream ("stream": k).
    let det_stream = match a
        .det
        .as_deref()
        .filter(|d| homview::io::det_stream::is_stream(d))
    {
        Some(d) if d == Path::new("-") && a.inputs.iter().any(|i| i == "-") => bail!(
            "--det -: the video comes from standard input: stream the detections over \
             tcp://, udp:// or a FIFO"
        ),
        Some(d) => Some(std::sync::Arc::new(
            homview::io::det_stream::DetStream::open(d, a.inputs.len()).map_err(|e| anyhow!(e))?,
        )),
        None => None,
    };
    let mut dets = Vec::new();
    for k in 0..a.inputs.len() {
        let name = format!("stream{}", k + 1);
        if let Some(stream) = &det_stream {
            dets.push(StreamDets::Ready(DetSource::Stream {
                stream: std::sync::Arc::clone(stream),
                index: k + 1,
                wait: Duration::from_millis(a.det_wait_ms),
                classes: a.classes.clone(),
            }));
            continue;
        }
        // The file path's input rule: located, read in any format, classes kept, notes said.
        let Some(det) = &a.det else {
            bail!("a live source has no det/det.txt: give its detections with --det")
        };
        let (file, format) = input::locate_named(&name, det, a.det_format, a.inputs.len() == 1)
            .map_err(|e| anyhow!(e))?;
        if input::needs_frame_size(&file, format)? {
            // YOLO's coordinates are fractions of the image: read at the first frame.
            dets.push(StreamDets::AtFirstFrame(file, format));
        } else {
            let space = homview::io::detections::FrameSpace {
                frames: u32::MAX,
                width: 0,
                height: 0,
            };
            dets.push(StreamDets::Ready(read_file_dets(&file, format, space, a)?));
        }
    }
    let mut embeddings = Vec::new();
    for k in 0..a.inputs.len() {
        embeddings.push(match &a.embeddings {
            Some(spec) => Some(std::sync::Arc::new(input::read_embeddings(
                spec,
                &format!("stream{}", k + 1),
            )?)),
            None => None,
        });
    }
    if let Some(dir) = &a.render {
        for k in 0..a.inputs.len() {
            let video = dir.join(format!("stream{}.mp4", k + 1));
            if video.exists() && !a.force {
                bail!(
                    "--render: {} exists (pass --force to replace it)",
                    video.display()
                );
            }
        }
    }
    let mut sinks = Vec::new();
    for k in 0..a.inputs.len() {
        sinks.push(Sink::open(
            &a.out_dir,
            &format!("stream{}", k + 1),
            a.format,
            a.force,
        )?);
    }
    let live_opts = LiveOptions {
        reconnect: Duration::from_secs_f64(a.reconnect.max(0.0)),
        max_lag: a.max_lag,
    };
    let mut sources = Vec::new();
    for (k, input) in a.inputs.iter().enumerate() {
        sources.push(LiveSource::open(input, live_opts)?);
        if !stdout {
            eprintln!("homview: stream{}: {input}", k + 1);
        }
    }
    // Streams tracked at once share the device: their frames go in shared submissions.
    if let Some(g) = compute.gpu() {
        g.gather_streams(sources.len(), super::track::GATHER_WINDOW);
    }
    catch_signals();
    let running = AtomicUsize::new(sources.len());
    let reports = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        let per_stream = sinks.into_iter().zip(&dets).zip(embeddings);
        for (k, (source, ((sink, det), emb))) in sources.iter().zip(per_stream).enumerate() {
            let (running, reports) = (&running, &reports);
            s.spawn(move || {
                let mut opts = opts.clone();
                opts.embeddings = emb;
                let r = track_stream(compute, &opts, a, k, source, sink, det);
                reports.lock().unwrap_or_else(|p| p.into_inner()).push(r);
                // The other streams' frames no longer wait for this one's.
                let left = running.fetch_sub(1, Ordering::SeqCst) - 1;
                if let Some(g) = compute.gpu() {
                    g.gather_streams(left.max(1), super::track::GATHER_WINDOW);
                }
            });
        }
        // Says what the sources noticed (data that is not video) as it happens, and stops
        // every source on a signal (the trackers finish the frame they are on).
        s.spawn(|| {
            while running.load(Ordering::SeqCst) > 0 {
                for (k, src) in sources.iter().enumerate() {
                    for note in src.take_notes() {
                        eprintln!("homview: stream{} ({}): {note}", k + 1, src.name());
                    }
                }
                say_det_notes(det_stream.as_deref());
                if SIGNAL.load(Ordering::SeqCst) != 0 {
                    for src in &sources {
                        src.stop();
                    }
                    // Frames waiting for their detection lines stop waiting.
                    if let Some(d) = &det_stream {
                        d.cancel();
                    }
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        });
    });
    // What was noticed after the watcher's last look.
    for (k, src) in sources.iter().enumerate() {
        for note in src.take_notes() {
            eprintln!("homview: stream{} ({}): {note}", k + 1, src.name());
        }
    }
    say_det_notes(det_stream.as_deref());
    let mut reports = reports.into_inner().unwrap_or_else(|p| p.into_inner());
    reports.sort_by(|x, y| x.name.cmp(&y.name));
    let failed = super::live_report::summarize(&reports, a.profile.as_deref())?;
    Ok(match SIGNAL.load(Ordering::SeqCst) {
        0 if failed => ExitCode::FAILURE,
        0 => ExitCode::SUCCESS,
        sig => ExitCode::from((128 + sig).clamp(0, 255) as u8),
    })
}

/// Says what the detection stream noticed (refused lines, its end, a detector that left).
fn say_det_notes(det: Option<&homview::io::det_stream::DetStream>) {
    if let Some(d) = det {
        for note in d.take_notes() {
            eprintln!("homview: --det {}: {note}", d.name());
        }
    }
}

/// A stream's detections: ready (read from a file, or streamed in), or a file to read once the
/// first frame gives the image size.
enum StreamDets {
    Ready(DetSource),
    AtFirstFrame(PathBuf, homview::io::detections::DetFormat),
}

/// No detections (a stream whose file could not be read ends before its first frame).
static EMPTY: DetSource = DetSource::File(Vec::new());

/// A stream's detections file read by the file path's rule (any format, `--classes`), sorted
/// by frame, with what was chosen and what the reader dropped said on stderr.
fn read_file_dets(
    file: &Path,
    format: homview::io::detections::DetFormat,
    space: homview::io::detections::FrameSpace,
    a: &LiveArgs,
) -> anyhow::Result<DetSource> {
    let read = input::read_detections(file, format, space, a.classes.as_deref())?;
    for note in read.chosen.iter().chain(&read.notes) {
        eprintln!("homview: {note}");
    }
    let mut rows = read.rows;
    rows.sort_by_key(|d| d.frame);
    Ok(DetSource::File(rows))
}

/// One stream, from its first frame until it ends or is stopped.
fn track_stream(
    compute: &Compute,
    opts: &TrackOptions,
    a: &LiveArgs,
    k: usize,
    source: &LiveSource,
    sink: Sink,
    det: &StreamDets,
) -> StreamReport {
    let started = Instant::now();
    let mut report = StreamReport {
        name: format!("stream{}", k + 1),
        input: source.name().to_string(),
        arrived: 0,
        tracked: 0,
        dropped: 0,
        reconnects: 0,
        seconds: 0.0,
        latency: LatencyHistogram::default(),
        steady: LatencyHistogram::default(),
        det_late: 0,
        det_refused: Default::default(),
        det_clamped: 0,
        det_ended_at: None,
        stages: StageMs::default(),
        error: None,
    };
    let mut error = None;
    // The first frame gives the size the run is made for.
    let first = match source.next_frame() {
        Some(Ok(f)) => Some(f),
        Some(Err(e)) => {
            error = Some(e.to_string());
            None
        }
        None => None,
    };
    let mut out = StreamOut {
        sink: Some(sink),
        render: None,
        steps: VecDeque::new(),
        format: a.format,
        latency: opts.latency,
    };
    if let Some(first) = first {
        let (w, h) = (first.frame.width as usize, first.frame.height as usize);
        // The settings given in seconds, in frames of this stream (as the file path does with
        // a sequence's rate).
        let opts = match source.frame_rate() {
            Some(fps) => opts.for_frame_rate(fps as f32),
            None => opts.clone(),
        };
        let opts = &opts;
        let mut run = Run::online(compute, opts, w, h);
        let mut failed = Ok(());
        // Detections that needed the frame size are read now.
        let read_now;
        let det = match det {
            StreamDets::Ready(d) => d,
            StreamDets::AtFirstFrame(file, format) => {
                let space = homview::io::detections::FrameSpace {
                    frames: u32::MAX,
                    width: first.frame.width,
                    height: first.frame.height,
                };
                read_now = read_file_dets(file, *format, space, a);
                match &read_now {
                    Ok(d) => d,
                    Err(e) => {
                        failed = Err(anyhow!("{e:#}"));
                        &EMPTY
                    }
                }
            }
        };
        if let Some(dir) = &a.render {
            let size = (first.frame.width, first.frame.height);
            let fps = source.frame_rate().unwrap_or(30.0);
            let names = a.class_names.clone();
            match LiveRender::create(dir, &report.name, size, fps, names) {
                Ok(r) => out.render = Some(r),
                Err(e) => failed = Err(e),
            }
        }
        if failed.is_ok() {
            // (The camera stage leaves the pipeline for its own thread during the run.)
            let overlapped = run.pipeline().has_camera();
            failed = drive_stream(&mut run, opts, first, source, &mut out, det, &mut report).map(
                |waits| {
                    let stage_waits = overlapped
                        .then_some((waits.association_for_camera, waits.camera_for_association));
                    let summary = run.outputs().summary();
                    report.stages = StageMs::from_sums(summary, report.tracked, stage_waits);
                    report.stages.decode_wait =
                        waits.camera_for_input / report.tracked.max(1) as f64;
                },
            );
        }
        error = failed.err().map(|e| format!("{e:#}"));
        // The frames still held back by a latency, decided with what is known.
        let held = run.outputs_mut().flush();
        if let Err(e) = out.write_held(held) {
            error.get_or_insert(format!("{e:#}"));
        }
    }
    // A stream that failed keeps its `.live` name: its rows are not the whole stream.
    if let Err(e) = out.finish(error.is_none()) {
        error.get_or_insert(format!("{e:#}"));
    }
    let c = source.counters();
    report.arrived = c.arrived.load(Ordering::Relaxed);
    report.dropped = c.dropped.load(Ordering::Relaxed);
    report.reconnects = c.reconnects.load(Ordering::Relaxed);
    report.seconds = started.elapsed().as_secs_f64();
    if let StreamDets::Ready(DetSource::Stream { stream, .. }) = det {
        report.det_refused = stream.refused();
        report.det_clamped = stream.clamped().0;
        report.det_ended_at = stream.ended_at();
    }
    report.error = error;
    report
}

/// What the camera thread hands on with each frame of a stream.
struct Arrival {
    number: u32,
    time: f64,
    arrived: Instant,
    /// Its streamed detections did not come within `--det-wait`.
    det_late: bool,
    /// Its pixels (RGBA), when it is rendered.
    pixels: Option<Vec<u8>>,
}

/// A stream's frames through `run` (see [`homview::run::overlap::drive`]: the camera stage of
/// the next frame runs while this one is associated), each frame's rows written to `out` as
/// soon as they are decided; `first` is the frame already read. Stops at the end of the
/// stream, on a signal, or on the first error (reading, tracking, writing).
fn drive_stream(
    run: &mut Run<'_>,
    opts: &TrackOptions,
    first: homview::io::live::LiveFrame,
    source: &LiveSource,
    out: &mut StreamOut,
    det: &DetSource,
    report: &mut StreamReport,
) -> anyhow::Result<StageWaits> {
    let rendering = out.render.is_some();
    let mut first = Some(first);
    let mut previous: Option<u32> = None;
    let mut next = || {
        let lf = match first.take().map(Ok).or_else(|| source.next_frame())? {
            Ok(f) => f,
            Err(e) => return Some(Err(homview::Error::from(e))),
        };
        let number = lf.frame.number;
        // Frames dropped since the last one (--max-lag) are a longer step for the motion (not
        // with a latency, which decides with every frame).
        let gap = previous.map_or(0, |p| number.saturating_sub(p + 1)) as usize;
        previous = Some(number);
        let skipped = if opts.latency == 0 { gap } else { 0 };
        // A detection line keyed by time is this frame's within half a frame interval.
        let tolerance = 0.5 / source.frame_rate().unwrap_or(30.0);
        let (detections, det_late) = match det.frame(number, lf.pts, tolerance) {
            Some(d) => (d.into_owned(), false),
            None => (Vec::new(), true),
        };
        // The bytes for the renderer only when rendering (before this, the pack was the copy).
        let pixels = rendering.then(|| lf.frame.rgba.to_vec());
        Some(Ok(CameraFrame {
            skipped,
            rgba: lf.frame.rgba.into_packed(),
            detections,
            meta: Arrival {
                number,
                time: lf.time,
                arrived: lf.arrived,
                det_late,
                pixels,
            },
        }))
    };
    let mut last_drop_note = (Instant::now(), 0u64);
    let mut written = Ok(());
    let mut done = |run: &mut Run<'_>, f: Arrival, associated: homview::Result<()>| {
        associated.map_err(|e| homview::Error::Input(format!("frame {}: {e}", f.number)))?;
        report.det_late += u64::from(f.det_late);
        if let Err(e) = out.tracked(f.number, f.time, f.pixels, run.outputs().last()) {
            written = Err(e);
            return Ok(false);
        }
        report.tracked += 1;
        let waited = f.arrived.elapsed();
        let waited_ms = waited.as_secs_f64() * 1e3;
        report.latency.add(waited_ms, f.number);
        if f.time >= 2.0 {
            report.steady.add(waited_ms, f.number);
        }
        let dropped = source.counters().dropped.load(Ordering::Relaxed);
        if dropped > last_drop_note.1 && last_drop_note.0.elapsed() >= Duration::from_secs(1) {
            eprintln!(
                "homview: {}: falling behind: {} frames dropped in the last second ({} in all, --max-lag)",
                report.name,
                dropped - last_drop_note.1,
                dropped
            );
            last_drop_note = (Instant::now(), dropped);
        }
        Ok(SIGNAL.load(Ordering::SeqCst) == 0)
    };
    let driven = drive(run, &mut next, &mut done);
    written?;
    Ok(driven?)
}
