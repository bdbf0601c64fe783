//! Frames decoded on a prefetch thread with a bounded queue, so JPEG decoding overlaps compute.

use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

use super::IoError;

/// One decoded frame, RGBA8.
pub struct LoadedFrame {
    /// 1-based frame number.
    pub number: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGBA8 pixels, row-major.
    pub rgba: Vec<u8>,
}

/// Decodes `paths` in order on a background thread, at most `depth` frames ahead.
pub struct FramePrefetcher {
    rx: Receiver<Result<LoadedFrame, IoError>>,
    handle: Option<JoinHandle<()>>,
}

/// Decodes one image file to RGBA8, checking its size when `expect` is given.
pub fn decode_frame(
    path: &std::path::Path,
    number: u32,
    expect: Option<(u32, u32)>,
) -> Result<LoadedFrame, IoError> {
    if !path.exists() {
        return Err(IoError::invalid(path, format!("frame {number} is missing")));
    }
    let img = image::open(path).map_err(|e| IoError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let rgba = img.to_rgba8();
    let (width, height) = rgba.dimensions();
    if let Some((w, h)) = expect {
        if (w, h) != (width, height) {
            return Err(IoError::invalid(
                path,
                format!("frame {number} is {width}x{height}, expected {w}x{h} (seqinfo.ini)"),
            ));
        }
    }
    Ok(LoadedFrame {
        number,
        width,
        height,
        rgba: rgba.into_raw(),
    })
}

impl FramePrefetcher {
    /// Decodes `paths` in order on a background thread, at most `depth` frames ahead; with `expect`, each frame must have that size.
    pub fn new(paths: Vec<PathBuf>, expect: Option<(u32, u32)>, depth: usize) -> Self {
        let (tx, rx) = sync_channel(depth.max(1));
        let handle = std::thread::spawn(move || {
            for (i, p) in paths.iter().enumerate() {
                let r = decode_frame(p, i as u32 + 1, expect);
                let stop = r.is_err();
                if tx.send(r).is_err() || stop {
                    return;
                }
            }
        });
        Self {
            rx,
            handle: Some(handle),
        }
    }
}

impl Iterator for FramePrefetcher {
    type Item = Result<LoadedFrame, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.rx.recv().ok()
    }
}

impl Drop for FramePrefetcher {
    fn drop(&mut self) {
        // Unblock the producer (it fails to send) and wait for it.
        let (_, dummy) = sync_channel(1);
        let rx = std::mem::replace(&mut self.rx, dummy);
        drop(rx);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
