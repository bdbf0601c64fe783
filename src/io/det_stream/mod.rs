//! Detections streamed in while a live run goes, so that an external detector in any language
//! can feed `homview track URL --det SOURCE`: JSON lines
//! `{"frame": N, "detections": [[x1, y1, x2, y2, score, class], ...]}` (frames 1-based, in the
//! order the video's frames arrive; a row of 5 numbers has class 0), or `"pts": T` instead of
//! `"frame"` (the frame's presentation time in seconds from the stream's first frame, paired
//! with the video frame within half a frame interval); with several video streams, `"stream": k`
//! says whose (from 1; 1 when absent); from standard input (`-`),
//! a FIFO, `tcp://HOST:PORT` (HomView connects) or `tcp://HOST:PORT?listen` (the detector
//! connects), or `udp://HOST:PORT` (one or more lines per datagram). A reader thread keeps each
//! frame's detections until that frame is tracked; [`DetStream::frame`] waits for them a bounded
//! time.

mod line;
mod reader;

use std::collections::BTreeMap;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::detection::Detection;

pub use line::{parse_line, DetLine, FrameKey};
use reader::{open_input, read_input, truncate};

/// Most frames a line may be ahead of the frame being tracked: a line further ahead is refused
/// (counted and said). Lines up to it are kept until their frame comes, so a detector may run
/// far ahead of the video (a recorded flight's detections sent at once: about 55 minutes at 30
/// fps).
pub const MAX_FRAMES_AHEAD: u32 = 100_000;
/// Most seconds a line keyed by time may be ahead of the frame being tracked.
pub const MAX_SECONDS_AHEAD: f64 = 3600.0;
/// A frame without a line has no detections once a line for one of the next this many frames
/// has come (a detector leaves out frames with nothing to report); further ahead, a line says
/// nothing of it, so one wrong frame number cannot make every later frame pass unwaited.
pub const PASS_WINDOW: u32 = 300;
/// The same for lines keyed by time, seconds.
pub const PASS_SECONDS: f64 = 10.0;
/// Longest line read, bytes: a longer one (binary noise, a missing newline) is refused.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// What the reader thread has received for one video stream.
#[derive(Default)]
struct Lines {
    frames: BTreeMap<u32, Vec<Detection>>,
    /// Lines keyed by presentation time, in the order they came.
    by_pts: Vec<(f64, Vec<Detection>)>,
    /// The frame being tracked (the last one asked for; 0 before the first).
    asked: u32,
    /// Its presentation time, when known.
    asked_pts: Option<f64>,
    /// The last frame whose line was handed to the tracker.
    served: Option<u32>,
}

/// Lines refused, by why: each kind counted, the first of each quoted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Refused {
    /// Every refused line.
    pub lines: u64,
    /// The first refused line's problem (with the line quoted).
    pub first: Option<String>,
    /// Lines that were not a valid record (not UTF-8, not JSON, a bad field, too long).
    pub malformed: u64,
    /// A second line for a frame that already had one (or was already tracked).
    pub repeated: u64,
    /// Lines for a frame more than [`MAX_FRAMES_AHEAD`] frames (or [`MAX_SECONDS_AHEAD`]
    /// seconds) ahead of the one being tracked.
    pub too_far_ahead: u64,
    /// Lines that came after their frame was tracked (without them).
    pub late: u64,
}

/// What the reader thread has received.
#[derive(Default)]
struct Received {
    /// Per video stream (`"stream": k` is `streams[k - 1]`).
    streams: Vec<Lines>,
    /// The stream ended (end of file, connection closed) or failed, and why.
    ended: Option<String>,
    /// The frame at which the end was noticed (said once).
    ended_at: Option<u32>,
    /// A detector has connected (a FIFO's writer, a listener's peer); false while waiting.
    connected: bool,
    /// That no detector had connected yet was said.
    said_unconnected: bool,
    /// The waits were cancelled (a signal): no frame waits any more.
    cancelled: bool,
    /// Lines refused so far.
    refused: Refused,
    /// Scores outside [0, 1] clamped: how many, and the first.
    clamped: (u64, Option<String>),
    /// What the user should hear of at once, not said yet: one line each.
    notes: Vec<String>,
}

impl Received {
    /// Counts a refused line of `kind` and says the first of each kind.
    fn refuse(&mut self, kind: Kind, line: &str, why: &str) {
        let quoted = format!("line {:?}: {why}", truncate(line));
        let r = &mut self.refused;
        r.lines += 1;
        let count = match kind {
            Kind::Malformed => &mut r.malformed,
            Kind::Repeated => &mut r.repeated,
            Kind::Ahead => &mut r.too_far_ahead,
            Kind::Late => &mut r.late,
        };
        *count += 1;
        if *count == 1 {
            self.notes.push(format!(
                "detection {quoted} (skipped; later lines like it are counted)"
            ));
        }
        r.first.get_or_insert(quoted);
    }
}

/// Why a line was refused.
#[derive(Clone, Copy)]
enum Kind {
    Malformed,
    Repeated,
    Ahead,
    Late,
}

/// A live source of detections, one JSON line per frame (see the module documentation).
pub struct DetStream {
    name: String,
    shared: Arc<(Mutex<Received>, Condvar)>,
}

/// Whether `spec` names a detection stream rather than a file: `-`, `tcp://`, `udp://`, or a
/// FIFO.
pub fn is_stream(spec: &std::path::Path) -> bool {
    let s = spec.to_string_lossy();
    if s == "-" || s.starts_with("tcp://") || s.starts_with("udp://") {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if let Ok(m) = std::fs::metadata(spec) {
            return m.file_type().is_fifo();
        }
    }
    false
}

impl DetStream {
    /// Opens the stream named `spec`, carrying the detections of `streams` video streams
    /// (lines with `"stream": 1` to `streams`), and starts reading it; a `tcp://` connection
    /// is retried for up to 10 s (the detector may start after HomView). A FIFO is opened on
    /// the reader thread (opening one blocks until a writer comes, and the video must not wait
    /// for that); a `?listen` socket accepts its detector again after each disconnection.
    pub fn open(spec: &std::path::Path, streams: usize) -> Result<Self, String> {
        let name = spec.to_string_lossy().into_owned();
        let received = Received {
            streams: (0..streams.max(1)).map(|_| Lines::default()).collect(),
            ..Default::default()
        };
        let shared = Arc::new((Mutex::new(received), Condvar::new()));
        let input = open_input(&name)?;
        let sink = shared.clone();
        std::thread::spawn(move || read_input(input, &sink));
        Ok(Self { name, shared })
    }

    /// The detections of frame `n` of video stream `stream` (from 1; presented at `pts`
    /// seconds, when known), waiting at most
    /// `wait` for them: `None` when they did not come in time (the frame is then tracked with
    /// none). A line keyed by time is this frame's when it is within `tolerance` seconds of
    /// `pts`. A frame the stream passed without a line (a line for one of the next
    /// [`PASS_WINDOW`] frames, or [`PASS_SECONDS`], came) has none (`Some` of nothing), and so
    /// has every frame once the stream ended (said once, in [`Self::take_notes`]). Frames
    /// before it are forgotten. After [`Self::cancel`] nothing waits.
    pub fn frame(
        &self,
        stream: usize,
        n: u32,
        pts: Option<f64>,
        tolerance: f64,
        wait: Duration,
    ) -> Option<Vec<Detection>> {
        let (lock, cvar) = &*self.shared;
        // A wait too long for the clock is a wait without end (the command line bounds it).
        let deadline = Instant::now().checked_add(wait);
        let mut guard = lock.lock().unwrap_or_else(|p| p.into_inner());
        let k = stream.checked_sub(1)?;
        loop {
            let received = &mut *guard;
            let ended = received.ended.is_some();
            let r = received.streams.get_mut(k)?;
            r.asked = r.asked.max(n);
            if pts.is_some() {
                r.asked_pts = pts;
            }
            if let Some(d) = r.frames.remove(&n) {
                r.served = Some(n);
                forget_before(r, n, pts, tolerance);
                return Some(d);
            }
            if let Some(t) = pts {
                if let Some(k) = r
                    .by_pts
                    .iter()
                    .position(|(p, _)| (p - t).abs() <= tolerance)
                {
                    let (_, mut d) = r.by_pts.remove(k);
                    d.iter_mut().for_each(|d| d.frame = n);
                    forget_before(r, n, pts, tolerance);
                    return Some(d);
                }
            }
            // A later line close enough to speak for this frame.
            let passed = r
                .frames
                .range(n.saturating_add(1)..=n.saturating_add(PASS_WINDOW))
                .next()
                .is_some();
            let passed_by_time = pts.is_some_and(|t| {
                r.by_pts
                    .iter()
                    .any(|(p, _)| *p > t + tolerance && *p <= t + PASS_SECONDS)
            });
            if passed || passed_by_time || ended {
                forget_before(r, n, pts, tolerance);
                if ended && received.ended_at.is_none() {
                    received.ended_at = Some(n);
                    let why = received.ended.clone().unwrap_or_default();
                    received.notes.push(format!(
                        "the detection stream ended ({why}) before frame {n}: it and the \
                         frames after it are tracked without detections"
                    ));
                }
                return Some(Vec::new());
            }
            let now = Instant::now();
            if received.cancelled || deadline.is_some_and(|d| now >= d) {
                if !received.connected && !received.said_unconnected && !received.cancelled {
                    received.said_unconnected = true;
                    received.notes.push(format!(
                        "no detector has connected yet (frame {n} waited {} ms): frames are \
                         tracked without detections until one does",
                        wait.as_millis()
                    ));
                }
                return None;
            }
            guard = match deadline {
                Some(d) => {
                    cvar.wait_timeout(guard, d - now)
                        .unwrap_or_else(|p| p.into_inner())
                        .0
                }
                None => cvar.wait(guard).unwrap_or_else(|p| p.into_inner()),
            };
        }
    }

    /// Ends every wait at once, now and later (a signal stops the run): frames whose line has
    /// not come are tracked with none.
    pub fn cancel(&self) {
        let (lock, cvar) = &*self.shared;
        lock.lock().unwrap_or_else(|p| p.into_inner()).cancelled = true;
        cvar.notify_all();
    }

    /// The frame before which the stream was noticed to have ended, if it ended.
    pub fn ended_at(&self) -> Option<u32> {
        self.shared
            .0
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .ended_at
    }

    /// Lines refused so far, by why.
    pub fn refused(&self) -> Refused {
        let r = self.shared.0.lock().unwrap_or_else(|p| p.into_inner());
        r.refused.clone()
    }

    /// Scores outside [0, 1] clamped so far, with the first one's note.
    pub fn clamped(&self) -> (u64, Option<String>) {
        let r = self.shared.0.lock().unwrap_or_else(|p| p.into_inner());
        r.clamped.clone()
    }

    /// What the user should hear of at once and was not said yet (a refused line of a new
    /// kind, the stream's end, a detector that disconnected or never came): one line each.
    pub fn take_notes(&self) -> Vec<String> {
        let mut r = self.shared.0.lock().unwrap_or_else(|p| p.into_inner());
        std::mem::take(&mut r.notes)
    }

    /// The name it was opened with.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// Where a stream's detections come from: a file read in advance, or a detector streaming
/// them in as the run goes ([`DetStream`]), waited for at most `wait` per frame.
pub enum DetSource {
    /// Every frame's detections, sorted by frame.
    File(Vec<Detection>),
    /// A detector's stream (shared by the video streams it carries lines for), which of them
    /// this is, its wait per frame, and the classes kept (all: `None`).
    Stream {
        /// The stream.
        stream: Arc<DetStream>,
        /// The video stream's number in its lines (`"stream"`, from 1).
        index: usize,
        /// How long a frame waits for its line.
        wait: Duration,
        /// Keep only detections of these classes.
        classes: Option<Vec<i32>>,
    },
}

impl DetSource {
    /// The detections of frame `n` (presented at `pts`, seconds; lines keyed by time are paired
    /// within `tolerance` seconds, half a frame interval); `None` when a streamed frame's did
    /// not come in time.
    pub fn frame(
        &self,
        n: u32,
        pts: Option<f64>,
        tolerance: f64,
    ) -> Option<std::borrow::Cow<'_, [Detection]>> {
        match self {
            DetSource::File(rows) => {
                let lo = rows.partition_point(|d| d.frame < n);
                let hi = rows.partition_point(|d| d.frame <= n);
                Some(std::borrow::Cow::Borrowed(&rows[lo..hi]))
            }
            DetSource::Stream {
                stream,
                index,
                wait,
                classes,
            } => stream.frame(*index, n, pts, tolerance, *wait).map(|mut d| {
                if let Some(keep) = classes {
                    d.retain(|d| keep.contains(&d.class));
                }
                std::borrow::Cow::Owned(d)
            }),
        }
    }
}

/// Drops the lines of frames before `n` (presented before `pts`: the tracker has passed them),
/// without a new map.
fn forget_before(r: &mut Lines, n: u32, pts: Option<f64>, tolerance: f64) {
    while r.frames.first_key_value().is_some_and(|(&k, _)| k < n) {
        r.frames.pop_first();
    }
    if let Some(t) = pts {
        r.by_pts.retain(|(p, _)| *p > t - tolerance);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_wait_for_their_line_a_passed_frame_has_none_and_a_silent_stream_times_out() {
        let path =
            std::env::temp_dir().join(format!("homview-detstream-{}.jsonl", std::process::id()));
        std::fs::write(
            &path,
            "{\"frame\": 1, \"detections\": [[1, 2, 11, 22, 0.9, 4]]}\nnot json\n\
             {\"frame\": 3, \"detections\": [[5, 5, 9, 9, 0.8, 1], [0, 0, 4, 4, 0.7, 1]]}\n",
        )
        .unwrap();
        let s = DetStream::open(&path, 1).unwrap();
        let wait = Duration::from_secs(5);
        let at = |n| s.frame(1, n, None, 0.0, wait).map(|d| d.len());
        assert_eq!(at(1), Some(1));
        // Frame 2 has no line, and frame 3's came: it has none.
        assert_eq!(at(2), Some(0));
        assert_eq!(at(3), Some(2));
        // The file ended: nothing more comes, and nothing is waited for.
        assert_eq!(at(4), Some(0));
        let refused = s.refused();
        assert_eq!((refused.lines, refused.malformed), (1, 1));
        assert!(refused.first.unwrap().contains("not JSON"));
        let _ = std::fs::remove_file(&path);
        // A listener nobody connects to: the frame's wait runs out.
        let silent = DetStream::open(std::path::Path::new("tcp://127.0.0.1:0?listen"), 1).unwrap();
        let t = Instant::now();
        assert!(silent
            .frame(1, 1, Some(0.0), 0.01, Duration::from_millis(100))
            .is_none());
        assert!(t.elapsed() >= Duration::from_millis(100));
    }

    #[test]
    fn a_recorded_stream_sent_at_once_loses_nothing_and_a_wrong_frame_number_costs_nothing() {
        // 5,000 frames' lines already there when tracking starts (a recorded flight's
        // detections), every tenth frame left out (nothing to report), and a line for frame
        // 4,000,000 (a wrong number) early on.
        let dir = tempfile::Builder::new()
            .prefix("homview-detstream-")
            .tempdir()
            .unwrap();
        let path = dir.path().join("recorded.jsonl");
        let mut text = String::from("{\"frame\": 4000000, \"detections\": [[1, 1, 5, 5, 0.9]]}\n");
        for f in (1..=5000u32).filter(|f| f % 10 != 0) {
            text += &format!(
                "{{\"frame\": {f}, \"detections\": [[{f}, 1, {}, 9, 0.8]]}}\n",
                f + 4
            );
        }
        std::fs::write(&path, text).unwrap();
        let s = DetStream::open(&path, 1).unwrap();
        // Let the reader take every line before the first frame is asked for.
        let start = Instant::now();
        while s.shared.0.lock().unwrap().ended.is_none() {
            assert!(start.elapsed() < Duration::from_secs(10));
            std::thread::sleep(Duration::from_millis(5));
        }
        for f in 1..=5000u32 {
            let d = s.frame(1, f, None, 0.0, Duration::from_secs(5)).unwrap();
            if f % 10 == 0 {
                assert!(d.is_empty(), "frame {f}");
            } else {
                assert_eq!((d.len(), d[0].bbox.left), (1, f as f64), "frame {f}");
            }
        }
        let r = s.refused();
        assert_eq!((r.lines, r.too_far_ahead), (1, 1));
        assert!(r
            .first
            .unwrap()
            .contains("frame 4000000 is more than 100000 frames ahead"));
    }

    #[test]
    fn lines_keyed_by_time_pair_with_the_frame_presented_then() {
        let path = std::env::temp_dir().join(format!(
            "homview-detstream-pts-{}.jsonl",
            std::process::id()
        ));
        // 30 fps: frames at 0, 0.0333, 0.0667, 0.1; the detector's clock is a little off, and
        // it found nothing in the third frame (no line).
        std::fs::write(
            &path,
            "{\"pts\": 0.001, \"detections\": [[1, 2, 11, 22, 0.9, 4]]}\n\
             {\"pts\": 0.034, \"detections\": [[5, 5, 9, 9, 0.8, 1], [0, 0, 4, 4, 0.7, 1]]}\n\
             {\"pts\": 0.099, \"detections\": [[0, 0, 4, 4, 0.7, 2]]}\n",
        )
        .unwrap();
        let s = DetStream::open(&path, 1).unwrap();
        let (wait, tol) = (Duration::from_secs(5), 0.5 / 30.0);
        let at = |n, t: f64| s.frame(1, n, Some(t), tol, wait).unwrap();
        let first = at(1, 0.0);
        assert_eq!((first.len(), first[0].frame), (1, 1));
        assert_eq!(at(2, 1.0 / 30.0).len(), 2);
        assert_eq!(at(3, 2.0 / 30.0).len(), 0);
        let fourth = at(4, 3.0 / 30.0);
        assert_eq!((fourth.len(), fourth[0].class, fourth[0].frame), (1, 2, 4));
        let _ = std::fs::remove_file(&path);
    }
}
