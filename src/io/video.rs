//! Video input through the `ffmpeg` program (any container and codec it reads): `ffprobe`
//! for the size, frame rate and frame count, `ffmpeg` piping raw RGBA frames. Frames are
//! numbered from 1 in decoding order.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};

use super::frames::LoadedFrame;
use super::IoError;

/// File extensions read as video.
pub const VIDEO_EXTENSIONS: [&str; 7] = ["mp4", "mkv", "avi", "mov", "webm", "m4v", "ts"];

/// Whether `path` names a video file (by its extension).
pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_lowercase().as_str()))
}

/// What `ffprobe` says of a video's first video stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VideoInfo {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub fps: f32,
    /// Number of frames.
    pub frames: usize,
}

fn missing(tool: &str, path: &Path, e: std::io::Error) -> IoError {
    IoError::invalid(
        path,
        format!("cannot run `{tool}` to read the video ({e}): install ffmpeg (Debian: apt-get install ffmpeg)"),
    )
}

/// Probes `path` with `ffprobe` (counting packets, so containers without a frame count work).
pub fn probe(path: &Path) -> Result<VideoInfo, IoError> {
    if !path.is_file() {
        return Err(IoError::invalid(path, "video file not found"));
    }
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_packets"])
        .args([
            "-show_entries",
            "stream=width,height,avg_frame_rate,nb_read_packets",
        ])
        .args(["-of", "default=noprint_wrappers=1"])
        .arg(path)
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
    let text = String::from_utf8_lossy(&out.stdout);
    let get = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{k}=")))
            .map(str::trim)
    };
    let num = |k: &str| {
        get(k)
            .and_then(|v| v.parse::<u64>().ok())
            .filter(|&v| v > 0)
    };
    let (Some(width), Some(height), Some(frames)) =
        (num("width"), num("height"), num("nb_read_packets"))
    else {
        return Err(IoError::invalid(
            path,
            format!("no video stream with a size and frames ({text:?})"),
        ));
    };
    let fps = get("avg_frame_rate")
        .and_then(|r| {
            let (a, b) = r.split_once('/')?;
            let (a, b): (f32, f32) = (a.parse().ok()?, b.parse().ok()?);
            (b > 0.0 && a > 0.0).then(|| a / b)
        })
        .unwrap_or(30.0);
    if width > 16384 || height > 16384 || frames > super::mot::MAX_FRAME as u64 {
        return Err(IoError::invalid(
            path,
            format!("{width}x{height}, {frames} frames: too large"),
        ));
    }
    Ok(VideoInfo {
        width: width as u32,
        height: height as u32,
        fps,
        frames: frames as usize,
    })
}

/// Decodes every frame of `path` in order, calling `each` with frame 1, 2, ... until it
/// returns false; stops with an error naming the frame when the stream ends early.
pub fn decode(
    path: &Path,
    info: &VideoInfo,
    mut each: impl FnMut(Result<LoadedFrame, IoError>) -> bool,
) {
    let child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(["-map", "0:v:0", "-f", "rawvideo", "-pix_fmt", "rgba", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => {
            each(Err(missing("ffmpeg", path, e)));
            return;
        }
    };
    let Some(mut stdout) = child.stdout.take() else {
        each(Err(IoError::invalid(path, "ffmpeg gave no output pipe")));
        return;
    };
    let bytes = info.width as usize * info.height as usize * 4;
    for number in 1..=info.frames {
        let mut rgba = vec![0u8; bytes];
        let r = match stdout.read_exact(&mut rgba) {
            Ok(()) => Ok(LoadedFrame {
                number: number as u32,
                width: info.width,
                height: info.height,
                rgba,
            }),
            Err(e) => Err(IoError::invalid(
                path,
                format!(
                    "frame {number} of {} could not be decoded ({e})",
                    info.frames
                ),
            )),
        };
        let stop = r.is_err();
        if !each(r) || stop {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}
