//! Pictures of a tracking result: every box with its id and class in a colour per identity,
//! and trails of the last positions drawn through the homographies, so a trail stays on the
//! ground while the camera moves ([`Renderer`]); and a stabilized mosaic in the first frame's
//! view with the trajectories as ground paths ([`mosaic`]). Labels use the `font8x8` bitmap
//! font (public domain) at 8 pixels (larger only on frames wider than 2560), kept inside the
//! frame and clear of each other where there is room ([`Renderer::labels`]).

use std::collections::BTreeMap;

use image::{Rgb, RgbImage, RgbaImage};

use crate::detection::TrackRow;
use crate::geometry::Homography;

pub mod names;
pub use names::ClassNames;

/// A label placed on a frame: its text and its rectangle (left, top, width, height), pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The track's id, then its class name when it has one.
    pub text: String,
    /// The track it belongs to.
    pub id: u32,
    /// Left edge.
    pub x: i64,
    /// Top edge.
    pub y: i64,
    /// Width.
    pub w: i64,
    /// Height.
    pub h: i64,
}

impl Label {
    fn overlaps(&self, o: &Label) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
}

/// The font scale for a frame `width` pixels wide: 8-pixel glyphs up to 2560 px, then larger.
pub fn label_scale(width: u32) -> i64 {
    (width as i64 / 2560 + 1).clamp(1, 4)
}

fn colour(id: u32) -> [u8; 3] {
    // Golden-ratio hue steps give neighbouring ids distinct colours.
    let h = (id as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = (1.0 - (h % 2.0 - 1.0).abs()) * 255.0;
    let (r, g, b) = match h as u32 {
        0 => (255.0, x, 0.0),
        1 => (x, 255.0, 0.0),
        2 => (0.0, 255.0, x),
        3 => (0.0, x, 255.0),
        4 => (x, 0.0, 255.0),
        _ => (255.0, 0.0, x),
    };
    [r as u8, g as u8, b as u8]
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && x < img.width() as i64 && y < img.height() as i64 {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A line of `thickness` pixels from `a` to `b`.
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>, thickness: i64) {
    if ![a.0, a.1, b.0, b.1]
        .iter()
        .all(|v| v.is_finite() && v.abs() < 1e5)
    {
        return;
    }
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).max(1);
    for k in 0..=steps {
        let s = k as f64 / steps as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * s, a.1 + (b.1 - a.1) * s);
        for dy in 0..thickness {
            for dx in 0..thickness {
                put(img, x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

/// Text at (x, y) (top-left), 8x8 glyphs scaled by `scale`, on a dark background.
pub fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, c: [u8; 3], scale: i64) {
    let w = 8 * scale * text.chars().count() as i64;
    for yy in y - 1..y + 8 * scale + 1 {
        for xx in x - 1..x + w + 1 {
            put(img, xx, yy, Rgb([0, 0, 0]));
        }
    }
    for (k, ch) in text.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY
            .get(ch as usize)
            .copied()
            .unwrap_or(font8x8::legacy::NOTHING_TO_DISPLAY);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    for sy in 0..scale {
                        for sx in 0..scale {
                            put(
                                img,
                                x + (k as i64 * 8 + col) * scale + sx,
                                y + row as i64 * scale + sy,
                                Rgb(c),
                            );
                        }
                    }
                }
            }
        }
    }
}

/// Draws 2-pixel box outlines of `rows` into an RGB image.
pub fn draw_tracks(img: &mut RgbImage, rows: &[TrackRow]) {
    for r in rows {
        let c = Rgb(colour(r.id));
        let b = r.bbox;
        let (x0, y0, x1, y1) = (b.left, b.top, b.left + b.width, b.top + b.height);
        for (p, q) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            line(img, p, q, c, 2);
        }
    }
}

/// Cumulative homographies H(0 -> t) from the per-frame H(t-1 -> t).
pub fn cumulative(to_prev: &[Homography]) -> Vec<Homography> {
    let mut out = Vec::with_capacity(to_prev.len());
    let mut h = Homography::identity();
    for (t, step) in to_prev.iter().enumerate() {
        if t > 0 {
            h = step.after(&h).normalized();
        }
        out.push(h);
    }
    out
}

/// A track's ground path: (frame, bottom-centre of its box in frame 0's coordinates).
pub type GroundPath = Vec<(usize, (f64, f64))>;

/// Draws frames of a result: boxes, labels and ground-fixed trails.
pub struct Renderer {
    /// Rows per frame (0-based index).
    by_frame: Vec<Vec<TrackRow>>,
    /// H(0 -> t) per frame.
    cum: Vec<Homography>,
    /// Trail length, frames.
    trail: usize,
    /// Bottom-centre of each track's box per frame, in frame 0's coordinates.
    ground: BTreeMap<u32, GroundPath>,
    /// How class ids are named on labels.
    names: ClassNames,
}

impl Renderer {
    /// Track `id`'s ground path: (frame, bottom-centre in frame 0's coordinates).
    pub fn ground_path(&self, id: u32) -> &[(usize, (f64, f64))] {
        self.ground.get(&id).map_or(&[], Vec::as_slice)
    }
}

impl Renderer {
    /// A renderer for `frames` frames with homographies `to_prev` (H(t-1 -> t)) and trails of
    /// the last `trail` frames.
    pub fn new(rows: &[TrackRow], to_prev: &[Homography], trail: usize) -> Self {
        let n = to_prev.len();
        let cum = cumulative(to_prev);
        let mut by_frame = vec![Vec::new(); n];
        let mut ground: BTreeMap<u32, GroundPath> = BTreeMap::new();
        for r in rows {
            let t = r.frame as usize - 1;
            if t >= n {
                continue;
            }
            by_frame[t].push(*r);
            let foot = (r.bbox.left + r.bbox.width / 2.0, r.bbox.top + r.bbox.height);
            if let Some(p) = cum[t].inverse().and_then(|inv| inv.apply(foot.0, foot.1)) {
                ground.entry(r.id).or_default().push((t, p));
            }
        }
        for v in ground.values_mut() {
            v.sort_by_key(|e| e.0);
        }
        Self {
            by_frame,
            cum,
            trail,
            ground,
            names: ClassNames::Numbers,
        }
    }

    /// Labels name classes with `names` (default: the numbers).
    pub fn with_class_names(mut self, names: ClassNames) -> Self {
        self.names = names;
        self
    }

    /// The labels of frame `t` on a `width` x `height` frame: "id class" (or "id" without a
    /// class), each placed above its box, else inside its top edge, else below it, whichever
    /// first stays inside the frame and clear of the labels placed before (larger boxes
    /// first); when none is clear, above the box. Always inside the frame.
    pub fn labels(&self, t: usize, width: u32, height: u32) -> Vec<Label> {
        let Some(rows) = self.by_frame.get(t) else {
            return Vec::new();
        };
        let scale = label_scale(width);
        let glyph = 8 * scale;
        let mut order: Vec<&TrackRow> = rows.iter().collect();
        order.sort_by(|a, b| {
            let area = |r: &TrackRow| r.bbox.width * r.bbox.height;
            area(b).total_cmp(&area(a)).then(a.id.cmp(&b.id))
        });
        let mut placed: Vec<Label> = Vec::with_capacity(order.len());
        for r in order {
            let text = match self.names.name(r.class) {
                Some(c) => format!("{} {c}", r.id),
                None => r.id.to_string(),
            };
            let w = glyph * text.chars().count() as i64 + 2;
            let h = glyph + 2;
            let left = r.bbox.left.round() as i64;
            let (top, bottom) = (
                r.bbox.top.round() as i64,
                (r.bbox.top + r.bbox.height).round() as i64,
            );
            let fit = |x: i64, y: i64| Label {
                text: text.clone(),
                id: r.id,
                x: x.clamp(0, (width as i64 - w).max(0)),
                y: y.clamp(0, (height as i64 - h).max(0)),
                w,
                h,
            };
            let candidates = [fit(left, top - h), fit(left, top), fit(left, bottom)];
            let chosen = candidates
                .iter()
                .find(|c| !placed.iter().any(|p| p.overlaps(c)))
                .unwrap_or(&candidates[0])
                .clone();
            placed.push(chosen);
        }
        placed
    }

    /// Draws frame `t` (0-based) over `img`: trails (projected from frame 0 into t, so they stay
    /// on the ground), boxes, and "id class" labels.
    pub fn draw(&self, t: usize, img: &mut RgbImage) {
        let Some(rows) = self.by_frame.get(t) else {
            return;
        };
        let h = self.cum[t];
        for r in rows {
            let Some(path) = self.ground.get(&r.id) else {
                continue;
            };
            let recent: Vec<(f64, f64)> = path
                .iter()
                .filter(|(s, _)| *s <= t && s + self.trail >= t)
                .filter_map(|(_, p)| h.apply(p.0, p.1))
                .collect();
            for w in recent.windows(2) {
                line(img, w[0], w[1], Rgb(colour(r.id)), 2);
            }
        }
        draw_tracks(img, rows);
        let scale = label_scale(img.width());
        for l in self.labels(t, img.width(), img.height()) {
            draw_text(img, l.x + 1, l.y + 1, &l.text, colour(l.id), scale);
        }
    }
}

/// The frames warped into frame 0's view (a mosaic growing with the flight, later frames on
/// top), every `step`-th frame, with the trajectories as ground paths. The canvas covers the
/// warped frames, at most `max_side` pixels on a side (scaled down to fit).
pub fn mosaic(
    frames: &mut dyn Iterator<Item = RgbImage>,
    rows: &[TrackRow],
    to_prev: &[Homography],
    step: usize,
    max_side: u32,
) -> RgbImage {
    let cum = cumulative(to_prev);
    let frames: Vec<(usize, RgbImage)> = frames
        .enumerate()
        .filter(|(t, _)| t % step.max(1) == 0 || *t + 1 == to_prev.len())
        .collect();
    let Some((_, first)) = frames.first() else {
        return RgbImage::new(1, 1);
    };
    let (w, h) = (first.width() as f64, first.height() as f64);
    // Bounds of every warped frame in frame 0's coordinates.
    let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, w, h);
    for (t, _) in &frames {
        let Some(inv) = cum[*t].inverse() else {
            continue;
        };
        for (x, y) in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)] {
            if let Some(p) = inv
                .apply(x, y)
                .filter(|p| p.0.abs() < 1e5 && p.1.abs() < 1e5)
            {
                (x0, y0, x1, y1) = (x0.min(p.0), y0.min(p.1), x1.max(p.0), y1.max(p.1));
            }
        }
    }
    let scale = (max_side as f64 / (x1 - x0).max(y1 - y0)).min(1.0);
    let (cw, ch) = (
        ((x1 - x0) * scale).ceil() as u32,
        ((y1 - y0) * scale).ceil() as u32,
    );
    let mut canvas = RgbImage::from_pixel(cw.max(1), ch.max(1), Rgb([24, 24, 24]));
    for (t, img) in &frames {
        let h0t = cum[*t];
        for cy in 0..canvas.height() {
            for cx in 0..canvas.width() {
                let (gx, gy) = (cx as f64 / scale + x0, cy as f64 / scale + y0);
                if let Some((u, v)) = h0t.apply(gx, gy) {
                    if u >= 0.0 && v >= 0.0 && u < w - 1.0 && v < h - 1.0 {
                        canvas.put_pixel(cx, cy, *img.get_pixel(u as u32, v as u32));
                    }
                }
            }
        }
    }
    let r = Renderer::new(rows, to_prev, usize::MAX);
    for (id, path) in &r.ground {
        let pts: Vec<(f64, f64)> = path
            .iter()
            .map(|(_, p)| ((p.0 - x0) * scale, (p.1 - y0) * scale))
            .collect();
        for wdw in pts.windows(2) {
            line(&mut canvas, wdw[0], wdw[1], Rgb(colour(*id)), 2);
        }
    }
    canvas
}

/// Where rendered frames go: numbered PNGs in a folder, or an H.264 `.mp4` through `ffmpeg`.
pub enum FrameSink {
    /// `DIR/000001.png`, ...
    Pngs(std::path::PathBuf, u32),
    /// An `ffmpeg` process reading raw RGB frames; the file is complete once `finish` ran.
    Mp4(std::process::Child, std::path::PathBuf),
}

impl FrameSink {
    /// A sink for `out`: an `.mp4` file (written to a temporary name, renamed by `finish`), else a
    /// folder of PNG frames.
    pub fn create(
        out: &std::path::Path,
        width: u32,
        height: u32,
        fps: f32,
    ) -> Result<Self, crate::io::IoError> {
        use crate::io::IoError;
        if out.extension().and_then(|e| e.to_str()) == Some("mp4") {
            if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(d).map_err(|e| IoError::file(d, e))?;
            }
            // A name of this process's own: concurrent renders never share a temporary file, and
            // those of killed runs are removed.
            crate::io::write::remove_stale_temp_files_of(out, "partial.mp4");
            let tmp = crate::io::temp_path(out, "partial.mp4");
            let child = std::process::Command::new("ffmpeg")
                .args(["-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s"])
                .arg(format!("{width}x{height}"))
                .args(["-r", &format!("{fps}"), "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
                .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
                .arg(crate::io::video::ffmpeg_input(&tmp))
                .stdin(std::process::Stdio::piped())
                .spawn()
                .map_err(|e| {
                    IoError::invalid(out, format!("cannot run ffmpeg to write the video ({e}): install ffmpeg or give a folder for PNG frames"))
                })?;
            return Ok(FrameSink::Mp4(child, out.to_path_buf()));
        }
        std::fs::create_dir_all(out).map_err(|e| IoError::file(out, e))?;
        Ok(FrameSink::Pngs(out.to_path_buf(), 0))
    }

    /// Adds the next frame.
    pub fn push(&mut self, img: &RgbImage) -> Result<(), crate::io::IoError> {
        use crate::io::IoError;
        use std::io::Write;
        match self {
            FrameSink::Pngs(dir, n) => {
                *n += 1;
                let p = dir.join(format!("{:06}.png", *n));
                img.save(&p).map_err(|e| IoError::Image {
                    path: p.clone(),
                    message: e.to_string(),
                })
            }
            FrameSink::Mp4(child, out) => child
                .stdin
                .as_mut()
                .ok_or_else(|| IoError::invalid(out, "ffmpeg's input closed"))?
                .write_all(img.as_raw())
                .map_err(|e| IoError::file(out, e)),
        }
    }

    /// Gives up the output: ffmpeg is stopped and the temporary video removed.
    pub fn abort(self) {
        if let FrameSink::Mp4(mut child, out) = self {
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_file(crate::io::temp_path(&out, "partial.mp4"));
        }
    }

    /// Completes the output (waits for ffmpeg and renames the video into place).
    pub fn finish(self) -> Result<(), crate::io::IoError> {
        use crate::io::IoError;
        match self {
            FrameSink::Pngs(..) => Ok(()),
            FrameSink::Mp4(mut child, out) => {
                drop(child.stdin.take());
                let st = child.wait().map_err(|e| IoError::file(&out, e))?;
                let tmp = crate::io::temp_path(&out, "partial.mp4");
                if !st.success() {
                    let _ = std::fs::remove_file(&tmp);
                    return Err(IoError::invalid(&out, "ffmpeg failed to encode the video"));
                }
                std::fs::rename(&tmp, &out).map_err(|e| IoError::file(&out, e))
            }
        }
    }
}

/// Renders every frame of `seq` with `rows` (trails of `trail` frames, classes named by
/// `names`) into `out` (a folder of PNGs, or an `.mp4`).
pub fn render_sequence(
    seq: &crate::io::Sequence,
    rows: &[TrackRow],
    to_prev: &[Homography],
    trail: usize,
    names: &ClassNames,
    out: &std::path::Path,
) -> Result<(), crate::io::IoError> {
    let r = Renderer::new(rows, to_prev, trail).with_class_names(names.clone());
    let mut sink = FrameSink::create(out, seq.width, seq.height, seq.frame_rate)?;
    let mut draw_all = || -> Result<(), crate::io::IoError> {
        for (t, f) in seq.prefetch(4).enumerate() {
            let f = f?;
            let mut img = image::DynamicImage::ImageRgba8(
                RgbaImage::from_raw(f.width, f.height, f.rgba.into_bytes()).ok_or_else(|| {
                    crate::io::IoError::invalid(&seq.dir, format!("frame {}: bad size", t + 1))
                })?,
            )
            .to_rgb8();
            r.draw(t, &mut img);
            sink.push(&img)?;
        }
        Ok(())
    };
    match draw_all() {
        Ok(()) => sink.finish(),
        Err(e) => {
            sink.abort();
            Err(e)
        }
    }
}

/// The stabilized mosaic of `seq` (every `step`-th frame warped into frame 0's view) with the
/// trajectories of `rows` as ground paths.
pub fn render_mosaic(
    seq: &crate::io::Sequence,
    rows: &[TrackRow],
    to_prev: &[Homography],
    step: usize,
    max_side: u32,
) -> Result<RgbImage, crate::io::IoError> {
    let mut frames = Vec::new();
    for f in seq.prefetch(4) {
        let f = f?;
        let img = RgbaImage::from_raw(f.width, f.height, f.rgba.into_bytes())
            .ok_or_else(|| crate::io::IoError::invalid(&seq.dir, "bad frame size"))?;
        frames.push(image::DynamicImage::ImageRgba8(img).to_rgb8());
    }
    Ok(mosaic(
        &mut frames.into_iter(),
        rows,
        to_prev,
        step,
        max_side,
    ))
}
