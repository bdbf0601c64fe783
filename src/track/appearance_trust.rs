//! How alike a sequence's objects look to VCIL's descriptor, measured as it runs
//! (`track.appearance_threshold_auto`): the similarity of each confidently matched track to the
//! other detections it was paired with. Where most of those other detections score above the
//! appearance threshold (a dark or featureless picture, crowds dressed alike, a weak detector's
//! loose boxes around background), the bonus goes to the wrong pairs as often as to the right
//! one; the threshold then rises to the similarity that only [`MAX_OTHERS_ABOVE`] of them
//! reach, so the bonus again says something.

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
