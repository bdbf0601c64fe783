//! A decoded frame's pixels, held in the layout the tracker reads so that handing a frame over
//! copies nothing.

/// A frame's RGBA8 pixels (R, G, B, A per pixel, row-major), stored one `u32` a pixel in the
/// packed layout the kernels read ([`crate::features::pyramid::pack_rgba`]: R in the low byte):
/// [`Self::into_packed`] gives them to the tracker without a copy (on a little-endian machine),
/// where a byte buffer had to be copied into that layout on the thread that feeds the tracker.
/// Read as bytes through `Deref` (`&pixels[..]`, `pixels.len()`, indexing).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RgbaPixels(Vec<u32>);

impl RgbaPixels {
    /// `pixels` pixels with every byte 0, to be filled through [`Self::bytes_mut`] (a reader's
    /// buffer; zeroed pages come from the allocator untouched).
    pub fn zeroed(pixels: usize) -> Self {
        Self(vec![0; pixels])
    }

    /// From RGBA8 bytes, 4 a pixel (a partial pixel at the end is dropped, as
    /// [`crate::features::pyramid::pack_rgba`] drops it).
    pub fn from_rgba(bytes: &[u8]) -> Self {
        Self(
            bytes
                .chunks_exact(4)
                .map(|c| u32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        )
    }

    /// From RGB8 bytes, 3 a pixel, opaque (alpha 255).
    pub fn from_rgb(bytes: &[u8]) -> Self {
        Self(
            bytes
                .chunks_exact(3)
                .map(|c| u32::from_ne_bytes([c[0], c[1], c[2], 255]))
                .collect(),
        )
    }

    /// The bytes, writable (R, G, B, A per pixel).
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        bytemuck::cast_slice_mut(&mut self.0)
    }

    /// The packed layout the tracker reads (what [`crate::features::pyramid::pack_rgba`] makes
    /// of the bytes): the same memory on a little-endian machine.
    pub fn into_packed(self) -> Vec<u32> {
        if cfg!(target_endian = "little") {
            self.0
        } else {
            // Memory order R, G, B, A is the big-endian word; the packed word is little-endian.
            self.0.into_iter().map(u32::swap_bytes).collect()
        }
    }

    /// The bytes as a buffer of their own (a copy).
    pub fn into_bytes(self) -> Vec<u8> {
        bytemuck::cast_slice(&self.0).to_vec()
    }
}

impl std::ops::Deref for RgbaPixels {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        bytemuck::cast_slice(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::pyramid::pack_rgba;

    /// Bytes that are not all alike (a pixel's channels differ, pixels differ).
    fn bytes(n: usize) -> Vec<u8> {
        (0..n).map(|i| (i * 37 + 11) as u8).collect()
    }

    #[test]
    fn the_bytes_read_back_as_given_and_pack_as_pack_rgba_packs_them() {
        let b = bytes(4 * 101 + 3);
        let p = RgbaPixels::from_rgba(&b);
        assert_eq!(&p[..], &b[..4 * 101]);
        assert_eq!(p.len(), 4 * 101);
        assert_eq!(p.clone().into_bytes(), b[..4 * 101].to_vec());
        assert_eq!(p.into_packed(), pack_rgba(&b));
    }

    #[test]
    fn rgb_becomes_opaque_rgba() {
        let rgb = bytes(3 * 57);
        let p = RgbaPixels::from_rgb(&rgb);
        let mut rgba = Vec::new();
        for c in rgb.chunks_exact(3) {
            rgba.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
        assert_eq!(&p[..], &rgba[..]);
        assert_eq!(p.into_packed(), pack_rgba(&rgba));
    }

    #[test]
    fn a_buffer_filled_through_its_bytes_packs_as_those_bytes() {
        let b = bytes(4 * 64);
        let mut p = RgbaPixels::zeroed(64);
        assert!(p.iter().all(|&x| x == 0));
        p.bytes_mut().copy_from_slice(&b);
        assert_eq!(&p[..], &b[..]);
        assert_eq!(p.into_packed(), pack_rgba(&b));
    }
}
