//! The birth threshold calibrated to the detector (`track.birth = "auto"`), from what became
//! of the tracks it started. A fixed `new_track_score` fitted to a detector that rarely lies
//! starts tracks on a weak detector's clutter (the weak-detector scenes: 72% of the boxes
//! false, their scores overlapping the true ones'); the same number is right for a good one.
//!
//! So the tracker watches its own births: a confirmed track that goes on to be matched
//! [`REAL_HITS`] times was worth starting; one that is lost before, for longer than it was
//! seen, was not. The share worth starting, by the score of the detection that started the
//! track (a histogram of 0.05 wide bins, made monotone in the score by pooling adjacent
//! violators), gives the lowest score at which a birth is more often worth it than not; births
//! below it stop. `new_track_score` stays the floor, so a detector whose confirmed tracks are
//! mostly real keeps today's births exactly.
//!
//! Why not the scores alone: fitted as two populations (expectation-maximisation of two
//! normals), the weak scenes' scores split at about 0.5 (true share 0.59 found, 0.28 true), so
//! the fit raised no threshold; the false boxes' scores are not one population.
//!
//! The measurement runs as births resolve, from [`MEASURE_FROM`] outcomes, and is final at
//! [`MEASURE_UNTIL`] (a crowd pays for it only at the start).

/// Score bins of the outcome histogram, over [0, 1].
const BINS: usize = 20;
/// Matches after which a confirmed track counts as real (worth its birth).
pub const REAL_HITS: u32 = 5;
/// Outcomes seen before the threshold moves. At 100, most 90-frame dev sequences (seeds 21-22,
/// weak and cityweak) never got there; at 40 the dev weak scenes gained 0.3-0.7 HOTA and 6-11
/// MOTA over no calibration, and the clean ones stayed at the floor (their births are worth it
/// 82-91% of the time, the weak ones' 41-53% at 0.60-0.75).
pub const MEASURE_FROM: u32 = 40;
/// Outcomes after which the threshold is final.
pub const MEASURE_UNTIL: u32 = 1000;
/// The highest birth threshold calibration may choose: a detector judged almost all false
/// still starts tracks from its most confident boxes.
pub const MAX_BIRTH: f32 = 0.9;

/// What became of the tracks started, by the score of the detection that started each.
#[derive(Clone, Debug, Default)]
pub struct BirthOutcomes {
    /// Outcomes per score bin.
    total: [u32; BINS],
    /// Of them, tracks that became real.
    real: [u32; BINS],
    seen: u32,
    /// The threshold last chosen (`None` before [`MEASURE_FROM`] outcomes).
    chosen: Option<f32>,
    /// The floor it was chosen for.
    floor: f32,
}

fn bin_of(score: f32) -> usize {
    ((score.clamp(0.0, 1.0) * BINS as f32) as usize).min(BINS - 1)
}

impl BirthOutcomes {
    /// Whether outcomes are still wanted.
    pub fn measuring(&self) -> bool {
        self.seen < MEASURE_UNTIL
    }

    /// One birth's outcome: the score of the detection that started the track, and whether it
    /// became real. `floor` is `new_track_score`.
    pub fn record(&mut self, born_score: f32, real: bool, floor: f32) {
        if !self.measuring() {
            return;
        }
        let k = bin_of(born_score);
        self.total[k] += 1;
        self.real[k] += u32::from(real);
        self.seen += 1;
        if self.seen >= MEASURE_FROM {
            self.floor = floor;
            self.chosen = Some(self.threshold(floor));
        }
    }

    /// Outcomes recorded so far.
    pub fn seen(&self) -> u32 {
        self.seen
    }

    /// The share of births worth it per bin, non-decreasing in the score (pool adjacent
    /// violators, weighted by the outcomes); `None` for bins with no outcome.
    pub fn worth(&self) -> [Option<f64>; BINS] {
        // Blocks of (first bin, last bin, real, total) over the bins with outcomes.
        let mut blocks: Vec<(usize, usize, f64, f64)> = Vec::new();
        for k in 0..BINS {
            if self.total[k] == 0 {
                continue;
            }
            blocks.push((k, k, self.real[k] as f64, self.total[k] as f64));
            while blocks.len() > 1 {
                let b = blocks[blocks.len() - 1];
                let a = blocks[blocks.len() - 2];
                if a.2 / a.3 <= b.2 / b.3 {
                    break;
                }
                blocks.pop();
                let last = blocks.len() - 1;
                blocks[last] = (a.0, b.1, a.2 + b.2, a.3 + b.3);
            }
        }
        let mut out = [None; BINS];
        for (lo, hi, real, total) in blocks {
            for (k, o) in out.iter_mut().enumerate() {
                if k >= lo && k <= hi && self.total[k] > 0 {
                    *o = Some(real / total);
                }
            }
        }
        out
    }

    /// The lowest score from `floor` up whose births are worth it at least half the time (the
    /// lower edge of the first such bin), at most [`MAX_BIRTH`]; `floor` when no bin at or
    /// above it says otherwise.
    fn threshold(&self, floor: f32) -> f32 {
        let worth = self.worth();
        let start = bin_of(floor);
        for (k, w) in worth.iter().enumerate().skip(start) {
            match w {
                Some(w) if *w < 0.5 => continue,
                _ => return (k as f32 / BINS as f32).max(floor).min(MAX_BIRTH),
            }
        }
        MAX_BIRTH.max(floor)
    }

    /// The birth threshold now: `floor` until [`MEASURE_FROM`] outcomes, then the chosen one.
    pub fn birth_threshold(&self, floor: f32) -> f32 {
        match self.chosen {
            Some(_) if self.floor != floor => self.threshold(floor),
            Some(t) => t,
            None => floor,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Births at scores uniform in [0.6, 1), real with probability `p(score)`.
    fn outcomes(n: usize, seed: u64, p: impl Fn(f32) -> f64) -> BirthOutcomes {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut o = BirthOutcomes::default();
        for _ in 0..n {
            let s = 0.6 + 0.4 * rng.random::<f32>();
            let real = rng.random_bool(p(s));
            o.record(s, real, 0.6);
        }
        o
    }

    #[test]
    fn births_worth_it_less_than_half_the_time_stop() {
        // Real births grow with the score and cross one half at 0.75.
        let o = outcomes(2000, 3, |s| ((s as f64 - 0.6) / 0.3).clamp(0.0, 1.0));
        let t = o.birth_threshold(0.6);
        assert!((0.7..=0.8).contains(&t), "{t}");
        // The worth is monotone where it is known.
        let w: Vec<f64> = o.worth().iter().flatten().copied().collect();
        assert!(w.windows(2).all(|p| p[0] <= p[1]), "{w:?}");
        // A higher floor is kept.
        assert_eq!(o.birth_threshold(0.85), 0.85);
    }

    #[test]
    fn a_detector_whose_tracks_are_mostly_real_keeps_the_floor() {
        let o = outcomes(2000, 4, |_| 0.9);
        assert_eq!(o.birth_threshold(0.6), 0.6);
    }

    #[test]
    fn nothing_moves_before_enough_outcomes_and_nothing_after_the_last() {
        let o = outcomes(MEASURE_FROM as usize - 1, 5, |_| 0.0);
        assert_eq!(o.birth_threshold(0.6), 0.6);
        let mut o = outcomes(MEASURE_UNTIL as usize, 6, |_| 0.0);
        assert!(!o.measuring());
        // All worthless: the cap.
        assert_eq!(o.birth_threshold(0.6), MAX_BIRTH);
        o.record(0.6, true, 0.6);
        assert_eq!(o.seen(), MEASURE_UNTIL);
    }
}
