//! Gaussian smoothing (`shaders/smooth.wgsl`) and orientation + rotated BRIEF
//! (`shaders/brief.wgsl`): the CPU twins, the pattern table both sides use, and the GPU wrapper
//! [`GpuDescriptors`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::fast::Candidate;
use super::pyramid::{GrayImage, LevelLayout};
use crate::gpu::{workgroups_for, GpuContext, Kernel, KernelId, Profiler, StorageBuffer};

/// Orientation bins (11.25 degrees each).
pub const BINS: usize = 32;
/// Disc radius of the intensity centroid.
pub const CENTROID_RADIUS: i32 = 15;
/// Corners closer than this to the border have no descriptor (the patch must fit).
pub const MARGIN: usize = 16;

/// A 256-bit descriptor.
pub type Descriptor = [u32; 8];

/// CPU twin of `smooth.wgsl`: binomial [1 4 6 4 1]/16 horizontally, then vertically, borders
/// replicated, each pass rounded.
pub fn smooth_cpu(img: &GrayImage) -> GrayImage {
    use rayon::prelude::*;
    let (w, h) = (img.width, img.height);
    let wts = [1u32, 4, 6, 4, 1];
    let mut tmp = GrayImage::new(w, h);
    let mut out = GrayImage::new(w, h);
    if w == 0 || h == 0 {
        return out;
    }
    // Rows are independent in each pass: data-parallel, the same result. Away from the
    // borders no tap is clamped, so those pixels take the plain sum.
    tmp.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let src = &img.data[y * w..(y + 1) * w];
        for (x, v) in row.iter_mut().enumerate() {
            let mut acc = 8u32;
            if x >= 2 && x + 2 < w {
                let p = &src[x - 2..x + 3];
                acc +=
                    p[0] as u32 + 4 * p[1] as u32 + 6 * p[2] as u32 + 4 * p[3] as u32 + p[4] as u32;
            } else {
                for (k, wt) in wts.iter().enumerate() {
                    let xx = (x as i64 + k as i64 - 2).clamp(0, w as i64 - 1) as usize;
                    acc += wt * src[xx] as u32;
                }
            }
            *v = (acc >> 4) as u8;
        }
    });
    let tmp = &tmp;
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let tap = |k: i64| {
            let yy = (y as i64 + k - 2).clamp(0, h as i64 - 1) as usize;
            &tmp.data[yy * w..(yy + 1) * w]
        };
        let rows = [tap(0), tap(1), tap(2), tap(3), tap(4)];
        for (x, v) in row.iter_mut().enumerate() {
            let acc = 8u32
                + rows[0][x] as u32
                + 4 * rows[1][x] as u32
                + 6 * rows[2][x] as u32
                + 4 * rows[3][x] as u32
                + rows[4][x] as u32;
            *v = (acc >> 4) as u8;
        }
    });
    out
}

/// The table `brief.wgsl` reads: for each bin, 256 words of pre-rotated point pairs (bytes x1,
/// y1, x2, y2 as i8), then each bin's unit direction as (cos, sin) * 4096, rounded.
pub fn pattern_table() -> Vec<u32> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x62_7269_6566);
    // Gaussian points (sigma 5) inside a disc of radius 13, so rotated points stay in the patch.
    let mut point = || loop {
        let u1: f64 = rng.random_range(1e-12..1.0);
        let u2: f64 = rng.random();
        let r = 5.0 * (-2.0 * u1.ln()).sqrt();
        let (x, y) = (
            r * (std::f64::consts::TAU * u2).cos(),
            r * (std::f64::consts::TAU * u2).sin(),
        );
        if x * x + y * y <= 13.0 * 13.0 {
            return (x, y);
        }
    };
    let pairs: Vec<((f64, f64), (f64, f64))> = (0..256)
        .map(|_| loop {
            let (a, b) = (point(), point());
            if (a.0 - b.0).abs() + (a.1 - b.1).abs() >= 2.0 {
                return (a, b);
            }
        })
        .collect();
    let mut table = Vec::with_capacity(BINS * 256 + 2 * BINS);
    let byte = |v: f64| (v.round() as i8) as u8 as u32;
    for b in 0..BINS {
        let th = b as f64 * std::f64::consts::TAU / BINS as f64;
        let (s, c) = th.sin_cos();
        for &((x1, y1), (x2, y2)) in &pairs {
            let r = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
            let (a, bb) = (r(x1, y1), r(x2, y2));
            table.push(byte(a.0) | byte(a.1) << 8 | byte(bb.0) << 16 | byte(bb.1) << 24);
        }
    }
    for b in 0..BINS {
        let th = b as f64 * std::f64::consts::TAU / BINS as f64;
        table.push((th.cos() * 4096.0).round() as i32 as u32);
        table.push((th.sin() * 4096.0).round() as i32 as u32);
    }
    table
}

fn sx8(v: u32) -> i32 {
    ((v << 24) as i32) >> 24
}

/// Orientation bin of a corner from its intensity centroid (as `brief.wgsl`).
pub fn orientation_bin(img: &GrayImage, x: i32, y: i32, table: &[u32]) -> usize {
    let (mut m10, mut m01) = (0i32, 0i32);
    for dy in -CENTROID_RADIUS..=CENTROID_RADIUS {
        let mut dxm = CENTROID_RADIUS;
        while dxm * dxm + dy * dy > CENTROID_RADIUS * CENTROID_RADIUS {
            dxm -= 1;
        }
        // One slice per disc row: the same sums, without per-pixel index arithmetic.
        let start = (y + dy) as usize * img.width + (x - dxm) as usize;
        let row = &img.data[start..start + (2 * dxm + 1) as usize];
        let (mut sum, mut weighted) = (0i32, 0i32);
        for (k, &v) in row.iter().enumerate() {
            sum += v as i32;
            weighted += (k as i32 - dxm) * v as i32;
        }
        m10 += weighted;
        m01 += dy * sum;
    }
    let (mx, my) = (m10 >> 6, m01 >> 6);
    let mut best = 0;
    let mut best_dot = -i32::MAX;
    for b in 0..BINS {
        let c = table[BINS * 256 + 2 * b] as i32;
        let s = table[BINS * 256 + 2 * b + 1] as i32;
        let d = mx * c + my * s;
        if d > best_dot {
            best_dot = d;
            best = b;
        }
    }
    best
}

/// CPU twin of `brief.wgsl` for one slot: (descriptor, bin); zeros for an empty slot.
pub fn describe_cpu(
    img: &GrayImage,
    smooth: &GrayImage,
    c: &Candidate,
    table: &[u32],
) -> (Descriptor, u32) {
    if c.score == 0 {
        return ([0; 8], 0);
    }
    let (x, y) = (c.x as i32, c.y as i32);
    let bin = orientation_bin(img, x, y, table);
    let mut d = [0u32; 8];
    for (w, word) in d.iter_mut().enumerate() {
        for j in 0..32 {
            let t = table[bin * 256 + w * 32 + j];
            let a = smooth.get((x + sx8(t)) as usize, (y + sx8(t >> 8)) as usize);
            let b = smooth.get((x + sx8(t >> 16)) as usize, (y + sx8(t >> 24)) as usize);
            if a < b {
                *word |= 1 << j;
            }
        }
    }
    (d, bin as u32)
}

/// The pattern of every orientation bin as index offsets into a row-major image `width`
/// pixels wide: test `k` of bin `b` compares the pixels at the keypoint's index plus
/// `pairs[256 * b + k]`. Made once per pyramid level, so that a test is two loads instead of
/// two coordinate computations ([`describe_cpu_by_offsets`]).
pub struct PatternOffsets {
    width: usize,
    pairs: Vec<(isize, isize)>,
}

impl PatternOffsets {
    /// The offsets of `table` ([`pattern_table`]) in an image `width` pixels wide.
    pub fn new(table: &[u32], width: usize) -> Self {
        let at = |dx: i32, dy: i32| dy as isize * width as isize + dx as isize;
        let pairs = table[..BINS * 256]
            .iter()
            .map(|&t| (at(sx8(t), sx8(t >> 8)), at(sx8(t >> 16), sx8(t >> 24))))
            .collect();
        Self { width, pairs }
    }
}

/// [`describe_cpu`] with the pattern as index offsets (`offsets` made for `smooth`'s width):
/// the same pixels compared in the same order, so the same descriptor and bin.
pub fn describe_cpu_by_offsets(
    img: &GrayImage,
    smooth: &GrayImage,
    c: &Candidate,
    table: &[u32],
    offsets: &PatternOffsets,
) -> (Descriptor, u32) {
    debug_assert_eq!(offsets.width, smooth.width);
    if c.score == 0 {
        return ([0; 8], 0);
    }
    let (x, y) = (c.x as i32, c.y as i32);
    let bin = orientation_bin(img, x, y, table);
    let centre = (y as usize * smooth.width + x as usize) as isize;
    let pairs = &offsets.pairs[bin * 256..bin * 256 + 256];
    let data = &smooth.data;
    let mut d = [0u32; 8];
    for (word, tests) in d.iter_mut().zip(pairs.chunks_exact(32)) {
        for (j, &(oa, ob)) in tests.iter().enumerate() {
            if data[(centre + oa) as usize] < data[(centre + ob) as usize] {
                *word |= 1 << j;
            }
        }
    }
    (d, bin as u32)
}

/// Parameters of `shaders/smooth.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct SmoothParams {
    width: u32,
    height: u32,
    stride: u32,
    offset: u32,
}

/// Parameters of `shaders/brief.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct BriefParams {
    width: u32,
    height: u32,
    stride: u32,
    offset: u32,
    first_slot: u32,
    slots: u32,
    _pad0: u32,
    _pad1: u32,
}

/// The smoothing and BRIEF kernels (GPU twins of [`smooth_cpu`] and [`describe_cpu`]).
pub struct GpuDescriptors {
    smooth_h: Kernel,
    smooth_v: Kernel,
    brief: Kernel,
}

/// Bind groups and dispatch sizes of the descriptor kernels for one pyramid level.
pub struct DescriptorLevel {
    smooth_h: wgpu::BindGroup,
    smooth_v: wgpu::BindGroup,
    brief: (wgpu::BindGroup, [u32; 3]),
    /// One invocation per packed word of a row, for both smoothing passes.
    smooth_groups: [u32; 3],
    _params: [StorageBuffer; 2],
}

/// Where a level's descriptor kernels read and write.
pub struct DescriptorBuffers<'a> {
    /// The packed pyramid.
    pub pyramid: &'a wgpu::Buffer,
    /// Scratch for the horizontal pass, the pyramid's size.
    pub smooth_tmp: &'a wgpu::Buffer,
    /// The smoothed pyramid.
    pub smoothed: &'a wgpu::Buffer,
    /// Candidate slots written by the corner kernels.
    pub candidates: &'a wgpu::Buffer,
    /// The pattern table ([`pattern_table`]).
    pub table: &'a wgpu::Buffer,
    /// Descriptors (8 words and a bin per slot).
    pub descriptors: &'a wgpu::Buffer,
}

impl GpuDescriptors {
    /// Builds the three pipelines.
    pub fn new(ctx: &GpuContext) -> Self {
        Self {
            smooth_h: ctx.kernel(KernelId::SmoothHorizontal),
            smooth_v: ctx.kernel(KernelId::SmoothVertical),
            brief: ctx.kernel(KernelId::Brief),
        }
    }

    /// The bindings of one level `l` whose `slots` candidate slots start at `first_slot`.
    pub fn level(
        &self,
        ctx: &GpuContext,
        l: &LevelLayout,
        first_slot: usize,
        slots: usize,
        b: &DescriptorBuffers<'_>,
    ) -> DescriptorLevel {
        let (w, h, stride, offset) = (
            l.width as u32,
            l.height as u32,
            l.stride as u32,
            l.offset as u32,
        );
        let smooth_params = StorageBuffer::params_with(
            ctx,
            "smooth params",
            &SmoothParams {
                width: w,
                height: h,
                stride,
                offset,
            },
        );
        let brief_params = StorageBuffer::params_with(
            ctx,
            "brief params",
            &BriefParams {
                width: w,
                height: h,
                stride,
                offset,
                first_slot: first_slot as u32,
                slots: slots as u32,
                _pad0: 0,
                _pad1: 0,
            },
        );
        let sp = &smooth_params.buffer;
        DescriptorLevel {
            smooth_h: self
                .smooth_h
                .bind(ctx, &[(0, sp), (1, b.pyramid), (2, b.smooth_tmp)]),
            smooth_v: self
                .smooth_v
                .bind(ctx, &[(0, sp), (1, b.smooth_tmp), (2, b.smoothed)]),
            brief: (
                self.brief.bind(
                    ctx,
                    &[
                        (0, &brief_params.buffer),
                        (1, b.pyramid),
                        (2, b.smoothed),
                        (3, b.candidates),
                        (4, b.table),
                        (5, b.descriptors),
                    ],
                ),
                // One invocation per slot.
                [workgroups_for(slots), 1, 1],
            ),
            smooth_groups: [workgroups_for(l.stride), h, 1],
            _params: [smooth_params, brief_params],
        }
    }

    /// Records the level's two smoothing passes.
    pub fn encode_smooth(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &DescriptorLevel,
        profiler: Option<&Profiler>,
    ) {
        let label = "smooth+orientation+brief";
        let g = level.smooth_groups;
        self.smooth_h
            .dispatch_timed(encoder, &level.smooth_h, g, profiler, label);
        self.smooth_v
            .dispatch_timed(encoder, &level.smooth_v, g, profiler, label);
    }

    /// Records the level's orientation + BRIEF dispatch (after the corners are selected).
    pub fn encode_brief(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &DescriptorLevel,
        profiler: Option<&Profiler>,
    ) {
        let (bind, groups) = &level.brief;
        self.brief
            .dispatch_timed(encoder, bind, *groups, profiler, "smooth+orientation+brief");
    }
}

/// One slot's output of `brief.wgsl` (`DescriptorRecord`, checked through naga): the
/// descriptor and its orientation bin (zero for an empty slot).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DescriptorRecord {
    /// The 256 bits.
    pub bits: [u32; 8],
    /// Orientation bin (of `BINS`).
    pub bin: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn the_pattern_by_offsets_describes_as_by_coordinates() {
        let mut rng = ChaCha8Rng::seed_from_u64(0x853c_49e6_748f_ea9b);
        let table = pattern_table();
        for (w, h) in [(33, 33), (61, 40), (97, 58)] {
            let img = GrayImage {
                width: w,
                height: h,
                data: (0..w * h).map(|_| rng.random::<u8>()).collect(),
            };
            let smooth = smooth_cpu(&img);
            let offsets = PatternOffsets::new(&table, w);
            let mut described = 0;
            // Every position a corner may have (MARGIN from the border), and an empty slot.
            for y in MARGIN..h - MARGIN {
                for x in MARGIN..w - MARGIN {
                    let c = Candidate {
                        x: x as u16,
                        y: y as u16,
                        score: rng.random_range(1..=50),
                    };
                    let want = describe_cpu(&img, &smooth, &c, &table);
                    assert_eq!(
                        describe_cpu_by_offsets(&img, &smooth, &c, &table, &offsets),
                        want,
                        "{w}x{h} at ({x}, {y})"
                    );
                    described += usize::from(want.0 != [0; 8]);
                }
            }
            assert!(described > 0, "{w}x{h}: some descriptor has bits set");
            let empty = Candidate::default();
            assert_eq!(
                describe_cpu_by_offsets(&img, &smooth, &empty, &table, &offsets),
                describe_cpu(&img, &smooth, &empty, &table)
            );
        }
    }

    #[test]
    fn descriptor_records_mirror_the_shader() {
        crate::gpu::layout::assert_struct_mirrors_wgsl!(
            DescriptorRecord,
            "DescriptorRecord",
            include_str!("../../shaders/brief.wgsl"),
            [bits, bin]
        );
    }

    #[test]
    fn params_mirror_the_shaders() {
        assert_mirrors_wgsl!(
            SmoothParams,
            include_str!("../../shaders/smooth.wgsl"),
            [width, height, stride, offset]
        );
        assert_mirrors_wgsl!(
            BriefParams,
            include_str!("../../shaders/brief.wgsl"),
            [width, height, stride, offset, first_slot, slots, _pad0, _pad1]
        );
    }
}
