//! What a live source's ffmpeg says on its standard error, read as it goes: run with
//! `-loglevel level+info` and the `showinfo` filter, every line carries its level, and each
//! decoded frame a line with its presentation time. [`read_log`] sends each frame's time on in
//! order, keeps the stream's frame rate, and returns the last error line (why a source could
//! not be read).

use std::io::{BufRead, BufReader, Read};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};

/// The ffmpeg arguments that make it log what [`read_log`] reads: levels on every line, no
/// progress line, and a line per frame (no checksums: they cost a pass over every frame).
pub const LOG_ARGS: [&str; 3] = ["-loglevel", "level+info", "-nostats"];

/// The video filter that logs each frame's presentation time.
pub const SHOWINFO: &str = "showinfo=checksum=0";

/// One decoded frame as the log describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedFrame {
    /// Its presentation time, seconds from the stream's start.
    pub pts: f64,
    /// Its size as decoded (`s:WxH`), before ffmpeg scales it to the output's: a source whose
    /// resolution changes mid-stream shows here, not in the pixels.
    pub size: Option<(u32, u32)>,
}

/// Reads ffmpeg's log until it closes: each frame's presentation time and decoded size sent
/// on `frames` in order, the stream's frame rate stored in `rate`. Returns the last error
/// line, without its level tag (empty when there was none).
pub fn read_log(
    log: impl Read,
    frames: &Sender<LoggedFrame>,
    rate: &Arc<Mutex<Option<f64>>>,
) -> String {
    let mut last_error = String::new();
    let mut r = BufReader::new(log);
    let mut raw = Vec::new();
    loop {
        raw.clear();
        match r.read_until(b'\n', &mut raw) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
        let line = String::from_utf8_lossy(&raw);
        let line = line.trim_end();
        if line.contains("Parsed_showinfo") {
            if let Some(t) = field(line, "pts_time:").and_then(|v| v.parse::<f64>().ok()) {
                let size = field(line, " s:").and_then(|v| {
                    let (w, h) = v.split_once('x')?;
                    Some((w.parse().ok()?, h.parse().ok()?))
                });
                let _ = frames.send(LoggedFrame { pts: t, size });
            } else if line.contains("config in") {
                if let Some(fps) = field(line, "frame_rate:").and_then(ratio) {
                    *rate.lock().unwrap_or_else(|p| p.into_inner()) = Some(fps);
                }
            }
            continue;
        }
        for tag in ["[error] ", "[fatal] ", "[panic] "] {
            if let Some(at) = line.find(tag) {
                last_error = format!("{}{}", &line[..at], &line[at + tag.len()..]);
            }
        }
    }
    last_error
}

/// The value after `key` (up to the next space or comma).
fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let rest = line[line.find(key)? + key.len()..].trim_start();
    let end = rest.find([' ', ',']).unwrap_or(rest.len());
    Some(&rest[..end])
}

/// `N/D` as a number; `None` for 0/0 or anything that is not a positive finite rate.
fn ratio(s: &str) -> Option<f64> {
    let (n, d) = s.split_once('/')?;
    let v = n.parse::<f64>().ok()? / d.parse::<f64>().ok()?;
    (v.is_finite() && v > 0.0).then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_the_rate_and_the_last_error_are_read_from_the_log() {
        let log = "[info] Input #0, mpegts, from 'x.ts':\n\
            [Parsed_showinfo_0 @ 0x55] [info] config in time_base: 1/90000, frame_rate: 25/1\n\
            [Parsed_showinfo_0 @ 0x55] [info] config out time_base: 0/0, frame_rate: 0/0\n\
            [Parsed_showinfo_0 @ 0x55] [info] n:   0 pts:      0 pts_time:0       pos: 564 fmt:yuv420p sar:1/1 s:320x180 i:P\n\
            [Parsed_showinfo_0 @ 0x55] [info] color_range:tv color_space:bt470bg\n\
            [h264 @ 0x56] [error] a broken slice\n\
            [Parsed_showinfo_0 @ 0x55] [info] n:   1 pts:   3600 pts_time:0.04    pos: 999\n\
            [error] tcp://h:1: Invalid data found when processing input\n";
        let (tx, rx) = std::sync::mpsc::channel();
        let rate = Arc::new(Mutex::new(None));
        let last = read_log(log.as_bytes(), &tx, &rate);
        drop(tx);
        let frames: Vec<LoggedFrame> = rx.iter().collect();
        assert_eq!(
            frames,
            vec![
                LoggedFrame {
                    pts: 0.0,
                    size: Some((320, 180))
                },
                LoggedFrame {
                    pts: 0.04,
                    size: None
                }
            ]
        );
        assert_eq!(*rate.lock().unwrap(), Some(25.0));
        assert_eq!(last, "tcp://h:1: Invalid data found when processing input");
        assert_eq!(ratio("0/0"), None);
        assert_eq!(
            ratio("30000/1001").map(|r| (r * 1000.0).round()),
            Some(29970.0)
        );
    }
}
