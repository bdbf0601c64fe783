//! Homographies between any two frames of a retained window, by the paper's composition and
//! inversion rules: H(a, a) = I, H(a, c) = H(b, c) H(a, b), H(b, a) = H(a, b)^-1.
//! Cumulative products from the window's first frame are kept (the cache), normalized so long
//! chains stay finite; they are rebased when the window slides.

use std::collections::VecDeque;
use std::sync::OnceLock;

use crate::geometry::Homography;

/// H(a -> b) between any two frames of a sliding window of frames.
#[derive(Clone)]
pub struct HomographyChain {
    /// Frame index of `cum[0]`.
    first: usize,
    /// cum[i] = H(first -> first + i).
    cum: VecDeque<Homography>,
    /// inv[i] = cum[i]^-1, computed when first asked for: every track last seen in the same
    /// frame asks for the same inverse, several times a frame.
    inv: VecDeque<OnceLock<Option<Homography>>>,
    capacity: usize,
}

impl HomographyChain {
    /// Keeps the last `capacity` frames (at least 2).
    pub fn new(capacity: usize) -> Self {
        Self {
            first: 0,
            cum: VecDeque::new(),
            inv: VecDeque::new(),
            capacity: capacity.max(2),
        }
    }

    /// Frame index of the newest frame, if any.
    pub fn last(&self) -> Option<usize> {
        (!self.cum.is_empty()).then(|| self.first + self.cum.len() - 1)
    }

    /// Appends frame `index` (the next one) with H(index-1 -> index); the first frame pushed
    /// starts the chain and its `to_prev` is ignored.
    pub fn push(&mut self, index: usize, to_prev: &Homography) {
        match self.last() {
            None => {
                self.first = index;
                self.cum.push_back(Homography::identity());
            }
            Some(l) => {
                assert_eq!(index, l + 1, "frames are pushed in order");
                let prev = *self.cum.back().expect("non-empty");
                self.cum.push_back(to_prev.after(&prev));
            }
        }
        self.inv.push_back(OnceLock::new());
        if self.cum.len() > self.capacity {
            self.cum.pop_front();
            self.inv.pop_front();
            self.first += 1;
            // Rebase on the new first frame (every product changes, so every inverse too).
            if let Some(inv) = self.cum[0].inverse() {
                for c in self.cum.iter_mut() {
                    *c = c.after(&inv);
                }
                self.inv.iter_mut().for_each(|i| *i = OnceLock::new());
            }
        }
    }

    /// H(a -> b): maps pixels of frame `a` to frame `b`; `None` outside the window.
    pub fn between(&self, a: usize, b: usize) -> Option<Homography> {
        let range = self.first..self.first + self.cum.len();
        if !range.contains(&a) || !range.contains(&b) {
            return None;
        }
        if a == b {
            return Some(Homography::identity());
        }
        let ca = &self.cum[a - self.first];
        let cb = self.cum[b - self.first];
        self.inv[a - self.first]
            .get_or_init(|| ca.inverse())
            .map(|inv| cb.after(&inv))
            .filter(|h| h.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn cached_inverses_give_the_answers_computed_afresh_across_rebases() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut chain = HomographyChain::new(6);
        let mut asked = 0;
        for i in 0..25 {
            let m = Matrix3::new(
                1.0 + 0.1 * rnd(),
                0.1 * rnd(),
                40.0 * rnd(),
                0.1 * rnd(),
                1.0 + 0.1 * rnd(),
                40.0 * rnd(),
                1e-4 * rnd(),
                1e-4 * rnd(),
                1.0,
            );
            chain.push(i, &Homography(m));
            // Each pair twice: the first fills the cache, the second reads it.
            for _ in 0..2 {
                for a in chain.first..=i {
                    for b in chain.first..=i {
                        let (ca, cb) = (chain.cum[a - chain.first], chain.cum[b - chain.first]);
                        let afresh = if a == b {
                            Some(Homography::identity())
                        } else {
                            ca.inverse().map(|v| cb.after(&v)).filter(|h| h.is_finite())
                        };
                        let cached = chain.between(a, b);
                        assert_eq!(
                            cached.map(|h| h.0.map(f64::to_bits)),
                            afresh.map(|h| h.0.map(f64::to_bits)),
                            "H({a} -> {b}) after frame {i}"
                        );
                        asked += 1;
                    }
                }
            }
        }
        assert!(asked > 25 * 2 * 25, "the window filled and slid");
    }
}
