//! How alike a sequence's objects look to VCIL's descriptor, measured as it runs
//! (`track.appearance_threshold_auto`): the similarity of each confidently matched track to the
//! other detections it was paired with. Where most of those other detections score above the
//! appearance threshold (a dark or featureless picture, crowds dressed alike, a weak detector's
//! loose boxes around background), the bonus goes to the wrong pairs as often as to the right
//! one; the threshold then rises to the similarity that only [`MAX_OTHERS_ABOVE`] of them
//! reach, so the bonus again says something.

use super::core::TrackerCore;
use super::frame_input::FrameInput;
use super::similarity::Sim;

/// Bins of the similarity histogram over [0, 1].
const BINS: usize = 200;

/// Similarities measured before the threshold is believed, and after which measuring stops
/// (the first seconds of a video; a crowd of 2,000 gets there in its first frame or two).
pub const SETTLED: u32 = 2000;

/// The share of the other detections that may score above the threshold.
pub const MAX_OTHERS_ABOVE: f64 = 0.5;

/// The highest threshold (the bonus is scaled by 1 - threshold).
const MAX_THRESHOLD: f32 = 0.98;

/// Similarities of matched tracks to the other detections they were paired with.
#[derive(Clone, Debug, PartialEq)]
pub struct OtherSimilarities {
    bins: [u32; BINS],
    count: u32,
}

impl Default for OtherSimilarities {
    fn default() -> Self {
        Self {
            bins: [0; BINS],
            count: 0,
        }
    }
}

impl OtherSimilarities {
    /// Whether enough similarities are in: no more are needed.
    pub fn settled(&self) -> bool {
        self.count >= SETTLED
    }

    /// Counts one similarity (clamped to [0, 1]; a value that is not a number is not counted).
    pub fn add(&mut self, sim: f32) {
        if sim.is_nan() || self.settled() {
            return;
        }
        let k = ((sim.clamp(0.0, 1.0) * BINS as f32) as usize).min(BINS - 1);
        self.bins[k] += 1;
        self.count += 1;
    }

    /// The appearance threshold to use: `configured` until [`SETTLED`] similarities are in;
    /// then, where more than [`MAX_OTHERS_ABOVE`] of them are above it, the lower edge of the
    /// bin above which no more than that share lies (at most 0.98). Never lower
    /// than `configured`.
    pub fn threshold(&self, configured: f32) -> f32 {
        if !self.settled() {
            return configured;
        }
        let allowed = (MAX_OTHERS_ABOVE * self.count as f64) as u32;
        let mut above = 0u32;
        for k in (0..BINS).rev() {
            if above + self.bins[k] > allowed {
                let edge = (k + 1) as f32 / BINS as f32;
                return edge.clamp(configured, MAX_THRESHOLD.max(configured));
            }
            above += self.bins[k];
        }
        configured
    }
}

impl TrackerCore {
    /// The appearance threshold in use: `appearance_threshold`, raised where
    /// `appearance_threshold_auto` measured the objects to look alike
    /// ([`OtherSimilarities`]).
    pub fn appearance_threshold(&self) -> f32 {
        let configured = self.cfg.appearance_threshold;
        match self.cfg.appearance_threshold_auto {
            true => self.other_sims.threshold(configured),
            false => configured,
        }
    }

    /// Counts how alike track `ti`, matched to column `col` of `sim` with confidence (0.7 or
    /// more), is to the other detections paired with it: each one's appearance similarity to
    /// the track's views. Dense and sparse paths give the same pairs (those above 0).
    pub(super) fn measure_alike(
        &mut self,
        sim: &Sim,
        ti: usize,
        col: usize,
        input: &FrameInput<'_>,
    ) {
        let tr = &self.tracks[ti];
        if tr.slots.slots.is_empty() {
            return;
        }
        let row: Vec<(usize, f32)> = match sim {
            Sim::Sparse(pairs) => pairs[ti].iter().map(|e| (e.0, e.1)).collect(),
            Sim::Dense(m, width) => (0..*width)
                .map(|j| (j, m[ti * width + j]))
                .filter(|e| e.1 > 0.0)
                .collect(),
        };
        if !row.iter().any(|e| e.0 == col && e.1 >= 0.7) {
            return;
        }
        let slot_cfg = self.cfg.slot_config();
        for &(j, v) in &row {
            if j == col || v <= 0.0 {
                continue;
            }
            let descriptor = input.descriptor(input.all[j].0).filter(|d| !d.is_empty());
            if let Some(s) = descriptor.and_then(|d| tr.slots.similarity(d, &slot_cfg)) {
                self.other_sims.add(s);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unsettled, the configured threshold; settled with most others below it, the same; with
    /// most above (all alike), the threshold rises to where half of them are above, and never
    /// beyond 0.98; values that are not numbers are not counted.
    #[test]
    fn the_threshold_rises_only_where_most_others_pass_it() {
        let mut s = OtherSimilarities::default();
        for k in 0..(SETTLED - 1) {
            s.add(0.5 + 0.2 * (k % 2) as f32);
        }
        s.add(f32::NAN);
        assert!(!s.settled());
        assert_eq!(s.threshold(0.8), 0.8);
        s.add(0.6);
        assert!(s.settled());
        assert_eq!(
            s.threshold(0.8),
            0.8,
            "half at 0.5, half at 0.7: all below 0.8"
        );
        // Alike: 0.85 and 0.95 half and half: the threshold goes to 0.855 (the bin above
        // 0.85), above which half of them lie.
        let mut s = OtherSimilarities::default();
        for k in 0..SETTLED {
            s.add(if k % 2 == 0 { 0.85 } else { 0.95 });
        }
        let t = s.threshold(0.8);
        assert!((t - 0.855).abs() < 1e-6, "{t}");
        // Nearly identical: capped.
        let mut s = OtherSimilarities::default();
        for _ in 0..SETTLED {
            s.add(0.999);
        }
        assert_eq!(s.threshold(0.8), MAX_THRESHOLD);
        assert_eq!(s.threshold(0.99), 0.99);
    }
}
