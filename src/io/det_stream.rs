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

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::detection::Detection;
use crate::geometry::BoxLTWH;

/// What the reader thread has received for one video stream.
#[derive(Default)]
struct Lines {
    frames: BTreeMap<u32, Vec<Detection>>,
    /// The highest frame number seen: frames below it that have no line have no detections.
    newest: u32,
    /// Lines keyed by presentation time, in the order they came.
    by_pts: Vec<(f64, Vec<Detection>)>,
    /// The latest presentation time seen (frames well before it that have no line have no
    /// detections).
    newest_pts: Option<f64>,
}

/// What the reader thread has received.
#[derive(Default)]
struct Received {
    /// Per video stream (`"stream": k` is `streams[k - 1]`).
    streams: Vec<Lines>,
    /// The stream ended (end of file, connection closed) or failed.
    ended: bool,
    /// Lines that were not a valid detection record: how many, and the first one's problem.
    bad: (u64, Option<String>),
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

/// Which video frame a line is for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameKey {
    /// Its number, from 1 in arrival order.
    Number(u32),
    /// Its presentation time, seconds from the stream's first frame.
    Pts(f64),
}

/// One line of a detection stream.
#[derive(Clone, Debug, PartialEq)]
pub struct DetLine {
    /// The video stream it is for, from 1 (`"stream"`; 1 when absent).
    pub stream: u32,
    /// Which frame of it.
    pub key: FrameKey,
    /// The detections (their `frame` field is 0 for a line keyed by time).
    pub detections: Vec<Detection>,
}

/// One JSON line as detections of a frame, or what is wrong with it.
pub fn parse_line(line: &str) -> Result<DetLine, String> {
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("not JSON ({e})"))?;
    let stream = match v.get("stream") {
        None => 1,
        Some(k) => k
            .as_u64()
            .filter(|&k| k >= 1 && k <= u32::MAX as u64)
            .ok_or("\"stream\" is not a stream number from 1")? as u32,
    };
    let key = match (v.get("frame"), v.get("pts")) {
        (Some(f), _) => FrameKey::Number(
            f.as_u64()
                .filter(|&f| f >= 1 && f <= u32::MAX as u64)
                .ok_or("\"frame\" is not a frame number from 1")? as u32,
        ),
        (None, Some(t)) => FrameKey::Pts(
            t.as_f64()
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or("\"pts\" is not a time in seconds from 0")?,
        ),
        (None, None) => {
            return Err("no \"frame\" (a frame number from 1) or \"pts\" (seconds)".into())
        }
    };
    let frame = match key {
        FrameKey::Number(n) => n,
        FrameKey::Pts(_) => 0,
    };
    let rows = v
        .get("detections")
        .and_then(|d| d.as_array())
        .ok_or("no \"detections\" array")?;
    let mut out = Vec::with_capacity(rows.len());
    for (k, r) in rows.iter().enumerate() {
        let nums: Option<Vec<f64>> = r
            .as_array()
            .map(|a| a.iter().map(|x| x.as_f64()).collect::<Option<Vec<f64>>>())
            .unwrap_or(None);
        let n = nums
            .filter(|n| (n.len() == 5 || n.len() == 6) && n.iter().all(|x| x.is_finite()))
            .ok_or_else(|| {
                format!("detection {k}: expected [x1, y1, x2, y2, score, class] (finite numbers)")
            })?;
        let class = n.get(5).copied().unwrap_or(0.0);
        if class.fract() != 0.0 || class.abs() > i32::MAX as f64 {
            return Err(format!(
                "detection {k}: class {class} is not a whole number"
            ));
        }
        let d = Detection {
            frame,
            bbox: BoxLTWH {
                left: n[0],
                top: n[1],
                width: n[2] - n[0],
                height: n[3] - n[1],
            },
            score: n[4].clamp(0.0, 1.0) as f32,
            class: class as i32,
        };
        // The rule every in-memory input follows (x2 < x1 is a negative width).
        if let Some(why) = d.problem() {
            return Err(format!("detection {k}: {why}"));
        }
        out.push(d);
    }
    Ok(DetLine {
        stream,
        key,
        detections: out,
    })
}

impl DetStream {
    /// Opens the stream named `spec`, carrying the detections of `streams` video streams
    /// (lines with `"stream": 1` to `streams`), and starts reading it; a `tcp://` connection
    /// is retried for up to 10 s (the detector may start after HomView).
    pub fn open(spec: &std::path::Path, streams: usize) -> Result<Self, String> {
        let name = spec.to_string_lossy().into_owned();
        let received = Received {
            streams: (0..streams.max(1)).map(|_| Lines::default()).collect(),
            ..Default::default()
        };
        let shared = Arc::new((Mutex::new(received), Condvar::new()));
        let input = open_input(&name)?;
        let sink = shared.clone();
        std::thread::spawn(move || read_lines(input, &sink));
        Ok(Self { name, shared })
    }

    /// The detections of frame `n` of video stream `stream` (from 1; presented at `pts`
    /// seconds, when known), waiting at most
    /// `wait` for them: `None` when they did not come in time (the frame is then tracked with
    /// none). A line keyed by time is this frame's when it is within `tolerance` seconds of
    /// `pts`. A frame the stream passed without a line has none (`Some` of nothing). Frames
    /// before it are forgotten.
    pub fn frame(
        &self,
        stream: usize,
        n: u32,
        pts: Option<f64>,
        tolerance: f64,
        wait: Duration,
    ) -> Option<Vec<Detection>> {
        let (lock, cvar) = &*self.shared;
        let deadline = Instant::now() + wait;
        let mut received = lock.lock().unwrap_or_else(|p| p.into_inner());
        let k = stream.checked_sub(1)?;
        loop {
            let ended = received.ended;
            let r = received.streams.get_mut(k)?;
            if let Some(d) = r.frames.remove(&n) {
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
            let passed_by_time =
                matches!((pts, r.newest_pts), (Some(t), Some(p)) if p > t + tolerance);
            if r.newest > n || passed_by_time || ended {
                forget_before(r, n, pts, tolerance);
                return Some(Vec::new());
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            received = cvar
                .wait_timeout(received, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }

    /// Lines that were not valid detection records so far, with the first one's problem.
    pub fn bad_lines(&self) -> (u64, Option<String>) {
        let r = self.shared.0.lock().unwrap_or_else(|p| p.into_inner());
        r.bad.clone()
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

/// The byte source behind a stream name.
fn open_input(name: &str) -> Result<Box<dyn BufRead + Send>, String> {
    if name == "-" {
        return Ok(Box::new(BufReader::new(std::io::stdin())));
    }
    if let Some(rest) = name.strip_prefix("tcp://") {
        let (addr, listen) = match rest.strip_suffix("?listen") {
            Some(a) => (a, true),
            None => (rest, false),
        };
        if listen {
            let l = std::net::TcpListener::bind(addr).map_err(|e| format!("{name}: {e}"))?;
            // The detector connects once the run is under way: accept on the reader thread.
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                let _ = tx.send(l.accept().map(|(s, _)| s));
            });
            return Ok(Box::new(BufReader::new(AcceptLater {
                rx: Some(rx),
                stream: None,
            })));
        }
        let start = Instant::now();
        loop {
            match std::net::TcpStream::connect(addr) {
                Ok(s) => return Ok(Box::new(BufReader::new(s))),
                Err(e) if start.elapsed() > Duration::from_secs(10) => {
                    return Err(format!("{name}: {e}"))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(100)),
            }
        }
    }
    if let Some(addr) = name.strip_prefix("udp://") {
        let s = std::net::UdpSocket::bind(addr).map_err(|e| format!("{name}: {e}"))?;
        return Ok(Box::new(BufReader::new(Datagrams(s))));
    }
    let f = std::fs::File::open(name).map_err(|e| format!("{name}: {e}"))?;
    Ok(Box::new(BufReader::new(f)))
}

/// A TCP connection accepted when the reader first reads.
struct AcceptLater {
    rx: Option<std::sync::mpsc::Receiver<std::io::Result<std::net::TcpStream>>>,
    stream: Option<std::net::TcpStream>,
}

impl std::io::Read for AcceptLater {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if let Some(rx) = self.rx.take() {
            let s = rx
                .recv()
                .map_err(|_| std::io::Error::other("the listener stopped"))??;
            self.stream = Some(s);
        }
        match &mut self.stream {
            Some(s) => s.read(buf),
            None => Ok(0),
        }
    }
}

/// UDP datagrams read as one byte stream (each datagram one or more whole lines).
struct Datagrams(std::net::UdpSocket);

impl std::io::Read for Datagrams {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.recv(buf)
    }
}

/// The reader thread: every line into `shared` until the input ends.
fn read_lines(input: Box<dyn BufRead + Send>, shared: &(Mutex<Received>, Condvar)) {
    let (lock, cvar) = shared;
    for line in input.lines() {
        let Ok(line) = line else { break };
        if line.trim().is_empty() {
            continue;
        }
        let mut received = lock.lock().unwrap_or_else(|p| p.into_inner());
        let streams = received.streams.len();
        let parsed = parse_line(&line).and_then(|l| {
            if l.stream as usize > streams {
                Err(format!(
                    "\"stream\": {}, but {streams} video streams are tracked",
                    l.stream
                ))
            } else {
                Ok(l)
            }
        });
        let r = &mut *received;
        match parsed {
            Ok(l) => {
                let s = &mut r.streams[l.stream as usize - 1];
                match l.key {
                    FrameKey::Number(frame) => {
                        s.newest = s.newest.max(frame);
                        s.frames.entry(frame).or_default().extend(l.detections);
                    }
                    FrameKey::Pts(t) => {
                        s.newest_pts = Some(s.newest_pts.map_or(t, |p| p.max(t)));
                        match s.by_pts.iter_mut().find(|(p, _)| *p == t) {
                            Some((_, d)) => d.extend(l.detections),
                            None => s.by_pts.push((t, l.detections)),
                        }
                    }
                }
            }
            Err(e) => {
                r.bad.0 += 1;
                if r.bad.1.is_none() {
                    r.bad.1 = Some(format!("line {:?}: {e}", truncate(&line)));
                }
            }
        }
        cvar.notify_all();
    }
    let mut r = lock.lock().unwrap_or_else(|p| p.into_inner());
    r.ended = true;
    cvar.notify_all();
}

fn truncate(s: &str) -> String {
    s.chars().take(80).collect()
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
        let (bad, first) = s.bad_lines();
        assert_eq!(bad, 1);
        assert!(first.unwrap().contains("not JSON"));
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
    fn lines_are_read_and_bad_ones_named() {
        let l = parse_line(
            r#"{"frame": 3, "detections": [[1, 2, 11, 22, 0.9, 4], [0, 0, 5, 5, 0.5]]}"#,
        )
        .unwrap();
        let d = l.detections;
        assert_eq!((l.stream, l.key), (1, FrameKey::Number(3)));
        let two = parse_line(r#"{"stream": 2, "pts": 0.5, "detections": []}"#).unwrap();
        assert_eq!((two.stream, two.key), (2, FrameKey::Pts(0.5)));
        assert_eq!(d.len(), 2);
        assert_eq!(
            (d[0].bbox.width, d[0].bbox.height, d[0].class),
            (10.0, 20.0, 4)
        );
        assert_eq!(d[1].class, 0);
        for bad in [
            "not json",
            r#"{"detections": []}"#,
            r#"{"frame": 0, "detections": []}"#,
            r#"{"pts": -1, "detections": []}"#,
            r#"{"pts": "soon", "detections": []}"#,
            r#"{"stream": 0, "frame": 1, "detections": []}"#,
            r#"{"frame": 1, "detections": [[1, 2, 3]]}"#,
            r#"{"frame": 1, "detections": [[5, 2, 3, 4, 0.5, 1]]}"#,
            r#"{"frame": 1, "detections": [[1, 2, 3, 4, 0.5, 1.5]]}"#,
        ] {
            assert!(parse_line(bad).is_err(), "{bad}");
        }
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
