//! Overlays: track boxes drawn on frames, one colour per identity, for people to look at.

use crate::detection::TrackRow;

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

/// Draws 2-pixel box outlines of `rows` into an RGB image.
pub fn draw_tracks(img: &mut image::RgbImage, rows: &[TrackRow]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    for r in rows {
        let c = image::Rgb(colour(r.id));
        let (x0, y0) = (r.bbox.left.round() as i64, r.bbox.top.round() as i64);
        let (x1, y1) = (
            (r.bbox.left + r.bbox.width).round() as i64,
            (r.bbox.top + r.bbox.height).round() as i64,
        );
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && x < w && y < h {
                img.put_pixel(x as u32, y as u32, c);
            }
        };
        for t in 0..2 {
            for x in x0..=x1 {
                put(x, y0 + t);
                put(x, y1 - t);
            }
            for y in y0..=y1 {
                put(x0 + t, y);
                put(x1 - t, y);
            }
        }
    }
}
