//! RGB(A) to gray and a 2x-downsampled pyramid (`shaders/gray.wgsl`, `shaders/downsample.wgsl`).
//!
//! On the GPU all levels live in one buffer of packed bytes (4 pixels per `u32`, rows padded to
//! whole words) so later kernels read words, not bytes. The CPU twins compute the same integers.

use crate::gpu::{
    workgroups_for, GpuContext, GpuError, Kernel, KernelId, ReadbackBuffer, StorageBuffer,
};

/// An 8-bit single-channel image, row-major, no padding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrayImage {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Pixels, row-major.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![0; width * height],
        }
    }

    #[inline]
    /// The pixel at (x, y).
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.width + x]
    }
}

/// The levels of a pyramid, level 0 at full resolution.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pyramid {
    /// Level 0 (full resolution) first, each half the size of the one before.
    pub levels: Vec<GrayImage>,
}

/// Sizes and word offsets of every level in the packed GPU buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PyramidLayout {
    /// Width of level 0.
    pub width: usize,
    /// Height of level 0.
    pub height: usize,
    /// (width, height, stride in words, offset in words) per level.
    pub levels: Vec<LevelLayout>,
    /// Words of the whole packed buffer.
    pub total_words: usize,
}

/// Where one level lives in the packed pyramid buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelLayout {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Words per row (4 pixels per word).
    pub stride: usize,
    /// Word offset of the level's first row.
    pub offset: usize,
}

/// Smallest side a level may have; coarser levels carry no usable corners.
pub const MIN_LEVEL_SIDE: usize = 8;

impl PyramidLayout {
    /// Up to `levels` levels, stopping before one whose smaller side would be under
    /// [`MIN_LEVEL_SIDE`]. Level 0 always exists.
    pub fn new(width: usize, height: usize, levels: usize) -> Self {
        let mut out = Vec::new();
        let (mut w, mut h, mut offset) = (width, height, 0usize);
        for l in 0..levels.max(1) {
            if l > 0 && (w < MIN_LEVEL_SIDE || h < MIN_LEVEL_SIDE) {
                break;
            }
            let stride = w.div_ceil(4);
            out.push(LevelLayout {
                width: w,
                height: h,
                stride,
                offset,
            });
            offset += stride * h;
            w /= 2;
            h /= 2;
        }
        Self {
            width,
            height,
            levels: out,
            total_words: offset,
        }
    }
}

/// Luma of one RGBA pixel packed little-endian (R in the low byte), as in `gray.wgsl`.
#[inline]
pub fn luma(rgba: u32) -> u8 {
    let r = rgba & 255;
    let g = (rgba >> 8) & 255;
    let b = (rgba >> 16) & 255;
    ((77 * r + 150 * g + 29 * b + 128) >> 8) as u8
}

/// [`luma`] in 16-bit arithmetic, which vectorises on every x86-64 (a 32-bit multiply needs
/// SSE4.1): 77 + 150 + 29 = 256, so the largest sum, 256 * 255 + 128, fits in 16 bits and the
/// result is the same integer.
#[inline(always)]
fn luma_u16(rgba: u32) -> u8 {
    let r = (rgba & 255) as u16;
    let g = ((rgba >> 8) & 255) as u16;
    let b = ((rgba >> 16) & 255) as u16;
    ((77 * r + 150 * g + 29 * b + 128) >> 8) as u8
}

/// CPU twin of `gray.wgsl`.
pub fn gray_cpu(rgba: &[u32], width: usize, height: usize) -> GrayImage {
    use rayon::prelude::*;
    assert_eq!(rgba.len(), width * height, "rgba buffer size");
    let mut out = GrayImage::new(width, height);
    // Pixels are independent: blocks of rows in parallel, each a plain loop over slices that
    // the compiler vectorises (a per-pixel parallel iterator cost 4x as much here).
    const BLOCK: usize = 1 << 15;
    out.data
        .par_chunks_mut(BLOCK)
        .zip(rgba.par_chunks(BLOCK))
        .for_each(|(dst, src)| {
            for (d, &v) in dst.iter_mut().zip(src) {
                *d = luma_u16(v);
            }
        });
    out
}

/// Luma of the pixels of `rgba` (`width` pixels a row) inside the rectangle `x0..x1` x
/// `y0..y1`, written into `out` (the same size as the frame): the pixels [`gray_cpu`] gives
/// there, the rest of `out` untouched.
pub fn gray_rect_cpu(
    rgba: &[u32],
    width: usize,
    (x0, x1): (usize, usize),
    (y0, y1): (usize, usize),
    out: &mut GrayImage,
) {
    for y in y0..y1 {
        let row = y * width;
        for (d, &v) in out.data[row + x0..row + x1]
            .iter_mut()
            .zip(&rgba[row + x0..row + x1])
        {
            *d = luma(v);
        }
    }
}

/// CPU twin of `downsample.wgsl`: floor(w/2) x floor(h/2), rounded 2x2 means.
pub fn downsample_cpu(src: &GrayImage) -> GrayImage {
    use rayon::prelude::*;
    let (w, h) = (src.width / 2, src.height / 2);
    let mut out = GrayImage::new(w, h);
    if w == 0 {
        return out;
    }
    // Rows are independent: data-parallel, the same result. Each output row reads two whole
    // source rows as slices, so the loop has no bounds checks and vectorises.
    let sw = src.width;
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let top = &src.data[2 * y * sw..][..2 * w];
        let bottom = &src.data[(2 * y + 1) * sw..][..2 * w];
        for ((v, t), b) in row
            .iter_mut()
            .zip(top.chunks_exact(2))
            .zip(bottom.chunks_exact(2))
        {
            let s = t[0] as u32 + t[1] as u32 + b[0] as u32 + b[1] as u32;
            *v = ((s + 2) >> 2) as u8;
        }
    });
    out
}

/// CPU twin of the whole GPU pyramid.
pub fn pyramid_cpu(rgba: &[u32], width: usize, height: usize, levels: usize) -> Pyramid {
    let layout = PyramidLayout::new(width, height, levels);
    let mut out = vec![gray_cpu(rgba, width, height)];
    for _ in 1..layout.levels.len() {
        let next = downsample_cpu(out.last().expect("level 0"));
        out.push(next);
    }
    Pyramid { levels: out }
}

/// Packs RGBA8 bytes (4 per pixel) into the `u32` layout the kernels read.
pub fn pack_rgba(bytes: &[u8]) -> Vec<u32> {
    let whole = bytes.len() / 4 * 4;
    if cfg!(target_endian = "little") {
        // R in the low byte is the bytes' own order here: one copy.
        let mut out = vec![0u32; whole / 4];
        bytemuck::cast_slice_mut::<u32, u8>(&mut out).copy_from_slice(&bytes[..whole]);
        return out;
    }
    bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// The GPU pyramid for one frame size; buffers and bind groups are made once and reused.
pub struct GpuPyramid {
    /// Where each level lives in the buffer.
    pub layout: PyramidLayout,
    gray: Kernel,
    down: Kernel,
    rgba: StorageBuffer,
    /// All levels, packed (see [`PyramidLayout`]). Later kernels bind this buffer directly.
    pub buffer: StorageBuffer,
    gray_bind: wgpu::BindGroup,
    down_binds: Vec<wgpu::BindGroup>,
    // Kept alive: the bind groups refer to them.
    _params: Vec<StorageBuffer>,
    readback: ReadbackBuffer,
}

/// Parameters of `shaders/gray.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct GrayParams {
    width: u32,
    height: u32,
    /// Words per output row.
    stride: u32,
    /// Word offset of level 0 in the pyramid buffer.
    offset: u32,
}

/// Parameters of `shaders/downsample.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct DownsampleParams {
    src_width: u32,
    src_height: u32,
    src_stride: u32,
    src_offset: u32,
    dst_width: u32,
    dst_height: u32,
    dst_stride: u32,
    dst_offset: u32,
}

/// Output rows per invocation of the gray kernel.
const GRAY_ROWS_PER_INVOCATION: usize = 4;

impl GpuPyramid {
    /// Buffers and bind groups for `levels` levels of `width` x `height` frames.
    pub fn new(ctx: &GpuContext, width: usize, height: usize, levels: usize) -> Self {
        let layout = PyramidLayout::new(width, height, levels);
        let gray = ctx.kernel(KernelId::Gray);
        let down = ctx.kernel(KernelId::Downsample);
        let rgba = StorageBuffer::new(ctx, "rgba", width * height);
        let buffer = StorageBuffer::new(ctx, "pyramid", layout.total_words);
        let l0 = layout.levels[0];
        let p0 = StorageBuffer::params_with(
            ctx,
            "gray params",
            &GrayParams {
                width: l0.width as u32,
                height: l0.height as u32,
                stride: l0.stride as u32,
                offset: l0.offset as u32,
            },
        );
        let gray_bind = gray.bind(
            ctx,
            &[(0, &p0.buffer), (1, &rgba.buffer), (2, &buffer.buffer)],
        );
        let mut params = vec![p0];
        let mut down_binds = Vec::new();
        for pair in layout.levels.windows(2) {
            let (s, d) = (pair[0], pair[1]);
            let p = StorageBuffer::params_with(
                ctx,
                "downsample params",
                &DownsampleParams {
                    src_width: s.width as u32,
                    src_height: s.height as u32,
                    src_stride: s.stride as u32,
                    src_offset: s.offset as u32,
                    dst_width: d.width as u32,
                    dst_height: d.height as u32,
                    dst_stride: d.stride as u32,
                    dst_offset: d.offset as u32,
                },
            );
            down_binds.push(down.bind(ctx, &[(0, &p.buffer), (1, &buffer.buffer)]));
            params.push(p);
        }
        let readback =
            ReadbackBuffer::new(ctx, "pyramid readback", (layout.total_words * 4) as u64);
        Self {
            layout,
            gray,
            down,
            rgba,
            buffer,
            gray_bind,
            down_binds,
            _params: params,
            readback,
        }
    }

    /// Uploads one frame (packed RGBA, see [`pack_rgba`]) and records the pyramid's dispatches.
    pub fn encode(&self, ctx: &GpuContext, encoder: &mut wgpu::CommandEncoder, rgba: &[u32]) {
        self.encode_timed(ctx, encoder, rgba, None)
    }

    /// As [`Self::encode`], timing the passes under "pyramid" when a profiler is given.
    pub fn encode_timed(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        rgba: &[u32],
        profiler: Option<&crate::gpu::Profiler>,
    ) {
        assert_eq!(
            rgba.len(),
            self.layout.width * self.layout.height,
            "frame size"
        );
        self.rgba.write(ctx, rgba);
        let l0 = self.layout.levels[0];
        self.gray.dispatch_timed(
            encoder,
            &self.gray_bind,
            [
                workgroups_for(l0.stride),
                l0.height.div_ceil(GRAY_ROWS_PER_INVOCATION) as u32,
                1,
            ],
            profiler,
            "pyramid",
        );
        for (bind, d) in self.down_binds.iter().zip(&self.layout.levels[1..]) {
            self.down.dispatch_timed(
                encoder,
                bind,
                [workgroups_for(d.stride), d.height as u32, 1],
                profiler,
                "pyramid",
            );
        }
    }

    /// Builds the pyramid of one frame and reads every level back (tests, tools).
    pub fn run(&self, ctx: &GpuContext, rgba: &[u32]) -> Result<Pyramid, GpuError> {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("pyramid"),
            });
        self.encode(ctx, &mut encoder, rgba);
        self.readback.copy_from(
            &mut encoder,
            &self.buffer.buffer,
            (self.layout.total_words * 4) as u64,
        );
        let mut words = vec![0u32; self.layout.total_words];
        self.readback.submit_and_read(ctx, encoder, &mut words)?;
        Ok(self.unpack(&words))
    }

    /// The packed words of the pyramid buffer, unpacked into images.
    pub fn unpack(&self, words: &[u32]) -> Pyramid {
        let levels = self
            .layout
            .levels
            .iter()
            .map(|l| {
                let mut img = GrayImage::new(l.width, l.height);
                for y in 0..l.height {
                    for x in 0..l.width {
                        let w = words[l.offset + y * l.stride + x / 4];
                        img.data[y * l.width + x] = (w >> (8 * (x % 4))) as u8;
                    }
                }
                img
            })
            .collect();
        Pyramid { levels }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn sixteen_bit_luma_is_the_shader_formula_for_every_colour() {
        use super::{luma, luma_u16};
        for rgb in 0..1u32 << 24 {
            let v = rgb | 0xff00_0000;
            assert_eq!(luma_u16(v), luma(v), "{v:08x}");
        }
    }

    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn params_mirror_the_shaders() {
        assert_mirrors_wgsl!(
            GrayParams,
            include_str!("../../shaders/gray.wgsl"),
            [width, height, stride, offset]
        );
        assert_mirrors_wgsl!(
            DownsampleParams,
            include_str!("../../shaders/downsample.wgsl"),
            [
                src_width, src_height, src_stride, src_offset, dst_width, dst_height, dst_stride,
                dst_offset
            ]
        );
    }
}
