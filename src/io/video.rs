//! Video input through the `ffmpeg` program (any container and codec it reads): `ffprobe`
//! for the size, frame rate and frame count, `ffmpeg` piping raw RGBA frames. Frames are
//! numbered from 1 in the order they are stored, one number per frame of the file, also when
//! the frame rate varies.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;

use super::frames::LoadedFrame;
use super::video_head::HeadStart;
use super::IoError;

/// File extensions read as video.
pub const VIDEO_EXTENSIONS: [&str; 7] = ["mp4", "mkv", "avi", "mov", "webm", "m4v", "ts"];

/// Whether `path` names a video file (by its extension; a folder named `x.mp4` is a folder).
pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_lowercase().as_str()))
        && !path.is_dir()
}

/// What `ffprobe` says of a video's first video stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VideoInfo {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second (the average: a variable-rate video has no single rate).
    pub fps: f32,
    /// Number of frames.
    pub frames: usize,
    /// The shortest and longest interval between consecutive frames, seconds, when they differ
    /// by more than 1% (a variable-frame-rate video); `None` for a constant rate.
    pub variable_rate: Option<(f64, f64)>,
}

impl VideoInfo {
    /// What decoding does with the file's timing, in words, for a variable-rate video.
    pub fn timing_note(&self) -> Option<String> {
        let (lo, hi) = self.variable_rate?;
        Some(format!(
            "variable frame rate (frames {:.0} to {:.0} ms apart): frames are numbered as stored \
             in the file, 1 to {}, none duplicated or dropped (result frame N is the file's N-th \
             frame); rates in seconds use the average, {:.2} fps",
            lo * 1e3,
            hi * 1e3,
            self.frames,
            self.fps
        ))
    }
}

fn missing(tool: &str, path: &Path, e: std::io::Error) -> IoError {
    IoError::invalid(
        path,
        format!("cannot run `{tool}` to read the video ({e}): install ffmpeg (Debian: apt-get install ffmpeg)"),
    )
}

/// `path` as an ffmpeg input or output: through the `file:` protocol, so a name starting with
/// `-` is not taken for an option, nor `a:b.mp4` for protocol `a`.
pub(crate) fn ffmpeg_input(path: &Path) -> std::ffi::OsString {
    let mut s = std::ffi::OsString::from("file:");
    if path.is_absolute() {
        s.push(path);
    } else {
        s.push(Path::new(".").join(path));
    }
    s
}

/// A rational `a/b` as ffprobe prints it.
fn rational(r: &str) -> Option<f64> {
    let (a, b) = r.split_once('/')?;
    let (a, b): (f64, f64) = (a.parse().ok()?, b.parse().ok()?);
    (b > 0.0 && a > 0.0).then(|| a / b)
}

/// Probes `path` with `ffprobe` in one pass over the packets: the size, the frame count (by
/// counting packets, so containers without a frame count work), the packets' timestamps (a
/// variable frame rate is reported) and the size of every key frame (a size that changes
/// mid-stream is an error: ffmpeg would rescale such frames silently).
pub fn probe(path: &Path) -> Result<VideoInfo, IoError> {
    if !path.is_file() {
        return Err(IoError::invalid(path, "video file not found"));
    }
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_packets"])
        .args(["-skip_frame", "nokey"])
        .args([
            "-show_entries",
            "stream=width,height,avg_frame_rate,nb_read_packets,time_base:frame=width,height:packet=pts",
        ])
        .args(["-of", "json"])
        .arg(ffmpeg_input(path))
        .output()
        .map_err(|e| missing("ffprobe", path, e))?;
    if !out.status.success() {
        return Err(IoError::invalid(
            path,
            format!(
                "ffprobe cannot read it: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    let json: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| IoError::invalid(path, format!("ffprobe's output is not JSON: {e}")))?;
    let stream = &json["streams"][0];
    let num = |k: &str| {
        let v = &stream[k];
        v.as_u64()
            .or_else(|| v.as_str().and_then(|s| s.parse().ok()))
            .filter(|&v| v > 0)
    };
    let (Some(width), Some(height), Some(frames)) =
        (num("width"), num("height"), num("nb_read_packets"))
    else {
        return Err(IoError::invalid(
            path,
            format!("no video stream with a size and frames ({stream})"),
        ));
    };
    let fps = stream["avg_frame_rate"]
        .as_str()
        .and_then(rational)
        .unwrap_or(30.0) as f32;
    if width > 16384 || height > 16384 || frames > super::mot::MAX_FRAME as u64 {
        return Err(IoError::invalid(
            path,
            format!("{width}x{height}, {frames} frames: too large"),
        ));
    }
    let events = json["packets_and_frames"].as_array().map_or(&[][..], |v| v);
    let mut key = 0;
    let mut pts = Vec::new();
    for e in events {
        match e["type"].as_str() {
            Some("frame") => {
                key += 1;
                let (w, h) = (e["width"].as_u64(), e["height"].as_u64());
                if (w, h) != (Some(width), Some(height)) {
                    return Err(IoError::invalid(
                        path,
                        format!(
                            "the frame size changes mid-stream, from {width}x{height} to {}x{} \
                             at key frame {key}: HomView tracks one frame size per sequence \
                             (re-encode it at one size, e.g. ffmpeg -i IN -vf scale={width}:{height} OUT)",
                            w.unwrap_or(0),
                            h.unwrap_or(0)
                        ),
                    ));
                }
            }
            Some("packet") => {
                if let Some(p) = e["pts"].as_i64() {
                    pts.push(p);
                }
            }
            _ => {}
        }
    }
    let time_base = stream["time_base"]
        .as_str()
        .and_then(rational)
        .unwrap_or(0.0);
    Ok(VideoInfo {
        width: width as u32,
        height: height as u32,
        fps,
        frames: frames as usize,
        variable_rate: variable_rate(pts, time_base),
    })
}

/// The shortest and longest frame interval (seconds) when they differ by more than 1%.
fn variable_rate(mut pts: Vec<i64>, time_base: f64) -> Option<(f64, f64)> {
    pts.sort_unstable();
    pts.dedup();
    let gaps: Vec<i64> = pts.windows(2).map(|w| w[1] - w[0]).collect();
    let (lo, hi) = (*gaps.iter().min()?, *gaps.iter().max()?);
    (time_base > 0.0 && hi as f64 > lo as f64 * 1.01 + 1.0)
        .then_some((lo as f64 * time_base, hi as f64 * time_base))
}

/// Decodes the frames of a video on a background thread (see [`decode`]), at most `depth`
/// frames ahead.
pub fn prefetch(path: PathBuf, info: VideoInfo, depth: usize) -> super::FramePrefetcher {
    super::FramePrefetcher::spawn(depth, move |each| decode(&path, &info, each))
}

/// ffmpeg's hardware decoding flags: `-hwaccel auto` (a hardware decoder where ffmpeg finds
/// one, else its software decoder on threads), or the method named by `HOMVIEW_HWACCEL`
/// (`cuda`, `vaapi`, ...); `HOMVIEW_HWACCEL=none` decodes in software only. H.264 and HEVC
/// decoding is bit-exact by the standards, so the frames are the same either way; `none`
/// rules out a driver that is not.
pub fn hwaccel_args() -> Vec<String> {
    let method = std::env::var("HOMVIEW_HWACCEL").unwrap_or_else(|_| "auto".into());
    match method.trim() {
        "" | "none" | "off" => Vec::new(),
        m => vec!["-hwaccel".into(), m.into()],
    }
}

/// Starts the ffmpeg that decodes `path` to raw RGBA on its standard output, and a thread that
/// drains its messages as they come (a full pipe would stop it), kept to say why a frame
/// could not be had.
pub(crate) fn spawn_ffmpeg(path: &Path) -> std::io::Result<(Child, Option<JoinHandle<String>>)> {
    // `-fps_mode passthrough`: every decoded frame once, in the file's order, whatever its
    // timestamp (the default constant-rate output would duplicate and drop frames of a
    // variable-rate video).
    let mut child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin"])
        .args(hwaccel_args())
        .arg("-i")
        .arg(ffmpeg_input(path))
        .args(["-map", "0:v:0", "-fps_mode", "passthrough"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgba", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let messages = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut all = Vec::new();
            let _ = e.read_to_end(&mut all);
            String::from_utf8_lossy(&all).into_owned()
        })
    });
    Ok((child, messages))
}

/// Decodes every frame of `path` in order, calling `each` with frame 1, 2, ... until it
/// returns false; stops with an error naming the frame when the stream ends early.
pub fn decode(
    path: &Path,
    info: &VideoInfo,
    each: impl FnMut(Result<LoadedFrame, IoError>) -> bool,
) {
    let mut each = each;
    let (mut child, messages) = match spawn_ffmpeg(path) {
        Ok(c) => c,
        Err(e) => {
            each(Err(missing("ffmpeg", path, e)));
            return;
        }
    };
    let Some(stdout) = child.stdout.take() else {
        each(Err(IoError::invalid(path, "ffmpeg gave no output pipe")));
        return;
    };
    decode_from(path, info, (child, stdout, messages), each);
}

/// Decodes the frames of a video whose ffmpeg was started early ([`HeadStart`]), on a
/// background thread, at most `depth` frames ahead.
pub fn prefetch_started(
    path: PathBuf,
    info: VideoInfo,
    started: HeadStart,
    depth: usize,
) -> super::FramePrefetcher {
    super::FramePrefetcher::spawn(depth, move |each| match started.take() {
        Some(running) => decode_from(&path, &info, running, each),
        None => decode(&path, &info, each),
    })
}

/// The frames of a running ffmpeg (its process, its output from the first byte, its
/// messages), as [`decode`] gives them.
fn decode_from(
    path: &Path,
    info: &VideoInfo,
    (mut child, mut stdout, mut messages): (Child, impl Read, Option<JoinHandle<String>>),
    mut each: impl FnMut(Result<LoadedFrame, IoError>) -> bool,
) {
    let said = |messages: Option<JoinHandle<String>>| -> String {
        let text = messages.and_then(|m| m.join().ok()).unwrap_or_default();
        // The last lines name the cause; hardware probing notes come first.
        let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        let tail = lines[lines.len().saturating_sub(3)..].join("; ");
        if tail.is_empty() {
            String::new()
        } else {
            format!("; ffmpeg said: {tail}")
        }
    };
    let bytes = info.width as usize * info.height as usize * 4;
    for number in 1..=info.frames {
        let mut rgba = super::RgbaPixels::zeroed(bytes / 4);
        let r = match stdout.read_exact(rgba.bytes_mut()) {
            Ok(()) => Ok(LoadedFrame {
                number: number as u32,
                width: info.width,
                height: info.height,
                rgba,
            }),
            Err(e) => {
                // Ended (or stuck): stop ffmpeg so its messages are complete.
                let _ = child.kill();
                let _ = child.wait();
                Err(IoError::invalid(
                    path,
                    format!(
                        "frame {number} of {} could not be decoded ({e}){}",
                        info.frames,
                        said(messages.take())
                    ),
                ))
            }
        };
        let stop = r.is_err();
        if !each(r) || stop {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}
