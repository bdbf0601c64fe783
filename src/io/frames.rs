//! Frames decoded on a prefetch thread with a bounded queue, so JPEG decoding overlaps compute.

use std::path::PathBuf;
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

use super::IoError;

/// One decoded frame, RGBA8.
#[derive(Clone, Debug)]
pub struct LoadedFrame {
    /// 1-based frame number.
    pub number: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGBA8 pixels, row-major (read as bytes; [`super::RgbaPixels::into_packed`] for the
    /// tracker).
    pub rgba: super::RgbaPixels,
}

/// Decodes frames in order on background threads, a bounded number ahead.
pub struct FramePrefetcher {
    /// One channel per decoding thread; frame `i` (0-based) comes from `rx[i % rx.len()]`.
    rx: Vec<Receiver<Result<LoadedFrame, IoError>>>,
    handles: Vec<JoinHandle<()>>,
    /// Frames handed out so far.
    next: usize,
    /// An error was handed out: the stream has ended.
    ended: bool,
}

/// Decodes one image file to RGBA8, checking its size when `expect` is given. A JPEG without
/// its end-of-image marker (a truncated file, which the decoder would pad silently) is an error.
pub fn decode_image(
    path: &std::path::Path,
    expect: Option<(u32, u32)>,
) -> Result<LoadedFrame, IoError> {
    let bytes = super::error::read_bytes(path)?;
    let format = image::ImageFormat::from_path(path)
        .or_else(|_| image::guess_format(&bytes))
        .map_err(|e| IoError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    if format == image::ImageFormat::Jpeg && !jpeg_is_complete(&bytes) {
        return Err(IoError::Image {
            path: path.to_path_buf(),
            message: "truncated JPEG (no end-of-image marker)".into(),
        });
    }
    let decoded = (format == image::ImageFormat::Jpeg)
        .then(|| jpeg_rgba(&bytes))
        .flatten();
    let (width, height, rgba) = match decoded {
        Some(d) => d,
        None => {
            let img = image::load_from_memory_with_format(&bytes, format).map_err(|e| {
                IoError::Image {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }
            })?;
            let rgba = img.to_rgba8();
            let (width, height) = rgba.dimensions();
            (width, height, super::RgbaPixels::from_rgba(rgba.as_raw()))
        }
    };
    if let Some((w, h)) = expect {
        if (w, h) != (width, height) {
            return Err(IoError::invalid(
                path,
                format!(
                    "image is {width}x{height}, expected {w}x{h} (seqinfo.ini or the first frame)"
                ),
            ));
        }
    }
    Ok(LoadedFrame {
        number: 1,
        width,
        height,
        rgba,
    })
}

/// A colour JPEG (YCbCr) decoded exactly as `image` decodes it (the same decoder, the same
/// options) but to RGBA, straight into the tracker's layout: one pass over the pixels, no RGB
/// buffer widened afterwards (the decoder's colour conversion writes alpha 255 as `to_rgba8`
/// does; a test holds the bytes equal). `None` for anything else (grey, CMYK, a decoding
/// error), which `image` then decodes or reports.
fn jpeg_rgba(bytes: &[u8]) -> Option<(u32, u32, super::RgbaPixels)> {
    use zune_core::colorspace::ColorSpace;
    let options = zune_core::options::DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(usize::MAX)
        .set_max_height(usize::MAX)
        // Before the headers are read: the decoder picks its colour conversion there.
        .jpeg_set_out_colorspace(ColorSpace::RGBA);
    let mut d = zune_jpeg::JpegDecoder::new_with_options(
        zune_core::bytestream::ZCursor::new(bytes),
        options,
    );
    d.decode_headers().ok()?;
    if d.input_colorspace()? != ColorSpace::YCbCr {
        return None;
    }
    let (w, h) = d.dimensions()?;
    if d.output_buffer_size()? != w * h * 4 {
        return None;
    }
    let mut rgba = super::RgbaPixels::zeroed(w * h);
    d.decode_into(rgba.bytes_mut()).ok()?;
    Some((w as u32, h as u32, rgba))
}

/// A JPEG ends with the end-of-image marker FF D9 (some writers pad after it with zeros).
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
    end >= 4 && bytes[end - 2..end] == [0xff, 0xd9]
}

/// Decodes frame `number` of a sequence (see [`decode_image`]); a missing file is named as the
/// missing frame.
pub fn decode_frame(
    path: &std::path::Path,
    number: u32,
    expect: Option<(u32, u32)>,
) -> Result<LoadedFrame, IoError> {
    if !path.exists() {
        return Err(IoError::invalid(path, format!("frame {number} is missing")));
    }
    let mut f = decode_image(path, expect)?;
    f.number = number;
    Ok(f)
}

impl FramePrefetcher {
    /// Decodes `paths` in order, at most `depth` frames ahead; with `expect`, each frame must
    /// have that size. Image files are decoded on several threads (frame `i` on thread
    /// `i % threads`; one JPEG decoder alone is slower than tracking on two cores), handed out
    /// in order: the same frames as one thread gives.
    pub fn new(paths: Vec<PathBuf>, expect: Option<(u32, u32)>, depth: usize) -> Self {
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, 4)
            .min(paths.len().max(1));
        let paths = std::sync::Arc::new(paths);
        let per_thread = depth.max(1).div_ceil(threads);
        let (mut rx, mut handles) = (Vec::new(), Vec::new());
        for k in 0..threads {
            let (tx, r) = sync_channel(per_thread);
            let paths = paths.clone();
            handles.push(std::thread::spawn(move || {
                for i in (k..paths.len()).step_by(threads) {
                    let r = decode_frame(&paths[i], i as u32 + 1, expect);
                    let stop = r.is_err();
                    if tx.send(r).is_err() || stop {
                        return;
                    }
                }
            }));
            rx.push(r);
        }
        Self {
            rx,
            handles,
            next: 0,
            ended: false,
        }
    }
}

impl FramePrefetcher {
    /// Runs `produce` on a background thread, which hands each decoded frame (or the error that
    /// ends the stream) to the callback it is given and stops when that returns false (the
    /// prefetcher was dropped); at most `depth` frames wait. How a video is read
    /// (`super::video::prefetch`) without this file knowing videos.
    pub fn spawn(
        depth: usize,
        produce: impl FnOnce(&mut dyn FnMut(Result<LoadedFrame, IoError>) -> bool) + Send + 'static,
    ) -> Self {
        let (tx, rx) = sync_channel(depth.max(1));
        let handle = std::thread::spawn(move || {
            produce(&mut |r| tx.send(r).is_ok());
        });
        Self {
            rx: vec![rx],
            handles: vec![handle],
            next: 0,
            ended: false,
        }
    }
}

impl Iterator for FramePrefetcher {
    type Item = Result<LoadedFrame, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.ended || self.rx.is_empty() {
            return None;
        }
        let r = self.rx[self.next % self.rx.len()].recv().ok()?;
        self.next += 1;
        // Nothing after an error, whatever the other threads decoded beyond it.
        self.ended = r.is_err();
        Some(r)
    }
}

impl Drop for FramePrefetcher {
    fn drop(&mut self) {
        // Unblock the producers (they fail to send) and wait for them.
        self.rx.clear();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn frames_come_in_order_and_stop_at_the_first_error() {
        // Removed when the test ends, passed or failed.
        let guard = tempfile::Builder::new()
            .prefix("homview-prefetch-")
            .tempdir()
            .unwrap();
        let dir = guard.path();
        let mut paths = Vec::new();
        for i in 0..12u32 {
            let p = dir.join(format!("{:06}.png", i + 1));
            // Frame 8 is missing; each frame's first pixel says which it is.
            if i != 7 {
                image::RgbaImage::from_pixel(5, 4, image::Rgba([i as u8, 0, 0, 255]))
                    .save(&p)
                    .unwrap();
            }
            paths.push(p);
        }
        let got: Vec<_> = super::FramePrefetcher::new(paths, Some((5, 4)), 3).collect();
        assert_eq!(got.len(), 8, "seven frames, then the error, then nothing");
        for (i, f) in got[..7].iter().enumerate() {
            let f = f.as_ref().unwrap();
            assert_eq!((f.number, f.rgba[0]), (i as u32 + 1, i as u8));
        }
        let e = got[7].as_ref().unwrap_err().to_string();
        assert!(e.contains("frame 8 is missing"), "{e}");
    }

    #[test]
    fn colour_jpegs_decode_as_image_decodes_them() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
        // A real photograph, and a synthetic frame as `homview synth` writes them.
        let guard = tempfile::Builder::new()
            .prefix("homview-jpeg-")
            .tempdir()
            .unwrap();
        let dir = guard.path();
        let cfg = crate::synth::SynthConfig::new(crate::synth::Preset::Pan, 3, 1, 203, 117);
        let s = crate::synth::generate(&cfg, dir).unwrap();
        for path in [root.join("aero1.jpg"), s.dir.join("img1/000001.jpg")] {
            let bytes = std::fs::read(&path).unwrap();
            let (w, h, fast) = super::jpeg_rgba(&bytes).expect("a colour JPEG");
            let reference = image::load_from_memory(&bytes).unwrap().to_rgba8();
            assert_eq!((w, h), reference.dimensions(), "{}", path.display());
            assert!(
                fast[..] == reference.into_raw()[..],
                "{}: pixels differ",
                path.display()
            );
        }
        // Not a JPEG at all: left to `image`, which names the problem.
        assert!(super::jpeg_rgba(b"not a jpeg").is_none());
    }
}
