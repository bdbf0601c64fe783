//! How far a track's box is believed where no detection says where it is: hit rates by age,
//! measured in the sequence itself. Online, coasting's box (a lost track's last box moved by
//! its velocity) is checked against the detection each lost track is found again on; offline,
//! a gap's interpolation is checked against a detection left out of its track
//! (`run::fill_evidence`). Where the box misses more often than [`MIN_HIT_RATE`] allows from
//! some age on, nothing is reported from that age: a camera model or a motion that the
//! constant velocity does not fit turns those rows into false positives.

/// The longest age (frames from the last box that was seen) that is measured.
pub const MEASURED_AGES: usize = 31;

/// Ages pooled for the evidence (first, last). The first bin's measurement (at age 2) stands
/// for age 1 too, which nothing measures online (a track found again at age 1 was never lost).
const AGE_BINS: [(usize, usize); 5] = [(1, 2), (3, 4), (5, 8), (9, 16), (17, MEASURED_AGES)];

/// Boxes measured in a bin before its hit rate is believed.
pub const MIN_FOUND: u32 = 20;

/// The hit rate below which a reported box costs HOTA more than it gains: a row that hits with
/// probability p raises DetA = TP / (TP + FN + FP) where p / (1 - p) > DetA, p > 0.23 to 0.41
/// for DetA 0.3 to 0.7 (a weak detector's to a clean one's). Held out at 0.5 coasting's lost
/// rows cost occl, traffic and city 0.9-1.2 HOTA online; at 0.3 no scene moved by more than
/// 0.03 (docs/results.md).
pub const MIN_HIT_RATE: f64 = 0.3;

/// Boxes reported without a detection, counted by age and by whether they hit (IoU at least
/// 0.5 with the detection that was there). The detection stands in for the truth: a loose
/// detector's box lowers the rate a little, which errs towards reporting less.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HitRecord {
    /// Boxes measured, by age.
    found: [u32; MEASURED_AGES + 1],
    /// Of those, the ones that hit.
    hit: [u32; MEASURED_AGES + 1],
}

impl HitRecord {
    /// Counts one box at `age` (2 to [`MEASURED_AGES`]; others are not counted) that hit or
    /// not.
    pub fn add(&mut self, age: usize, hit: bool) {
        if (2..=MEASURED_AGES).contains(&age) {
            self.found[age] += 1;
            self.hit[age] += u32::from(hit);
        }
    }

    /// The longest age (at most `configured`) at which boxes are reported: the end of the last
    /// bin that hit at least [`MIN_HIT_RATE`] of the time before the first bin that, with at
    /// least [`MIN_FOUND`] boxes measured in it, hit less (0 where none did). Bins with fewer
    /// boxes say nothing by themselves and follow the next bin that says something (offline a
    /// track seen every third frame is measured at six frames and more, never at three); the
    /// bins after a failed one are not asked (a prediction only gets worse with age).
    pub fn horizon(&self, configured: usize) -> usize {
        let mut believed = 0;
        for (first, last) in AGE_BINS {
            if first > configured {
                break;
            }
            let found: u32 = self.found[first..=last].iter().sum();
            let hit: u32 = self.hit[first..=last].iter().sum();
            if found < MIN_FOUND {
                continue;
            }
            if (hit as f64) < MIN_HIT_RATE * found as f64 {
                return believed.min(configured);
            }
            believed = last;
        }
        configured
    }

    /// (measured, hit) over all ages: what a log line says.
    pub fn totals(&self) -> (u32, u32) {
        (self.found.iter().sum(), self.hit.iter().sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Without evidence the configured horizon stands; a bin that misses cuts the horizon
    /// after the last bin that hit, a bin with too few boxes follows the next, and a bin that
    /// hits often enough keeps the ages after it open until one fails.
    #[test]
    fn the_horizon_ends_after_the_last_bin_that_hits() {
        let mut r = HitRecord::default();
        assert_eq!(r.horizon(15), 15);
        // Ages 2-4 hit, ages 5-8 miss: coasting stops after age 4.
        for _ in 0..30 {
            r.add(2, true);
            r.add(3, true);
            r.add(6, false);
        }
        assert_eq!(r.horizon(15), 4);
        // A horizon configured shorter than the failing bin is kept.
        assert_eq!(r.horizon(4), 4);
        assert_eq!(r.horizon(3), 3);
        // Hits at ages 5-8 bring the bin to 40%: open again; 16 misses at 9-16 are too few ...
        for _ in 0..20 {
            r.add(7, true);
        }
        for _ in 0..16 {
            r.add(10, false);
        }
        assert_eq!(r.horizon(15), 15);
        // ... 20 are enough.
        for _ in 0..4 {
            r.add(12, false);
        }
        assert_eq!(r.horizon(15), 8);
        // A first bin that misses stops every report; ages out of range are not counted.
        let mut r = HitRecord::default();
        for _ in 0..25 {
            r.add(2, false);
            r.add(1, true);
            r.add(MEASURED_AGES + 1, true);
        }
        assert_eq!(r.horizon(15), 0);
        assert_eq!(r.totals(), (25, 0));
        // Unmeasured bins before a failed one follow it.
        let mut r = HitRecord::default();
        for _ in 0..25 {
            r.add(6, false);
        }
        assert_eq!(r.horizon(15), 0);
    }
}
