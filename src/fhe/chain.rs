//! Homographies between any two frames of a retained window, by the paper's composition and
//! inversion rules: H(a, a) = I, H(a, c) = H(b, c) H(a, b), H(b, a) = H(a, b)^-1.
//! Cumulative products from the window's first frame are kept (the cache), normalized so long
//! chains stay finite; they are rebased when the window slides.

use std::collections::VecDeque;

use crate::geometry::Homography;

/// H(a -> b) between any two frames of a sliding window of frames.
#[derive(Clone)]
pub struct HomographyChain {
    /// Frame index of `cum[0]`.
    first: usize,
    /// cum[i] = H(first -> first + i).
    cum: VecDeque<Homography>,
    capacity: usize,
}

impl HomographyChain {
    /// Keeps the last `capacity` frames (at least 2).
    pub fn new(capacity: usize) -> Self {
        Self {
            first: 0,
            cum: VecDeque::new(),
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
        if self.cum.len() > self.capacity {
            self.cum.pop_front();
            self.first += 1;
            // Rebase on the new first frame.
            if let Some(inv) = self.cum[0].inverse() {
                for c in self.cum.iter_mut() {
                    *c = c.after(&inv);
                }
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
        let ca = self.cum[a - self.first];
        let cb = self.cum[b - self.first];
        ca.inverse()
            .map(|inv| cb.after(&inv))
            .filter(|h| h.is_finite())
    }
}
