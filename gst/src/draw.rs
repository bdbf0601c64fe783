//! `draw=true`: the tracks drawn onto the frames by the renderer of `homview track --render`
//! (boxes, "id class" labels, trails that stay on the ground), on packed RGB frames in place.

use gst_video::VideoFormat;
use homview::geometry::Homography;
use homview::render::Renderer;
use homview::TrackRow;

/// Where R, G and B sit in a pixel of `format`, and the bytes per pixel; `None` for formats
/// drawing does not take (planar YUV).
pub fn channels(format: VideoFormat) -> Option<([usize; 3], usize)> {
    match format {
        VideoFormat::Rgba | VideoFormat::Rgbx => Some(([0, 1, 2], 4)),
        VideoFormat::Bgra | VideoFormat::Bgrx => Some(([2, 1, 0], 4)),
        VideoFormat::Rgb => Some(([0, 1, 2], 3)),
        VideoFormat::Bgr => Some(([2, 1, 0], 3)),
        _ => None,
    }
}

/// A renderer over the last frames (`window`: each frame's rows and H(t-1 -> t), oldest first)
/// and the index of the newest frame in it.
pub fn renderer(
    window: &std::collections::VecDeque<(Vec<TrackRow>, Homography)>,
    trail: usize,
) -> (Renderer, usize) {
    let mut rows = Vec::new();
    let mut to_prev = Vec::with_capacity(window.len());
    for (k, (frame_rows, h)) in window.iter().enumerate() {
        rows.extend(frame_rows.iter().map(|r| TrackRow {
            frame: k as u32 + 1,
            ..*r
        }));
        // The window starts at its first frame: nothing before it to map from.
        to_prev.push(if k == 0 { Homography::identity() } else { *h });
    }
    (
        Renderer::new(&rows, &to_prev, trail),
        window.len().saturating_sub(1),
    )
}

/// Runs `paint` on the frame (`plane`, rows `stride` bytes apart, `width` x `height`) as an RGB
/// image and writes the painted colours back, other bytes (alpha, padding) untouched.
pub fn draw(
    plane: &mut [u8],
    stride: usize,
    format: VideoFormat,
    width: u32,
    height: u32,
    paint: impl FnOnce(&mut image::RgbImage),
) {
    let Some((at, bpp)) = channels(format) else {
        return;
    };
    let (w, h) = (width as usize, height as usize);
    if plane.len() < stride * (h.saturating_sub(1)) + w * bpp {
        return;
    }
    let mut img = image::RgbImage::new(width, height);
    for (y, row) in img.rows_mut().enumerate() {
        for (x, p) in row.enumerate() {
            let o = y * stride + x * bpp;
            p.0 = [plane[o + at[0]], plane[o + at[1]], plane[o + at[2]]];
        }
    }
    paint(&mut img);
    for (y, row) in img.rows().enumerate() {
        for (x, p) in row.enumerate() {
            let o = y * stride + x * bpp;
            for c in 0..3 {
                plane[o + at[c]] = p.0[c];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn painting_changes_only_what_was_painted_and_keeps_alpha() {
        let (w, h) = (8u32, 4u32);
        let stride = 4 * w as usize + 8;
        let mut plane: Vec<u8> = (0..stride * h as usize)
            .map(|k| (k * 7 % 251) as u8)
            .collect();
        let before = plane.clone();
        // BGRx: paint pixel (2, 1) pure red.
        draw(&mut plane, stride, VideoFormat::Bgrx, w, h, |img| {
            img.put_pixel(2, 1, image::Rgb([255, 0, 0]))
        });
        let o = stride + 2 * 4;
        assert_eq!(&plane[o..o + 4], &[0, 0, 255, before[o + 3]]);
        for k in (0..plane.len()).filter(|&k| !(o..o + 3).contains(&k)) {
            assert_eq!(plane[k], before[k], "byte {k}");
        }
        // Nothing painted: nothing changes.
        draw(&mut plane, stride, VideoFormat::Bgrx, w, h, |_| {});
        assert_eq!(&plane[..o], &before[..o]);
        assert!(channels(VideoFormat::Nv12).is_none());
    }
}
