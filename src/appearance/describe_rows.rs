//! [`super::describe_cpu`] a row of samples at a time: the eight samples of a descriptor row side
//! by side with AVX2 (positions, the five pixels of each, colour bins, gradients), the very same
//! f32 operations in the same order, so the descriptor is equal to the bit. The gradient sums
//! stay in sample order: each of a half's four bins is a lane, and every sample adds its value to
//! its bin's lane and +0.0 to the others (exact: the sums start at +0.0 and every value is at
//! least +0.0). Where AVX2 is missing, or a frame has more pixels than an i32 index reaches, it
//! is `describe_cpu` itself.

use super::describe_cpu;
use super::DIM;
use crate::geometry::Ltrb;

/// The descriptor of one box, equal to [`describe_cpu`]'s to the bit (see the module's comment).
pub fn describe_cpu_by_rows(
    rgba: &[u32],
    width: usize,
    height: usize,
    b: &Ltrb,
    theta: f32,
) -> [f32; DIM] {
    #[cfg(target_arch = "x86_64")]
    {
        if width > 0
            && height > 0
            && rgba.len() >= width * height
            && width
                .checked_mul(height)
                .is_some_and(|n| n <= i32::MAX as usize)
            && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: AVX2 is present (checked above); every gathered index is clamped to the
            // frame, whose pixels are in `rgba` and whose count fits an i32.
            return unsafe { avx2::describe(rgba, width, height, b, theta) };
        }
    }
    describe_cpu(rgba, width, height, b, theta)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::DIM;
    use crate::appearance::describe::{counted_and_normalized, Sampling};
    use crate::geometry::Ltrb;
    use std::arch::x86_64::*;

    /// `nearest(x, n)` of `describe.rs` for eight positions: clamped to [0, last] (NaN to 0,
    /// as `max` takes its second operand), truncated, up by one where the fraction is at least
    /// a half, at most `last`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn nearest8(x: __m256, last_f: __m256, last_i: __m256i) -> __m256i {
        let c = _mm256_min_ps(_mm256_max_ps(x, _mm256_setzero_ps()), last_f);
        let i = _mm256_cvttps_epi32(c);
        let frac = _mm256_sub_ps(c, _mm256_cvtepi32_ps(i));
        let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(frac, _mm256_set1_ps(0.5)));
        // The mask is -1 where rounding up.
        _mm256_min_epi32(_mm256_sub_epi32(i, up), last_i)
    }

    /// R + G + B of eight packed pixels.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn channel_sum8(v: __m256i) -> __m256i {
        let m = _mm256_set1_epi32(255);
        let r = _mm256_and_si256(v, m);
        let g = _mm256_and_si256(_mm256_srli_epi32::<8>(v), m);
        let b = _mm256_and_si256(_mm256_srli_epi32::<16>(v), m);
        _mm256_add_epi32(_mm256_add_epi32(r, g), b)
    }

    /// (r + g + b) / 3 in f32, as `luma` of `describe.rs` (its table holds these quotients).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn luma8(v: __m256i) -> __m256 {
        _mm256_div_ps(_mm256_cvtepi32_ps(channel_sum8(v)), _mm256_set1_ps(3.0))
    }

    /// `s / 96` for channel sums 0..=765, by a multiply and a shift (checked for every sum by
    /// the tests).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn div96(s: __m256i) -> __m256i {
        _mm256_srli_epi32::<16>(_mm256_mullo_epi32(s, _mm256_set1_epi32(683)))
    }

    /// The frame's pixels at eight positions.
    ///
    /// # Safety
    /// Every index `y * width + x` of the clamped positions must be inside `rgba`.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn gather(rgba: &[u32], width: __m256i, x: __m256i, y: __m256i) -> __m256i {
        let idx = _mm256_add_epi32(_mm256_mullo_epi32(y, width), x);
        // SAFETY: the caller's clamping keeps every index inside `rgba`.
        unsafe { _mm256_i32gather_epi32::<4>(rgba.as_ptr() as *const i32, idx) }
    }

    /// `describe_cpu` of `describe.rs`, a row of eight samples at a time.
    ///
    /// # Safety
    /// AVX2 must be present; `rgba` must hold `width * height` pixels, a count that fits an
    /// i32, with `width` and `height` at least 1.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn describe(
        rgba: &[u32],
        width: usize,
        height: usize,
        b: &Ltrb,
        theta: f32,
    ) -> [f32; DIM] {
        let Sampling {
            cx,
            cy,
            w,
            h,
            ax,
            ay,
        } = Sampling::of(b, theta);
        let mut counts = [0u32; 48];
        let mut out = [0f32; DIM];
        // 0.8 * u of each column, as the scalar code multiplies it (0.8 * u * w is
        // (0.8 * u) * w).
        let u08: [f32; 8] = std::array::from_fn(|gx| 0.8 * ((gx as f32 + 0.5) / 8.0 - 0.5));
        let du = _mm256_mul_ps(_mm256_loadu_ps(u08.as_ptr()), _mm256_set1_ps(w));
        let (row_x, row_y) = (
            _mm256_add_ps(_mm256_set1_ps(cx), _mm256_mul_ps(du, _mm256_set1_ps(ax.0))),
            _mm256_add_ps(_mm256_set1_ps(cy), _mm256_mul_ps(du, _mm256_set1_ps(ax.1))),
        );
        let (lx_f, ly_f) = (
            _mm256_set1_ps((width - 1) as f32),
            _mm256_set1_ps((height - 1) as f32),
        );
        let (lx_i, ly_i) = (
            _mm256_set1_epi32((width - 1) as i32),
            _mm256_set1_epi32((height - 1) as i32),
        );
        let width_i = _mm256_set1_epi32(width as i32);
        let (ax0, ax1) = (_mm256_set1_ps(ax.0), _mm256_set1_ps(ax.1));
        let (ay0, ay1) = (_mm256_set1_ps(ay.0), _mm256_set1_ps(ay.1));
        let pixels = |x: __m256, y: __m256| {
            let (xi, yi) = (nearest8(x, lx_f, lx_i), nearest8(y, ly_f, ly_i));
            // SAFETY: nearest8 clamps both to the frame.
            unsafe { gather(rgba, width_i, xi, yi) }
        };
        let lanes = _mm_setr_epi32(0, 1, 2, 3);
        let mut gradient = [_mm_setzero_ps(); 2];
        let m255 = _mm256_set1_epi32(255);
        let seven = _mm256_set1_epi32(7);
        for gy in 0..12 {
            let v = (gy as f32 + 0.5) / 12.0 - 0.5;
            let half = if gy < 6 { 0 } else { 1 };
            let base = half * 24;
            let dv = 0.8 * v * h;
            // (cx + du * ax.0) + dv * ay.0, as the scalar code adds them.
            let xs = _mm256_add_ps(row_x, _mm256_set1_ps(dv * ay.0));
            let ys = _mm256_add_ps(row_y, _mm256_set1_ps(dv * ay.1));
            let centre = pixels(xs, ys);
            let east = pixels(_mm256_add_ps(xs, ax0), _mm256_add_ps(ys, ax1));
            let west = pixels(_mm256_sub_ps(xs, ax0), _mm256_sub_ps(ys, ax1));
            let south = pixels(_mm256_add_ps(xs, ay0), _mm256_add_ps(ys, ay1));
            let north = pixels(_mm256_sub_ps(xs, ay0), _mm256_sub_ps(ys, ay1));

            // Colour bins, as the scalar code's integer quotients.
            let r = _mm256_and_si256(centre, m255);
            let g = _mm256_and_si256(_mm256_srli_epi32::<8>(centre), m255);
            let bl = _mm256_and_si256(_mm256_srli_epi32::<16>(centre), m255);
            let rg = _mm256_add_epi32(r, g);
            let o1 = _mm256_srli_epi32::<6>(_mm256_sub_epi32(
                _mm256_add_epi32(r, _mm256_set1_epi32(255)),
                g,
            ));
            let o2 = _mm256_srli_epi32::<7>(_mm256_sub_epi32(
                _mm256_add_epi32(rg, _mm256_set1_epi32(510)),
                _mm256_add_epi32(bl, bl),
            ));
            let o3 = div96(_mm256_add_epi32(rg, bl));
            let mut bins = [[0i32; 8]; 3];
            for (slot, o) in bins.iter_mut().zip([o1, o2, o3]) {
                // SAFETY: an 8-lane store into an array of 8 i32.
                unsafe {
                    _mm256_storeu_si256(
                        slot.as_mut_ptr() as *mut __m256i,
                        _mm256_min_epi32(o, seven),
                    )
                };
            }
            for k in 0..8 {
                counts[base + bins[0][k] as usize] += 1;
                counts[base + 8 + bins[1][k] as usize] += 1;
                counts[base + 16 + bins[2][k] as usize] += 1;
            }

            // Gradients: the bin of each sample's direction and its magnitude / 64.
            let gxv = _mm256_sub_ps(luma8(east), luma8(west));
            let gyv = _mm256_sub_ps(luma8(south), luma8(north));
            let abs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
            let (a, bb) = (_mm256_and_ps(gxv, abs), _mm256_and_ps(gyv, abs));
            let k414 = _mm256_set1_ps(0.414);
            let flat_y = _mm256_cmp_ps::<_CMP_LT_OQ>(bb, _mm256_mul_ps(k414, a));
            let flat_x = _mm256_cmp_ps::<_CMP_LT_OQ>(a, _mm256_mul_ps(k414, bb));
            let same_sign =
                _mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_mul_ps(gxv, gyv), _mm256_setzero_ps());
            // if flat_y {0} else if flat_x {2} else if same_sign {1} else {3}: the last
            // condition blended first, so the first one decides.
            let mut bin = _mm256_blendv_ps(
                _mm256_castsi256_ps(_mm256_set1_epi32(3)),
                _mm256_castsi256_ps(_mm256_set1_epi32(1)),
                same_sign,
            );
            bin = _mm256_blendv_ps(bin, _mm256_castsi256_ps(_mm256_set1_epi32(2)), flat_x);
            bin = _mm256_blendv_ps(bin, _mm256_castsi256_ps(_mm256_setzero_si256()), flat_y);
            let value = _mm256_div_ps(_mm256_add_ps(a, bb), _mm256_set1_ps(64.0));
            let (mut bin_of, mut value_of) = ([0i32; 8], [0f32; 8]);
            // SAFETY: 8-lane stores into arrays of 8.
            unsafe {
                _mm256_storeu_si256(
                    bin_of.as_mut_ptr() as *mut __m256i,
                    _mm256_castps_si256(bin),
                );
                _mm256_storeu_ps(value_of.as_mut_ptr(), value);
            }
            let acc = &mut gradient[half];
            for k in 0..8 {
                let mine = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_set1_epi32(bin_of[k]), lanes));
                *acc = _mm_add_ps(*acc, _mm_and_ps(mine, _mm_set1_ps(value_of[k])));
            }
        }
        // SAFETY: two 4-lane stores into out[48..56].
        unsafe {
            _mm_storeu_ps(out[48..52].as_mut_ptr(), gradient[0]);
            _mm_storeu_ps(out[52..56].as_mut_ptr(), gradient[1]);
        }
        counted_and_normalized(&counts, out)
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn the_quotient_by_96_is_exact_for_every_channel_sum() {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return;
            }
            for s in 0..=765i32 {
                // SAFETY: AVX2 checked above.
                let q = unsafe {
                    let mut o = [0i32; 8];
                    _mm256_storeu_si256(
                        o.as_mut_ptr() as *mut __m256i,
                        div96(_mm256_set1_epi32(s)),
                    );
                    o[0]
                };
                assert_eq!(q, s / 96, "{s}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random frames (noise, and a frame of every channel value), boxes inside, across and far
    /// outside them, tiny and large, at random rotations: every descriptor equal to the bit.
    #[test]
    fn rows_side_by_side_describe_as_one_sample_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(45);
        let mut compared = 0;
        for (w, h) in [(160usize, 96usize), (37, 23), (1, 1), (333, 7)] {
            let noise: Vec<u32> = (0..w * h).map(|_| rng.random::<u32>()).collect();
            let ramp: Vec<u32> = (0..w * h)
                .map(|i| {
                    let v = i as u32;
                    (v % 256) | ((v / 3 % 256) << 8) | ((v * 7 % 256) << 16) | 0xff00_0000
                })
                .collect();
            for frame in [&noise, &ramp] {
                for _ in 0..300 {
                    let x = rng.random_range(-40.0..w as f32 + 40.0);
                    let y = rng.random_range(-40.0..h as f32 + 40.0);
                    let b = [
                        x,
                        y,
                        x + rng.random_range(0.0..90.0),
                        y + rng.random_range(0.0..70.0),
                    ];
                    let theta = rng.random_range(-3.2..3.2);
                    for t in [0.0, theta] {
                        let want = describe_cpu(frame, w, h, &b, t);
                        let got = describe_cpu_by_rows(frame, w, h, &b, t);
                        for (i, (a, c)) in got.iter().zip(&want).enumerate() {
                            assert_eq!(a.to_bits(), c.to_bits(), "box {b:?} theta {t} value {i}");
                        }
                        compared += 1;
                    }
                }
            }
            // Boxes far away, and ones with non-finite corners (every position clamped).
            for b in [
                [-1e9, -1e9, -1e9 + 5.0, -1e9 + 5.0],
                [1e9, 1e9, 2e9, 2e9],
                [f32::NAN, 0.0, 10.0, 10.0],
                [0.0, 0.0, f32::INFINITY, 10.0],
            ] {
                let want = describe_cpu(&noise, w, h, &b, 0.4);
                let got = describe_cpu_by_rows(&noise, w, h, &b, 0.4);
                for (a, c) in got.iter().zip(&want) {
                    assert_eq!(a.to_bits(), c.to_bits(), "box {b:?}");
                }
                compared += 1;
            }
        }
        assert_eq!(compared, 4 * (2 * 300 * 2 + 4));
    }
}
