//! Live video through the `ffmpeg` program: anything it reads as it arrives (`rtsp://`,
//! `udp://`, `tcp://`, `http(s)://`, `srt://`, a V4L2 device such as `/dev/video0`, or `-`
//! for standard input), with no known length. ffmpeg writes each decoded frame as a PAM image
//! (a small text header with the size, then RGBA), so the frame size needs no probing of a
//! stream that can only be opened once. A reader thread numbers frames from 1 as they arrive,
//! keeps at most `max_lag` waiting (the oldest dropped beyond it, and counted), and restarts
//! ffmpeg when a network source drops, for up to `reconnect` seconds without a frame.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use super::frames::LoadedFrame;
use super::IoError;

/// Whether `input` names a live source rather than a file or folder: a URL with a scheme
/// ffmpeg streams from, a device under `/dev/`, or `-` (standard input).
pub fn is_live(input: &str) -> bool {
    const SCHEMES: [&str; 9] = [
        "rtsp://", "rtsps://", "rtmp://", "udp://", "tcp://", "http://", "https://", "srt://",
        "rtp://",
    ];
    input == "-" || input.starts_with("/dev/") || SCHEMES.iter().any(|s| input.starts_with(s))
}

/// How a [`LiveSource`] behaves.
#[derive(Clone, Copy, Debug)]
pub struct LiveOptions {
    /// After the source drops, keep restarting ffmpeg for this long without a frame before
    /// ending (0: end at the first drop). Standard input is never restarted.
    pub reconnect: Duration,
    /// Frames that may wait to be tracked; beyond it the oldest waiting frame is dropped.
    /// `None`: none is dropped (the queue grows when tracking is slower than the source).
    pub max_lag: Option<usize>,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            reconnect: Duration::from_secs(5),
            max_lag: None,
        }
    }
}

/// One frame as it arrived.
pub struct LiveFrame {
    /// The frame (its `number` counts from 1 in arrival order, dropped frames included).
    pub frame: LoadedFrame,
    /// When the reader had the whole frame.
    pub arrived: Instant,
    /// Seconds from the first frame's arrival.
    pub time: f64,
    /// Its presentation time, seconds from the stream's first frame, as the source stamped it
    /// (ffmpeg's `pts_time`; after a reconnect the times go on from the last one); `None`
    /// when the decoder gave none.
    pub pts: Option<f64>,
}

/// What the reader has done so far.
#[derive(Debug, Default)]
pub struct LiveCounters {
    /// Frames that arrived.
    pub arrived: AtomicU64,
    /// Frames dropped because more than `max_lag` were waiting.
    pub dropped: AtomicU64,
    /// Times the source was reopened after a drop.
    pub reconnects: AtomicU64,
}

struct Shared {
    queue: Mutex<Queue>,
    ready: Condvar,
    stop: AtomicBool,
    child: Mutex<Option<Child>>,
    counters: LiveCounters,
    /// When the reader started, and the last frame's arrival in ms since then (MAX: none yet).
    started: Instant,
    last_frame_ms: AtomicU64,
    /// The stream's frame rate as ffmpeg reports it (once the first frame is decoded).
    frame_rate: Arc<Mutex<Option<f64>>>,
    /// What the caller should be told and has not been yet (see [`LiveSource::take_notes`]).
    notes: Mutex<Vec<String>>,
}

#[derive(Default)]
struct Queue {
    frames: VecDeque<LiveFrame>,
    /// Set when the reader is done: `Some(Ok)` at a clean end, `Some(Err)` when it failed.
    end: Option<Result<(), IoError>>,
}

/// A live source being read (see the module documentation). Dropping it stops ffmpeg.
pub struct LiveSource {
    name: String,
    shared: Arc<Shared>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl LiveSource {
    /// Starts reading `input` (see [`is_live`]; any other ffmpeg input works too).
    pub fn open(input: &str, opts: LiveOptions) -> Result<Self, IoError> {
        // Fail now, not in the thread, when ffmpeg is missing.
        Command::new("ffmpeg")
            .arg("-version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .map_err(|e| {
                IoError::invalid(
                    Path::new(input),
                    format!("cannot run `ffmpeg` to read the stream ({e}): install ffmpeg (Debian: apt-get install ffmpeg)"),
                )
            })?;
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue::default()),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
            child: Mutex::new(None),
            counters: LiveCounters::default(),
            started: Instant::now(),
            last_frame_ms: AtomicU64::new(u64::MAX),
            frame_rate: Arc::new(Mutex::new(None)),
            notes: Mutex::new(Vec::new()),
        });
        let (s, name) = (shared.clone(), input.to_string());
        let reader = std::thread::Builder::new()
            .name(format!("live {input}"))
            .spawn(move || {
                let end = read_loop(&name, opts, &s);
                let mut q = s.queue.lock().unwrap_or_else(|p| p.into_inner());
                q.end = Some(end);
                s.ready.notify_all();
            })
            .map_err(|e| {
                IoError::invalid(Path::new(input), format!("cannot start a thread: {e}"))
            })?;
        Ok(Self {
            name: input.to_string(),
            shared,
            reader: Some(reader),
        })
    }

    /// The input as given.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The next frame, waiting for it; `None` when the source has ended (cleanly, or
    /// [`Self::stop`] was called); an error when it could not be read at all.
    pub fn next_frame(&self) -> Option<Result<LiveFrame, IoError>> {
        let mut q = self.shared.queue.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if let Some(f) = q.frames.pop_front() {
                return Some(Ok(f));
            }
            match q.end.take() {
                Some(Ok(())) => {
                    q.end = Some(Ok(()));
                    return None;
                }
                Some(Err(e)) => {
                    q.end = Some(Ok(()));
                    return Some(Err(e));
                }
                None => {}
            }
            q = self.shared.ready.wait(q).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Frames waiting to be taken.
    pub fn waiting(&self) -> usize {
        let q = self.shared.queue.lock().unwrap_or_else(|p| p.into_inner());
        q.frames.len()
    }

    /// The stream's frame rate as its decoder reports it; known once the first frame came.
    pub fn frame_rate(&self) -> Option<f64> {
        *self
            .shared
            .frame_rate
            .lock()
            .unwrap_or_else(|p| p.into_inner())
    }

    /// What happened that the user should hear of at once and was not said yet (a sender
    /// whose data is not video, while the source waits for another): one line each.
    pub fn take_notes(&self) -> Vec<String> {
        std::mem::take(&mut *self.shared.notes.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// What the reader has done so far.
    pub fn counters(&self) -> &LiveCounters {
        &self.shared.counters
    }

    /// Stops reading: ffmpeg is killed, frames still waiting are discarded, and
    /// [`Self::next_frame`] gives `None`.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(c) = self
            .shared
            .child
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .as_mut()
        {
            let _ = c.kill();
        }
        let mut q = self.shared.queue.lock().unwrap_or_else(|p| p.into_inner());
        q.frames.clear();
        self.shared.ready.notify_all();
    }
}

impl Drop for LiveSource {
    fn drop(&mut self) {
        self.stop();
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }
}

/// ffmpeg's arguments for `input`: low-delay input, every frame once as a PAM image.
fn ffmpeg_command(input: &str) -> Command {
    let mut c = Command::new("ffmpeg");
    // (`-fflags nobuffer` would cut the probing short: an MPEG-TS stream over TCP then opens
    // with no video stream found.)
    // A live stream is probed for half a second, not ffmpeg's default 5 s (which would hold
    // back the first 5 s of frames of an MPEG-TS stream).
    // Every line with its level, and a line per frame with its presentation time
    // (see [`super::ffmpeg_log`]).
    c.args(super::ffmpeg_log::LOG_ARGS);
    c.args(["-flags", "low_delay", "-analyzeduration", "500000"]);
    if input == "-" {
        c.args(["-i", "pipe:0"]).stdin(Stdio::inherit());
    } else {
        if input.starts_with("/dev/video") {
            c.args(["-f", "v4l2"]);
        }
        c.arg("-nostdin").arg("-i").arg(input).stdin(Stdio::null());
    }
    c.args(["-map", "0:v:0", "-fps_mode", "passthrough"])
        .args(["-vf", super::ffmpeg_log::SHOWINFO])
        .args(["-f", "image2pipe", "-c:v", "pam", "-pix_fmt", "rgba", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Reads the source until it ends for good: ffmpeg restarted after each drop while frames
/// keep coming within `opts.reconnect`.
fn read_loop(input: &str, opts: LiveOptions, s: &Arc<Shared>) -> Result<(), IoError> {
    let path = Path::new(input);
    let mut number = 0u64;
    let mut size: Option<(u32, u32)> = None;
    // The decoded size ffmpeg logged for the first frame (see the size check below).
    let mut decoded_size: Option<(u32, u32)> = None;
    let mut first: Option<Instant> = None;
    let mut last_frame = Instant::now();
    let mut last_error = String::new();
    // Where the next connection's presentation times start.
    let mut pts_next = 0.0;
    loop {
        if s.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        let mut child = ffmpeg_command(input)
            .spawn()
            .map_err(|e| IoError::invalid(path, format!("cannot run ffmpeg: {e}")))?;
        let (Some(stdout), stderr) = (child.stdout.take(), child.stderr.take()) else {
            return Err(IoError::invalid(path, "ffmpeg gave no output pipe"));
        };
        // ffmpeg's log: each frame's presentation time, the frame rate, and the last error
        // (kept for the message when the source never opens).
        let (pts_tx, pts_rx) = std::sync::mpsc::channel::<super::ffmpeg_log::LoggedFrame>();
        let rate = Arc::clone(&s.frame_rate);
        let messages = std::thread::spawn(move || match stderr {
            Some(e) => super::ffmpeg_log::read_log(e, &pts_tx, &rate),
            None => String::new(),
        });
        let frames_before = number;
        let pts_offset = pts_next;
        *s.child.lock().unwrap_or_else(|p| p.into_inner()) = Some(child);
        // A network source silent for the reconnect window once frames have come (UDP has no
        // end of stream; a reopened listener may wait forever for its sender) is stopped.
        let done = Arc::new(AtomicBool::new(false));
        if input != "-" && is_live(input) {
            let (watch, done) = (Arc::clone(s), Arc::clone(&done));
            let window = opts.reconnect.as_millis() as u64;
            std::thread::spawn(move || {
                while !done.load(Ordering::SeqCst) && !watch.stop.load(Ordering::SeqCst) {
                    let last = watch.last_frame_ms.load(Ordering::SeqCst);
                    let now = watch.started.elapsed().as_millis() as u64;
                    if last != u64::MAX && now.saturating_sub(last) > window {
                        if let Some(c) = watch
                            .child
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .as_mut()
                        {
                            let _ = c.kill();
                        }
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            });
        }
        let mut reader = BufReader::with_capacity(1 << 20, stdout);
        loop {
            match read_pam(&mut reader) {
                Ok(Some(f)) => {
                    if let Some((w, h)) = size.filter(|&wh| wh != (f.width, f.height)) {
                        kill(s);
                        return Err(IoError::invalid(
                            path,
                            format!(
                                "the frame size changed from {w}x{h} to {}x{} at frame {}: \
                                 HomView tracks one frame size per stream",
                                f.width,
                                f.height,
                                number + 1
                            ),
                        ));
                    }
                    size = Some((f.width, f.height));
                    number += 1;
                    // Its log line comes before its pixels (showinfo logs as the frame passes).
                    let logged = pts_rx.recv_timeout(Duration::from_millis(500)).ok();
                    // ffmpeg scales a frame of a new resolution to the first one's without a
                    // word: its log says the decoded size, and a change ends the stream (the
                    // detector's boxes would be in the new size, the pixels in the old).
                    let decoded = logged.and_then(|l| l.size);
                    if let Some(now) = decoded {
                        match decoded_size {
                            Some(was) if was != now => {
                                kill(s);
                                return Err(IoError::invalid(
                                    path,
                                    format!(
                                        "the frame size changed from {}x{} to {}x{} at frame \
                                         {}: HomView tracks one frame size per stream (the \
                                         rows so far are kept; start a new run for the new \
                                         size)",
                                        was.0, was.1, now.0, now.1, number
                                    ),
                                ));
                            }
                            _ => decoded_size = Some(now),
                        }
                    }
                    let pts = logged.map(|l| l.pts + pts_offset);
                    if let Some(t) = pts {
                        pts_next = t + 1.0 / frame_rate(s).unwrap_or(30.0);
                    }
                    let now = Instant::now();
                    last_frame = now;
                    let t0 = *first.get_or_insert(now);
                    let frame = LiveFrame {
                        frame: LoadedFrame {
                            number: number.min(u32::MAX as u64) as u32,
                            width: f.width,
                            height: f.height,
                            rgba: f.rgba,
                        },
                        arrived: now,
                        time: (now - t0).as_secs_f64(),
                        pts,
                    };
                    push(s, frame, opts.max_lag);
                }
                Ok(None) => break,
                Err(e) => {
                    last_error = e;
                    break;
                }
            }
            if s.stop.load(Ordering::SeqCst) {
                break;
            }
        }
        done.store(true, Ordering::SeqCst);
        kill(s);
        let text = messages.join().unwrap_or_default();
        if !text.trim().is_empty() {
            last_error = text.trim().to_string();
        }
        if s.stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        // Standard input and files end when they end; a network source may come back.
        if input == "-" || !is_live(input) || last_frame.elapsed() >= opts.reconnect {
            return if number == 0 {
                Err(IoError::invalid(
                    path,
                    format!("no frame could be read from the stream: {last_error}"),
                ))
            } else {
                Ok(())
            };
        }
        // A connection that gave no frame and an error: a sender of something that is not
        // video (or a broken one). Said now, not only when the reconnect window ends.
        if number == frames_before && !last_error.is_empty() {
            s.notes
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(format!(
                    "no video in what was received ({last_error}); trying the source again"
                ));
        }
        std::thread::sleep(Duration::from_millis(200).min(opts.reconnect));
        if number > 0 {
            s.counters.reconnects.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn frame_rate(s: &Shared) -> Option<f64> {
    *s.frame_rate.lock().unwrap_or_else(|p| p.into_inner())
}

fn kill(s: &Shared) {
    if let Some(mut c) = s.child.lock().unwrap_or_else(|p| p.into_inner()).take() {
        let _ = c.kill();
        let _ = c.wait();
    }
}

/// Queues `frame`, dropping the oldest waiting frames beyond `max_lag`.
fn push(s: &Shared, frame: LiveFrame, max_lag: Option<usize>) {
    let mut q = s.queue.lock().unwrap_or_else(|p| p.into_inner());
    q.frames.push_back(frame);
    s.counters.arrived.fetch_add(1, Ordering::Relaxed);
    s.last_frame_ms
        .store(s.started.elapsed().as_millis() as u64, Ordering::SeqCst);
    if let Some(n) = max_lag {
        while q.frames.len() > n.max(1) {
            q.frames.pop_front();
            s.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
    s.ready.notify_all();
}

/// One PAM image as ffmpeg's `pam` encoder writes it (`P7`, WIDTH, HEIGHT, DEPTH 4, MAXVAL 255,
/// TUPLTYPE, ENDHDR, then the RGBA bytes). `Ok(None)` at the end of the stream.
pub fn read_pam(r: &mut impl BufRead) -> Result<Option<LoadedFrame>, String> {
    let mut line = String::new();
    let (mut w, mut h, mut depth, mut maxval) = (0u32, 0u32, 0u32, 0u32);
    let mut started = false;
    loop {
        line.clear();
        let n = r
            .read_line(&mut line)
            .map_err(|e| format!("reading a frame header: {e}"))?;
        if n == 0 {
            return if started {
                Err("the stream ended inside a frame header".into())
            } else {
                Ok(None)
            };
        }
        let l = line.trim_end();
        if !started {
            if l != "P7" {
                return Err(format!("expected a PAM frame (P7), got {l:?}"));
            }
            started = true;
            continue;
        }
        let mut it = l.split_whitespace();
        let (key, value) = (it.next().unwrap_or(""), it.next().unwrap_or(""));
        let num = || {
            value
                .parse::<u32>()
                .map_err(|_| format!("bad PAM header line {l:?}"))
        };
        match key {
            "WIDTH" => w = num()?,
            "HEIGHT" => h = num()?,
            "DEPTH" => depth = num()?,
            "MAXVAL" => maxval = num()?,
            "ENDHDR" => break,
            _ => {}
        }
    }
    if depth != 4 || maxval != 255 || w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!(
            "expected an RGBA8 PAM frame of at most 16384x16384, got {w}x{h} depth {depth} maxval {maxval}"
        ));
    }
    let mut rgba = super::RgbaPixels::zeroed(w as usize * h as usize);
    r.read_exact(rgba.bytes_mut())
        .map_err(|e| format!("the stream ended inside a {w}x{h} frame ({e})"))?;
    Ok(Some(LoadedFrame {
        number: 0,
        width: w,
        height: h,
        rgba,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pam_frames_are_read_and_a_cut_frame_is_an_error() {
        let mut bytes = Vec::new();
        for k in 0..2u8 {
            bytes.extend_from_slice(
                b"P7\nWIDTH 3\nHEIGHT 2\nDEPTH 4\nMAXVAL 255\nTUPLTYPE RGB_ALPHA\nENDHDR\n",
            );
            bytes.extend((0..24).map(|i| i as u8 + k));
        }
        let mut r = std::io::Cursor::new(bytes.clone());
        let a = read_pam(&mut r).unwrap().unwrap();
        let b = read_pam(&mut r).unwrap().unwrap();
        assert_eq!((a.width, a.height, a.rgba[5], b.rgba[5]), (3, 2, 5, 6));
        assert!(read_pam(&mut r).unwrap().is_none());
        let mut cut = std::io::Cursor::new(bytes[..bytes.len() - 3].to_vec());
        read_pam(&mut cut).unwrap();
        let e = read_pam(&mut cut).err().unwrap();
        assert!(e.contains("ended inside a 3x2 frame"), "{e}");
    }

    #[test]
    fn live_inputs_are_told_from_files() {
        for s in [
            "rtsp://cam/1",
            "udp://127.0.0.1:5000",
            "tcp://h:1?listen",
            "-",
            "/dev/video0",
            "srt://x:1",
        ] {
            assert!(is_live(s), "{s}");
        }
        for s in ["clip.mp4", "data/seq", "./-"] {
            assert!(!is_live(s), "{s}");
        }
    }
}
