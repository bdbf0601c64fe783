//! The reader thread of a detection stream: where its bytes come from (standard input, a file
//! or FIFO, TCP either way, UDP), lines read with a bounded length, and each line kept for its
//! frame or refused with its reason.

use std::io::{BufRead, BufReader};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use super::line::{parse_line, DetLine, FrameKey};
use super::{Kind, Received, MAX_FRAMES_AHEAD, MAX_LINE_BYTES, MAX_SECONDS_AHEAD};

/// Where a stream's bytes come from, opened on the reader thread where opening blocks.
pub(super) enum Input {
    /// Standard input.
    Stdin,
    /// A file or FIFO, by path.
    Path(String),
    /// A connection HomView made.
    Connected(std::net::TcpStream),
    /// A socket the detector connects to, again after each disconnection.
    Listen(std::net::TcpListener),
    /// Datagrams, each one or more whole lines.
    Udp(std::net::UdpSocket),
}

/// The byte source behind a stream name.
pub(super) fn open_input(name: &str) -> Result<Input, String> {
    if name == "-" {
        return Ok(Input::Stdin);
    }
    if let Some(rest) = name.strip_prefix("tcp://") {
        if let Some(addr) = rest.strip_suffix("?listen") {
            let l = std::net::TcpListener::bind(addr).map_err(|e| format!("{name}: {e}"))?;
            return Ok(Input::Listen(l));
        }
        let start = Instant::now();
        loop {
            match std::net::TcpStream::connect(rest) {
                Ok(s) => return Ok(Input::Connected(s)),
                Err(e) if start.elapsed() > Duration::from_secs(10) => {
                    return Err(format!("{name}: {e}"))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(100)),
            }
        }
    }
    if let Some(addr) = name.strip_prefix("udp://") {
        let s = std::net::UdpSocket::bind(addr).map_err(|e| format!("{name}: {e}"))?;
        return Ok(Input::Udp(s));
    }
    // Named now, opened on the reader thread: a missing file is an error at once.
    if !std::path::Path::new(name).exists() {
        return Err(format!("{name}: not found"));
    }
    Ok(Input::Path(name.to_string()))
}

/// The reader thread: every line of `input` into `shared` until the input ends.
pub(super) fn read_input(input: Input, shared: &(Mutex<Received>, Condvar)) {
    let set = |f: &mut dyn FnMut(&mut Received)| {
        let mut r = shared.0.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut r);
        shared.1.notify_all();
    };
    let ended = match input {
        Input::Stdin => {
            set(&mut |r| r.connected = true);
            read_stream(std::io::stdin().lock(), shared)
        }
        Input::Path(p) => match std::fs::File::open(&p) {
            Ok(f) => {
                set(&mut |r| r.connected = true);
                read_stream(BufReader::new(f), shared)
            }
            Err(e) => format!("cannot open it: {e}"),
        },
        Input::Connected(s) => {
            set(&mut |r| r.connected = true);
            read_stream(BufReader::new(s), shared)
        }
        Input::Listen(l) => loop {
            match l.accept() {
                Ok((s, peer)) => {
                    set(&mut |r| r.connected = true);
                    let why = read_stream(BufReader::new(s), shared);
                    set(&mut |r| {
                        r.notes.push(format!(
                            "the detector at {peer} disconnected ({why}); waiting for it to \
                             connect again (frames wait --det-wait for their lines meanwhile)"
                        ))
                    });
                }
                Err(e) => break format!("the listener failed: {e}"),
            }
        },
        Input::Udp(sock) => {
            let mut buf = vec![0u8; 65536];
            loop {
                match sock.recv(&mut buf) {
                    Ok(n) => {
                        set(&mut |r| r.connected = true);
                        // A datagram holds whole lines: the last needs no newline.
                        for line in buf[..n].split(|&b| b == b'\n') {
                            take_line(line, false, shared);
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => break format!("the socket failed: {e}"),
                }
            }
        }
    };
    set(&mut |r| r.ended = Some(ended.clone()));
}

/// Reads `input` line by line into `shared` (lines longer than [`MAX_LINE_BYTES`] refused,
/// never held whole) until it ends; returns why it ended.
fn read_stream(mut input: impl BufRead, shared: &(Mutex<Received>, Condvar)) -> String {
    let mut line = Vec::new();
    loop {
        line.clear();
        let mut too_long = false;
        let mut any = false;
        let end = loop {
            let available = match input.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => break Some(format!("read error: {e}")),
            };
            if available.is_empty() {
                break Some("end of input".to_string());
            }
            any = true;
            let (part, used, done) = match available.iter().position(|&b| b == b'\n') {
                Some(i) => (&available[..i], i + 1, true),
                None => (available, available.len(), false),
            };
            let room = MAX_LINE_BYTES.saturating_sub(line.len());
            too_long |= part.len() > room;
            line.extend_from_slice(&part[..part.len().min(room)]);
            input.consume(used);
            if done {
                break None;
            }
        };
        if any {
            take_line(&line, too_long, shared);
        }
        if let Some(why) = end {
            return why;
        }
    }
}

/// One line's bytes into `shared`: kept, or refused with its reason (counted and said).
fn take_line(bytes: &[u8], too_long: bool, shared: &(Mutex<Received>, Condvar)) {
    let (lock, cvar) = shared;
    let text = String::from_utf8_lossy(bytes);
    if text.trim().is_empty() {
        return;
    }
    let mut guard = lock.lock().unwrap_or_else(|p| p.into_inner());
    let received = &mut *guard;
    if too_long {
        received.refuse(
            Kind::Malformed,
            &text,
            &format!("longer than {MAX_LINE_BYTES} bytes (a line ends with a newline)"),
        );
    } else if let Err(e) = std::str::from_utf8(bytes) {
        received.refuse(
            Kind::Malformed,
            &text,
            &format!("not UTF-8 text (byte {} is not)", e.valid_up_to()),
        );
    } else {
        let streams = received.streams.len();
        let parsed = parse_line(&text).and_then(|l| {
            if l.stream as usize > streams {
                Err(format!(
                    "\"stream\": {}, but {streams} video streams are tracked",
                    l.stream
                ))
            } else {
                Ok(l)
            }
        });
        match parsed {
            Ok(l) => keep_line(received, l, &text),
            Err(e) => received.refuse(Kind::Malformed, &text, &e),
        }
    }
    drop(guard);
    cvar.notify_all();
}

/// A valid line into its stream, unless it repeats a frame or is too far ahead.
fn keep_line(received: &mut Received, l: DetLine, text: &str) {
    let k = l.stream as usize - 1;
    let s = &received.streams[k];
    let refusal = match l.key {
        FrameKey::Number(frame) if frame > s.asked.saturating_add(MAX_FRAMES_AHEAD) => Some((
            Kind::Ahead,
            format!(
                "frame {frame} is more than {MAX_FRAMES_AHEAD} frames ahead of frame {}, the \
                 one being tracked",
                s.asked
            ),
        )),
        FrameKey::Number(frame) if s.frames.contains_key(&frame) || s.served == Some(frame) => {
            Some((
                Kind::Repeated,
                format!("a second line for frame {frame} (the first is kept)"),
            ))
        }
        FrameKey::Number(frame) if frame < s.asked => Some((
            Kind::Late,
            format!(
                "frame {frame} was tracked before its line came (frame {} is being tracked)",
                s.asked
            ),
        )),
        FrameKey::Pts(t) if s.asked_pts.is_some_and(|a| t > a + MAX_SECONDS_AHEAD) => Some((
            Kind::Ahead,
            format!(
                "pts {t} is more than {MAX_SECONDS_AHEAD} s ahead of the frame being tracked \
                 (pts {})",
                s.asked_pts.unwrap_or(0.0)
            ),
        )),
        FrameKey::Pts(t) if s.by_pts.iter().any(|(p, _)| *p == t) => Some((
            Kind::Repeated,
            format!("a second line for pts {t} (the first is kept)"),
        )),
        _ => None,
    };
    if let Some((kind, why)) = refusal {
        received.refuse(kind, text, &why);
        return;
    }
    if !l.clamped.is_empty() {
        let c = &mut received.clamped;
        c.0 += l.clamped.len() as u64;
        if c.1.is_none() {
            let first = format!("line {:?}: {}", truncate(text), l.clamped[0]);
            received
                .notes
                .push(format!("detection {first} (later ones are counted)"));
            c.1 = Some(first);
        }
    }
    let s = &mut received.streams[k];
    match l.key {
        FrameKey::Number(frame) => {
            s.frames.insert(frame, l.detections);
        }
        FrameKey::Pts(t) => {
            s.by_pts.push((t, l.detections));
        }
    }
}

/// The first 80 characters of a line, for quoting it.
pub(super) fn truncate(s: &str) -> String {
    s.chars().take(80).collect()
}
