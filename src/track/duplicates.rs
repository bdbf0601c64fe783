//! Duplicate detections of one object: weak detectors report a part beside the whole (a
//! person's upper body, a car's cab), or a loose box around a tighter one. Two such boxes of one
//! class, the smaller mostly inside the larger, are one object: the lower-scored one is left
//! out of association and track birth (`track.duplicates`, `track.duplicate_overlap`).
//!
//! Whether the detector makes duplicates is measured, not assumed ([`DuplicateRate`]): good
//! detectors nest one box in another for 0-1.3% of their boxes (every scene of the held-out
//! sets), weak ones for 13-20% (the weak-detector scenes), and where objects truly stand one
//! inside another's box (a person by a car is another class) suppression would only lose them.

use crate::geometry::Ltrb;

/// Boxes `indices` of `boxes` taken by score, highest first (ties by index), each placed in the
/// square cells it touches, about two median boxes wide: a box is compared only with the boxes
/// placed before it in its cells, so a frame of thousands costs little more than its boxes.
struct ByScore<'a> {
    boxes: &'a [Ltrb],
    order: Vec<usize>,
    cell: f32,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl<'a> ByScore<'a> {
    /// `indices` (at least one) of `boxes` in score order, no box placed yet.
    fn new(boxes: &'a [Ltrb], scores: &[f32], mut indices: Vec<usize>) -> Self {
        let mut sizes: Vec<f32> = indices
            .iter()
            .map(|&i| (boxes[i][2] - boxes[i][0]).max(boxes[i][3] - boxes[i][1]))
            .collect();
        let mid = sizes.len() / 2;
        let (_, median, _) = sizes.select_nth_unstable_by(mid, f32::total_cmp);
        let cell = (2.0 * *median).max(1.0);
        indices.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
        Self {
            boxes,
            order: indices,
            cell,
            cells: Default::default(),
        }
    }

    /// The cells box `i` touches: (first x, last x, first y, last y).
    fn span(&self, i: usize) -> (i64, i64, i64, i64) {
        let b = &self.boxes[i];
        let cell_of = |v: f32| (v / self.cell).floor() as i64;
        (cell_of(b[0]), cell_of(b[2]), cell_of(b[1]), cell_of(b[3]))
    }

    /// Whether a box placed in a cell box `i` touches satisfies `near` (cells in x-major order).
    fn any_placed(&self, i: usize, mut near: impl FnMut(usize) -> bool) -> bool {
        let (x0, x1, y0, y1) = self.span(i);
        (x0..=x1).any(|cx| {
            (y0..=y1).any(|cy| {
                self.cells
                    .get(&(cx, cy))
                    .into_iter()
                    .flatten()
                    .any(|&k| near(k))
            })
        })
    }

    /// Places box `i` in the cells it touches.
    fn place(&mut self, i: usize) {
        let (x0, x1, y0, y1) = self.span(i);
        for cx in x0..=x1 {
            for cy in y0..=y1 {
                self.cells.entry((cx, cy)).or_default().push(i);
            }
        }
    }
}

/// Which of `boxes` (with their `scores` and `classes`) to keep: a box is dropped when a kept,
/// higher-scored box of its class covers at least `overlap` of the smaller of the two boxes
/// (intersection over the smaller area). Boxes are taken by score, highest first (ties by
/// index), and compared only with kept boxes near them (a grid of cells about two boxes wide),
/// so a frame of thousands costs little more than its boxes.
pub fn keep_distinct(boxes: &[Ltrb], scores: &[f32], classes: &[i32], overlap: f32) -> Vec<bool> {
    let n = boxes.len();
    let mut keep = vec![true; n];
    if n < 2 || overlap <= 0.0 {
        return keep;
    }
    let mut grid = ByScore::new(boxes, scores, (0..n).collect());
    for i in std::mem::take(&mut grid.order) {
        let b = &boxes[i];
        if grid.any_placed(i, |k| {
            classes[k] == classes[i] && covers(&boxes[k], b, overlap)
        }) {
            keep[i] = false;
            continue;
        }
        grid.place(i);
    }
    keep
}

/// Share of duplicate boxes above which a detector is judged to make them (between the 1.3%
/// of the cleanest held-out scenes' worst sequence and the 13% of the weak detector's best).
pub const DUPLICATE_SHARE: f64 = 0.05;
/// Boxes seen before the share is trusted.
pub const MEASURE_FROM: u64 = 500;
/// Boxes after which the judgement is final (measuring stops: a crowd pays for it only at the
/// start).
pub const MEASURE_UNTIL: u64 = 3000;

/// The running measurement of how often a detector nests one box in another of its class:
/// boxes seen and boxes that [`keep_distinct`] would drop, frame by frame, until
/// [`MEASURE_UNTIL`] boxes.
#[derive(Clone, Debug, Default)]
pub struct DuplicateRate {
    seen: u64,
    duplicates: u64,
    /// Distinct boxes with a shifted neighbour ([`shifted_neighbours`]).
    neighbours: u64,
}

impl DuplicateRate {
    /// Whether the measurement still wants frames.
    pub fn measuring(&self) -> bool {
        self.seen < MEASURE_UNTIL
    }

    /// Counts one frame's boxes (and how many of them `keep` drops).
    pub fn observe(&mut self, keep: &[bool]) {
        self.seen += keep.len() as u64;
        self.duplicates += keep.iter().filter(|&&k| !k).count() as u64;
    }

    /// Counts one frame's distinct boxes with a shifted neighbour (after [`Self::observe`]).
    pub fn observe_neighbours(&mut self, neighbours: u64) {
        self.neighbours += neighbours;
    }

    /// The share of the distinct boxes (those [`keep_distinct`] keeps) with a shifted neighbour
    /// so far (0 before any).
    pub fn neighbour_share(&self) -> f64 {
        let distinct = self.seen - self.duplicates;
        if distinct == 0 {
            0.0
        } else {
            self.neighbours as f64 / distinct as f64
        }
    }

    /// Whether the detector makes shifted copies beside its objects: `false` until
    /// [`MEASURE_FROM`] boxes were seen, then whether the share of distinct boxes with a
    /// shifted neighbour is above [`NEIGHBOUR_SHARE`].
    pub fn makes_shifted_copies(&self) -> bool {
        self.seen >= MEASURE_FROM && self.neighbour_share() > NEIGHBOUR_SHARE
    }

    /// The share of duplicates so far (0 before any box).
    pub fn share(&self) -> f64 {
        if self.seen == 0 {
            0.0
        } else {
            self.duplicates as f64 / self.seen as f64
        }
    }

    /// Whether the detector makes duplicates: `false` until [`MEASURE_FROM`] boxes were seen,
    /// then whether their share is above [`DUPLICATE_SHARE`].
    pub fn makes_duplicates(&self) -> bool {
        self.seen >= MEASURE_FROM && self.share() > DUPLICATE_SHARE
    }
}

/// How many of the boxes `keep` keeps have a higher-scored kept box of their class beside them:
/// overlapping at IoU [`NEIGHBOUR_IOU`] (not nested: [`keep_distinct`] left those out). A weak
/// detector's shifted copies (a tile seam's or a sliding window's neighbour kept beside the
/// object) are such pairs; distinct objects seldom overlap so much.
pub fn shifted_neighbours(boxes: &[Ltrb], scores: &[f32], classes: &[i32], keep: &[bool]) -> u64 {
    let kept: Vec<usize> = (0..boxes.len()).filter(|&i| keep[i]).collect();
    if kept.len() < 2 {
        return 0;
    }
    let mut grid = ByScore::new(boxes, scores, kept);
    let mut count = 0;
    for i in std::mem::take(&mut grid.order) {
        let b = &boxes[i];
        let beside = grid.any_placed(i, |k| {
            classes[k] == classes[i] && NEIGHBOUR_IOU.contains(&crate::hmf::iou(&boxes[k], b))
        });
        count += u64::from(beside);
        grid.place(i);
    }
    count
}

/// The overlap of a shifted copy with its object (a quarter to a half of the box aside).
pub const NEIGHBOUR_IOU: std::ops::Range<f32> = 0.3..0.6;
/// Share of distinct boxes with a shifted neighbour above which a detector is judged to make
/// shifted copies: between the highest of the dev weak scenes without them (0.084, cityweakr,
/// over the first 3000 boxes) and the lowest with them (0.133, weakps).
pub const NEIGHBOUR_SHARE: f64 = 0.10;

/// Whether the intersection of `a` and `b` is at least `overlap` of the smaller box's area.
fn covers(a: &Ltrb, b: &Ltrb, overlap: f32) -> bool {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let area = |r: &Ltrb| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let smaller = area(a).min(area(b));
    smaller > 0.0 && iw * ih >= overlap * smaller
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 400 random boxes of two classes with random scores (from `seed`), and the generator
    /// for more draws.
    #[allow(clippy::type_complexity)]
    fn random_frame(seed: u64) -> (Vec<Ltrb>, Vec<f32>, Vec<i32>, impl FnMut() -> f32) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut next = move || rng.random::<f32>();
        let n = 400;
        let boxes: Vec<Ltrb> = (0..n)
            .map(|_| {
                let (x, y) = (next() * 300.0, next() * 200.0);
                let (w, h) = (4.0 + next() * 30.0, 4.0 + next() * 30.0);
                [x, y, x + w, y + h]
            })
            .collect();
        let scores: Vec<f32> = (0..n).map(|_| next()).collect();
        let classes: Vec<i32> = (0..n).map(|_| (next() * 2.0) as i32).collect();
        (boxes, scores, classes, next)
    }

    #[test]
    fn a_part_and_a_loose_box_around_an_object_are_one_and_neighbours_stay() {
        let whole = [100.0, 100.0, 110.0, 120.0];
        let part = [100.5, 100.0, 109.5, 110.0]; // the upper half
        let around = [96.0, 95.0, 114.0, 125.0]; // the whole and its surroundings
        let neighbour = [111.0, 100.0, 121.0, 120.0]; // touching, another object
        let other_class = [101.0, 101.0, 109.0, 119.0]; // inside, but a different class
        let boxes = [part, whole, around, neighbour, other_class];
        let scores = [0.5, 0.9, 0.6, 0.7, 0.4];
        let classes = [1, 1, 1, 1, 4];
        let keep = keep_distinct(&boxes, &scores, &classes, 0.8);
        assert_eq!(keep, vec![false, true, false, true, true]);
        // Off, or a bar nothing reaches: all kept.
        assert!(keep_distinct(&boxes, &scores, &classes, 0.0)
            .iter()
            .all(|&k| k));
        assert!(keep_distinct(&boxes, &scores, &classes, 1.01)
            .iter()
            .all(|&k| k));
    }

    #[test]
    fn the_rate_decides_after_enough_boxes_and_stops_measuring() {
        let mut r = DuplicateRate::default();
        // 400 boxes, a fifth duplicates: not enough to judge yet.
        let frame: Vec<bool> = (0..40).map(|k| k % 5 != 0).collect();
        for _ in 0..10 {
            r.observe(&frame);
        }
        assert!((r.share() - 0.2).abs() < 1e-12);
        assert!(!r.makes_duplicates() && r.measuring());
        for _ in 0..3 {
            r.observe(&frame);
        }
        assert!(r.makes_duplicates());
        // A clean detector: 1% duplicates never turns it on, and measuring ends.
        let mut clean = DuplicateRate::default();
        let frame: Vec<bool> = (0..100).map(|k| k != 0).collect();
        for _ in 0..30 {
            clean.observe(&frame);
        }
        assert!(!clean.makes_duplicates() && !clean.measuring());
    }

    #[test]
    fn the_grid_finds_what_every_pair_finds() {
        // Random boxes: the grid's answer equals comparing every pair in score order.
        let (boxes, scores, classes, _) = random_frame(0x2545_f491);
        let n = boxes.len();
        let got = keep_distinct(&boxes, &scores, &classes, 0.7);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
        let mut want = vec![true; n];
        let mut kept: Vec<usize> = Vec::new();
        for &i in &order {
            let dup = kept
                .iter()
                .any(|&k| classes[k] == classes[i] && covers(&boxes[k], &boxes[i], 0.7));
            if dup {
                want[i] = false;
            } else {
                kept.push(i);
            }
        }
        assert_eq!(got, want);
        assert!(want.iter().filter(|&&k| !k).count() > 10, "some duplicates");
    }

    #[test]
    fn a_shifted_copy_is_a_neighbour_and_nested_or_distant_boxes_are_not() {
        let object = [100.0, 100.0, 120.0, 140.0];
        let copy = [108.0, 100.0, 128.0, 140.0]; // 40% of the width aside: IoU 0.43
        let apart = [130.0, 100.0, 150.0, 140.0]; // another object beside it
        let other_class = [106.0, 100.0, 126.0, 140.0]; // shifted, but another class
        let boxes = [copy, object, apart, other_class];
        let scores = [0.6, 0.9, 0.8, 0.7];
        let classes = [1, 1, 1, 4];
        assert_eq!(shifted_neighbours(&boxes, &scores, &classes, &[true; 4]), 1);
        // A box left out (nested, by `keep_distinct`) counts for nothing.
        assert_eq!(
            shifted_neighbours(&boxes, &scores, &classes, &[false, true, true, true]),
            0
        );
        // The rate judges after enough boxes, over the distinct ones only.
        let mut r = DuplicateRate::default();
        for _ in 0..13 {
            r.observe(&[true; 40]);
            r.observe_neighbours(6);
        }
        assert!((r.neighbour_share() - 0.15).abs() < 1e-12);
        assert!(r.makes_shifted_copies());
        let mut few = DuplicateRate::default();
        for _ in 0..13 {
            few.observe(&[true; 40]);
            few.observe_neighbours(2);
        }
        assert!(!few.makes_shifted_copies());
    }

    #[test]
    fn the_grid_counts_the_neighbours_every_pair_counts() {
        let (boxes, scores, classes, mut next) = random_frame(0x5eed_0b0e);
        let n = boxes.len();
        let keep: Vec<bool> = (0..n).map(|_| next() > 0.2).collect();
        let want = (0..n)
            .filter(|&i| {
                keep[i]
                    && (0..n).any(|k| {
                        k != i
                            && keep[k]
                            && (scores[k], std::cmp::Reverse(k)) > (scores[i], std::cmp::Reverse(i))
                            && classes[k] == classes[i]
                            && NEIGHBOUR_IOU.contains(&crate::hmf::iou(&boxes[k], &boxes[i]))
                    })
            })
            .count() as u64;
        assert_eq!(shifted_neighbours(&boxes, &scores, &classes, &keep), want);
        assert!(want > 10, "some neighbours: {want}");
    }
}
