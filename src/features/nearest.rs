//! The two nearest descriptors by Hamming distance, for the CPU twin of `hamming.wgsl`: the
//! train set laid out by columns (every descriptor's first 64-bit word together, then the
//! second, ...), so that with AVX-512's 64-bit popcount eight distances take four loads, four
//! exclusive ors, four popcounts and three additions; elsewhere one descriptor at a time with
//! the processor's popcount. Every path gives the same [`Nearest`] as the plain loop
//! (`nearest_portable`): the same distances, visited in the same order.

use super::matcher::Nearest;

/// Train descriptors as four columns of 64-bit words, each padded to a multiple of eight with
/// zero words (the padding is never a candidate: only the first `len` are looked at).
pub struct TrainColumns {
    words: [Vec<u64>; 4],
    len: usize,
}

impl TrainColumns {
    /// The columns of `train` (four 64-bit words a descriptor).
    pub fn new(train: &[[u64; 4]]) -> Self {
        let padded = train.len().div_ceil(8) * 8;
        let words = std::array::from_fn(|k| {
            let mut column: Vec<u64> = train.iter().map(|t| t[k]).collect();
            column.resize(padded, 0);
            column
        });
        Self {
            words,
            len: train.len(),
        }
    }

    /// Descriptors held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Descriptor `i` as its four words.
    #[inline(always)]
    fn row(&self, i: usize) -> [u64; 4] {
        std::array::from_fn(|k| self.words[k][i])
    }

    /// The two nearest to `q` (ties: the lower index), with the fastest instructions this
    /// processor has.
    pub fn nearest(&self, q: &[u64; 4]) -> Nearest {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vpopcntdq")
            {
                // SAFETY: the processor has both extensions (checked just above).
                return unsafe { self.nearest_avx512(q) };
            }
        }
        self.nearest_in_turn(q)
    }

    /// One descriptor at a time with the processor's popcount where it has one (the x86-64
    /// baseline lacks it, and the portable count is several instructions per word): the
    /// search as it was before the columns (`cargo bench --bench matching`'s baseline).
    pub fn nearest_in_turn(&self, q: &[u64; 4]) -> Nearest {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the processor has the instruction (checked just above).
                return unsafe { self.nearest_popcnt(q) };
            }
        }
        self.nearest_portable(q)
    }

    /// One descriptor at a time, in order: the reference the other paths equal. Inlined, so
    /// that inside [`Self::nearest_popcnt`] it is compiled with the popcount instruction.
    #[inline(always)]
    fn nearest_portable(&self, q: &[u64; 4]) -> Nearest {
        let mut best = Best::new();
        for i in 0..self.len {
            let t = self.row(i);
            let d = (q[0] ^ t[0]).count_ones()
                + (q[1] ^ t[1]).count_ones()
                + (q[2] ^ t[2]).count_ones()
                + (q[3] ^ t[3]).count_ones();
            best.offer(d, i);
        }
        best.nearest()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "popcnt")]
    unsafe fn nearest_popcnt(&self, q: &[u64; 4]) -> Nearest {
        self.nearest_portable(q)
    }

    /// Eight train descriptors a step. A step whose distances are all at least the second
    /// best so far changes nothing (none is nearer than either kept one), so only the lanes
    /// below it are offered, in index order: the same state as offering all eight.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vpopcntdq")]
    unsafe fn nearest_avx512(&self, q: &[u64; 4]) -> Nearest {
        use std::arch::x86_64::*;
        let mut best = Best::new();
        let qv: [__m512i; 4] = std::array::from_fn(|k| _mm512_set1_epi64(q[k] as i64));
        let mut lanes = [0u64; 8];
        for start in (0..self.len).step_by(8) {
            let mut sum = _mm512_setzero_si512();
            for (k, column) in self.words.iter().enumerate() {
                // SAFETY: each column holds a multiple of eight words, and `start + 8` is at
                // most that length.
                let t = unsafe { _mm512_loadu_si512(column.as_ptr().add(start).cast()) };
                sum = _mm512_add_epi64(sum, _mm512_popcnt_epi64(_mm512_xor_si512(qv[k], t)));
            }
            // Only real descriptors, and only those nearer than the second best.
            let real = if self.len - start >= 8 {
                0xff
            } else {
                (1u8 << (self.len - start)) - 1
            };
            let near =
                _mm512_mask_cmplt_epu64_mask(real, sum, _mm512_set1_epi64(best.second as i64));
            if near == 0 {
                continue;
            }
            // SAFETY: `lanes` holds eight 64-bit words.
            unsafe { _mm512_storeu_si512(lanes.as_mut_ptr().cast(), sum) };
            let mut m = near;
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                best.offer(lanes[lane] as u32, start + lane);
                m &= m - 1;
            }
        }
        best.nearest()
    }
}

/// The running 2-NN: best distance and its first index, and the second-best distance (257 =
/// none yet; a distance is at most 256).
struct Best {
    best: u32,
    second: u32,
    index: u32,
}

impl Best {
    fn new() -> Self {
        Self {
            best: 257,
            second: 257,
            index: u32::MAX,
        }
    }

    /// Train descriptor `i` at distance `d`, offered in increasing `i`.
    #[inline(always)]
    fn offer(&mut self, d: u32, i: usize) {
        if d < self.best {
            self.second = self.best;
            self.best = d;
            self.index = i as u32;
        } else if d < self.second {
            self.second = d;
        }
    }

    fn nearest(&self) -> Nearest {
        Nearest {
            best: self.index,
            best_dist: self.best,
            second_dist: self.second,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random words; `bits` of the low bits free (the rest zero), so that a small `bits`
    /// makes many equal distances.
    fn descriptors(n: usize, seed: u64, bits: u32) -> Vec<[u64; 4]> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mask = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.random::<u64>() & mask))
            .collect()
    }

    /// Distances by the definition, one pair at a time.
    fn brute(q: &[u64; 4], train: &[[u64; 4]]) -> Nearest {
        let mut best = Best::new();
        for (i, t) in train.iter().enumerate() {
            best.offer((0..4).map(|k| (q[k] ^ t[k]).count_ones()).sum(), i);
        }
        best.nearest()
    }

    #[test]
    fn every_path_gives_the_nearest_the_plain_loop_gives() {
        // Sizes on and off the eight-lane steps, none and one; dense and tie-heavy words.
        for (n, bits, seed) in [
            (0, 64, 1),
            (1, 64, 2),
            (7, 64, 3),
            (8, 64, 4),
            (9, 64, 5),
            (63, 3, 6),
            (200, 64, 7),
            (333, 2, 8),
            (1000, 64, 9),
        ] {
            let train = descriptors(n, seed * 7919 + 1, bits);
            let queries = descriptors(40, seed * 104_729 + 3, bits);
            let columns = TrainColumns::new(&train);
            assert_eq!(columns.len(), n);
            for q in &queries {
                let want = brute(q, &train);
                assert_eq!(columns.nearest_portable(q), want, "portable, n = {n}");
                assert_eq!(columns.nearest(q), want, "dispatched, n = {n}");
                assert_eq!(columns.nearest_in_turn(q), want, "in turn, n = {n}");
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vpopcntdq")
                {
                    // SAFETY: checked just above.
                    assert_eq!(
                        unsafe { columns.nearest_avx512(q) },
                        want,
                        "avx512, n = {n}"
                    );
                }
            }
        }
    }
}
