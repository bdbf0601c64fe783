//! A mapped video frame to the tracker's input: RGBA packed one pixel per `u32`, R in the low
//! byte (as `homview::features::pyramid::pack_rgba` makes it). Packed RGB formats are
//! reordered; planar YUV (I420, NV12) is converted with BT.601's limited-range matrix, the one
//! decoders of camera video use.

use gst_video::VideoFormat;

/// The raw formats the element takes (what decoders and cameras give).
pub const FORMATS: &[VideoFormat] = &[
    VideoFormat::Rgba,
    VideoFormat::Rgbx,
    VideoFormat::Bgra,
    VideoFormat::Bgrx,
    VideoFormat::Rgb,
    VideoFormat::Bgr,
    VideoFormat::Nv12,
    VideoFormat::I420,
];

/// One pixel, R in the low byte, opaque.
#[inline]
fn pixel(r: u8, g: u8, b: u8) -> u32 {
    u32::from(r) | u32::from(g) << 8 | u32::from(b) << 16 | 0xff00_0000
}

/// BT.601 limited range (Y 16-235, chroma 16-240) to RGB, in integers.
#[inline]
fn yuv(y: u8, u: u8, v: u8) -> u32 {
    let c = (i32::from(y) - 16).max(0) * 298;
    let (d, e) = (i32::from(u) - 128, i32::from(v) - 128);
    let clamp = |x: i32| ((x + 128) >> 8).clamp(0, 255) as u8;
    pixel(
        clamp(c + 409 * e),
        clamp(c - 100 * d - 208 * e),
        clamp(c + 516 * d),
    )
}

/// The frame of `format`, `width` x `height`, whose planes are `planes` with row strides
/// `strides` (bytes), packed; `None` for a format not in [`FORMATS`] or planes too short.
pub fn packed_rgba(
    format: VideoFormat,
    width: usize,
    height: usize,
    planes: &[&[u8]],
    strides: &[usize],
) -> Option<Vec<u32>> {
    let mut out = Vec::with_capacity(width * height);
    let row = |p: usize, y: usize, len: usize| -> Option<&[u8]> {
        planes
            .get(p)?
            .get(y * strides.get(p)?..y * strides[p] + len)
    };
    for y in 0..height {
        match format {
            VideoFormat::Rgba | VideoFormat::Rgbx | VideoFormat::Bgra | VideoFormat::Bgrx => {
                let r = row(0, y, 4 * width)?;
                let bgr = matches!(format, VideoFormat::Bgra | VideoFormat::Bgrx);
                out.extend(r.chunks_exact(4).map(|p| match bgr {
                    false => pixel(p[0], p[1], p[2]),
                    true => pixel(p[2], p[1], p[0]),
                }));
            }
            VideoFormat::Rgb | VideoFormat::Bgr => {
                let r = row(0, y, 3 * width)?;
                let bgr = format == VideoFormat::Bgr;
                out.extend(r.chunks_exact(3).map(|p| match bgr {
                    false => pixel(p[0], p[1], p[2]),
                    true => pixel(p[2], p[1], p[0]),
                }));
            }
            VideoFormat::I420 => {
                let cw = width.div_ceil(2);
                let (l, u, v) = (row(0, y, width)?, row(1, y / 2, cw)?, row(2, y / 2, cw)?);
                out.extend((0..width).map(|x| yuv(l[x], u[x / 2], v[x / 2])));
            }
            VideoFormat::Nv12 => {
                let (l, uv) = (row(0, y, width)?, row(1, y / 2, 2 * width.div_ceil(2))?);
                out.extend((0..width).map(|x| yuv(l[x], uv[x / 2 * 2], uv[x / 2 * 2 + 1])));
            }
            _ => return None,
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small random frame (xorshift), every pixel different.
    fn noise(n: usize, seed: u32) -> Vec<u8> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s >> 24) as u8
            })
            .collect()
    }

    #[test]
    fn packed_formats_give_the_library_s_packing() {
        let (w, h) = (7, 5);
        let rgba = noise(w * h * 4, 1);
        let want: Vec<u32> = homview::features::pyramid::pack_rgba(&rgba)
            .into_iter()
            .map(|p| p | 0xff00_0000)
            .collect();
        // With a row stride wider than the row (padding at each row's end).
        let stride = 4 * w + 4;
        let mut padded = vec![0u8; stride * h];
        for y in 0..h {
            padded[y * stride..y * stride + 4 * w]
                .copy_from_slice(&rgba[y * 4 * w..(y + 1) * 4 * w]);
        }
        let got = packed_rgba(VideoFormat::Rgba, w, h, &[&padded], &[stride]).unwrap();
        assert_eq!(got, want);
        // BGRx and RGB of the same pixels.
        let bgrx: Vec<u8> = rgba.chunks(4).flat_map(|p| [p[2], p[1], p[0], 0]).collect();
        assert_eq!(
            packed_rgba(VideoFormat::Bgrx, w, h, &[&bgrx], &[4 * w]).unwrap(),
            want
        );
        let rgb: Vec<u8> = rgba.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        assert_eq!(
            packed_rgba(VideoFormat::Rgb, w, h, &[&rgb], &[3 * w]).unwrap(),
            want
        );
        // Too short a plane is refused, not read past.
        assert!(packed_rgba(VideoFormat::Rgba, w, h, &[&rgba[..10]], &[4 * w]).is_none());
    }

    #[test]
    fn yuv_planes_agree_with_each_other_and_with_bt601() {
        let (w, h) = (6, 4);
        let y = noise(w * h, 2);
        let u = noise(w / 2 * h / 2, 3);
        let v = noise(w / 2 * h / 2, 4);
        let i420 = packed_rgba(VideoFormat::I420, w, h, &[&y, &u, &v], &[w, w / 2, w / 2]).unwrap();
        let uv: Vec<u8> = u.iter().zip(&v).flat_map(|(&a, &b)| [a, b]).collect();
        let nv12 = packed_rgba(VideoFormat::Nv12, w, h, &[&y, &uv], &[w, w]).unwrap();
        assert_eq!(i420, nv12);
        assert_eq!(i420.len(), w * h);
        // Black, white and grey are what BT.601 says.
        assert_eq!(yuv(16, 128, 128), pixel(0, 0, 0));
        assert_eq!(yuv(235, 128, 128), pixel(255, 255, 255));
        let g = yuv(126, 128, 128) & 0xff;
        assert!((127..=129).contains(&g), "{g}");
    }
}
