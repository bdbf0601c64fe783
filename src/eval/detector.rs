//! What a detector is like, measured against the truth (`homview detstats`): recall and
//! precision at IoU 0.5 by score threshold, the mean IoU of a hit, how often a false box recurs
//! at the same place in the next frame, how often it lies near a true object (a duplicate, a
//! part, a loose box), how often a true object found in one frame is found again in the next
//! (a real detector repeats itself), the scores of true and false boxes, and the two shares the
//! tracker measures of a detector itself, without the truth (boxes nested in another, and
//! distinct boxes with a shifted copy beside them: what turns `track.duplicates` and
//! `track.birth_overlap_weak` on). The figures issue 42 gives for
//! real detectors (OpenCV's HOG, SSDLite) are these, so a user can see where their own detector
//! stands and the synthetic weak detector can be checked against them.

use crate::detection::Detection;
use crate::geometry::BoxLTWH;
use crate::io::GtBox;

/// IoU at which a detection hits a true box.
pub const HIT_IOU: f64 = 0.5;
/// IoU range with a true box in which a false box is "near a true object".
pub const NEAR_IOU: (f64, f64) = (0.3, 0.5);
/// The score thresholds recall and precision are given at (0: every box).
pub const THRESHOLDS: [f32; 4] = [0.0, 0.3, 0.5, 0.7];

/// Recall and precision of the boxes scoring at least `threshold`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AtThreshold {
    /// The score threshold.
    pub threshold: f32,
    /// Detections kept.
    pub detections: usize,
    /// Share of the true boxes hit.
    pub recall: f64,
    /// Share of the kept detections that hit a true box.
    pub precision: f64,
}

/// A detector's statistics over one or more sequences.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DetectorStats {
    /// True boxes considered (ground-truth rows with a non-zero flag).
    pub truths: usize,
    /// Detections.
    pub detections: usize,
    /// Recall and precision by score threshold ([`THRESHOLDS`]).
    pub by_threshold: Vec<AtThreshold>,
    /// Mean IoU of a hit (every box).
    pub mean_hit_iou: f64,
    /// Share of the false boxes with a false box at IoU 0.5 or more in the next frame.
    pub false_recurring: f64,
    /// Share of the false boxes with IoU in [0.3, 0.5) with a true box.
    pub false_near_truth: f64,
    /// Share of the hit true objects, present in the next frame too, that are hit there again
    /// (beside the recall: a detector that draws afresh every frame gives about its recall, one
    /// that repeats itself, as real ones do, more).
    pub true_found_again: f64,
    /// Mean score of the hits.
    pub mean_score_true: f64,
    /// Mean score of the false boxes.
    pub mean_score_false: f64,
    /// Mean height / width of a hit over its true box's (1: boxes as tall and wide as the
    /// objects; above: loose).
    pub hit_size_ratio: (f64, f64),
    /// Share of the boxes nested in a higher-scored box of their class (the tracker's
    /// `duplicates = "auto"` measure, over every frame here; above
    /// [`crate::track::duplicates::DUPLICATE_SHARE`] it leaves them out).
    pub nested: f64,
    /// Share of the other (distinct) boxes with a higher-scored one of their class beside them
    /// at IoU 0.3-0.6 (the tracker's measure of shifted copies; above
    /// [`crate::track::duplicates::NEIGHBOUR_SHARE`], with duplicates, it holds births beside
    /// matched boxes back).
    pub shifted_neighbours: f64,
}

/// Per-frame counts, summed over frames and sequences before the shares are taken.
#[derive(Clone, Debug, Default)]
struct Sums {
    truths: usize,
    detections: usize,
    hits_at: [usize; THRESHOLDS.len()],
    kept_at: [usize; THRESHOLDS.len()],
    hit_iou: f64,
    hits: usize,
    score_true: f64,
    false_boxes: usize,
    false_recurring: usize,
    false_near: usize,
    /// Hits whose object is in the next frame's truth, and those hit there again.
    hits_followed: usize,
    hits_again: usize,
    score_false: f64,
    size_ratio: (f64, f64),
    /// Boxes nested in a higher-scored one, and distinct boxes with a shifted neighbour.
    nested: usize,
    shifted: usize,
}

fn iou(a: &BoxLTWH, b: &BoxLTWH) -> f64 {
    crate::eval::box_iou(a, b)
}

/// The statistics of `detections` against `truth` (both of one sequence, any order), added to
/// `sums`. Matching is one-to-one per frame, by maximum total IoU among pairs at
/// [`HIT_IOU`] or more (as CLEAR matches), once for every box and once per threshold.
fn add_sequence(sums: &mut Sums, detections: &[Detection], truth: &[GtBox]) {
    let last = detections
        .iter()
        .map(|d| d.frame)
        .chain(truth.iter().map(|g| g.frame))
        .max()
        .unwrap_or(0);
    let mut dets_of: Vec<Vec<&Detection>> = vec![Vec::new(); last as usize + 2];
    let mut gts_of: Vec<Vec<&GtBox>> = vec![Vec::new(); last as usize + 2];
    for d in detections {
        dets_of[d.frame as usize].push(d);
    }
    for g in truth.iter().filter(|g| g.flag != 0) {
        gts_of[g.frame as usize].push(g);
    }
    // The false boxes of each frame (by every box's matching), for recurrence; the ids of the
    // true objects hit, for finding again.
    let mut false_of: Vec<Vec<BoxLTWH>> = vec![Vec::new(); last as usize + 2];
    let mut hit_ids: Vec<Vec<u32>> = vec![Vec::new(); last as usize + 2];
    for f in 0..=last as usize {
        let (dets, gts) = (&dets_of[f], &gts_of[f]);
        sums.truths += gts.len();
        sums.detections += dets.len();
        // The tracker's own measures, as it takes them (every box, at the default overlap).
        let boxes: Vec<crate::geometry::Ltrb> = dets.iter().map(|d| d.bbox.to_ltrb()).collect();
        let scores: Vec<f32> = dets.iter().map(|d| d.score).collect();
        let classes: Vec<i32> = dets.iter().map(|d| d.class).collect();
        let overlap = crate::track::TrackerConfig::default().duplicate_overlap;
        let keep = crate::track::duplicates::keep_distinct(&boxes, &scores, &classes, overlap);
        sums.nested += keep.iter().filter(|&&k| !k).count();
        sums.shifted +=
            crate::track::duplicates::shifted_neighbours(&boxes, &scores, &classes, &keep) as usize;
        for (k, &th) in THRESHOLDS.iter().enumerate() {
            let kept: Vec<&Detection> = dets.iter().copied().filter(|d| d.score >= th).collect();
            sums.kept_at[k] += kept.len();
            let matches = match_frame(&kept, gts);
            sums.hits_at[k] += matches.len();
            if k == 0 {
                let mut hit = vec![false; kept.len()];
                for &(di, gi, v) in &matches {
                    hit[di] = true;
                    sums.hit_iou += v;
                    sums.hits += 1;
                    sums.score_true += kept[di].score as f64;
                    hit_ids[f].push(gts[gi].id);
                    let (d, g) = (&kept[di].bbox, &gts[gi].bbox);
                    sums.size_ratio.0 += d.height / g.height.max(1e-9);
                    sums.size_ratio.1 += d.width / g.width.max(1e-9);
                }
                for (di, d) in kept.iter().enumerate().filter(|(i, _)| !hit[*i]) {
                    sums.false_boxes += 1;
                    sums.score_false += d.score as f64;
                    let best = gts
                        .iter()
                        .map(|g| iou(&d.bbox, &g.bbox))
                        .fold(0.0, f64::max);
                    sums.false_near += (NEAR_IOU.0..NEAR_IOU.1).contains(&best) as usize;
                    false_of[f].push(kept[di].bbox);
                }
            }
        }
    }
    for f in 0..=last as usize {
        for b in &false_of[f] {
            let again = false_of[f + 1].iter().any(|n| iou(b, n) >= HIT_IOU);
            sums.false_recurring += again as usize;
        }
        for id in &hit_ids[f] {
            if gts_of[f + 1].iter().any(|g| g.id == *id) {
                sums.hits_followed += 1;
                sums.hits_again += hit_ids[f + 1].contains(id) as usize;
            }
        }
    }
}

/// One-to-one matches (detection index, truth index, IoU) of one frame at IoU 0.5 or more,
/// maximizing the total IoU.
fn match_frame(dets: &[&Detection], gts: &[&GtBox]) -> Vec<(usize, usize, f64)> {
    if dets.is_empty() || gts.is_empty() {
        return Vec::new();
    }
    let mut score = vec![0.0; dets.len() * gts.len()];
    for (i, d) in dets.iter().enumerate() {
        for (j, g) in gts.iter().enumerate() {
            let v = iou(&d.bbox, &g.bbox);
            if v >= HIT_IOU {
                score[i * gts.len() + j] = v;
            }
        }
    }
    crate::assign::maximize(&score, dets.len(), gts.len())
        .into_iter()
        .map(|(i, j)| (i, j, score[i * gts.len() + j]))
        .filter(|&(_, _, v)| v >= HIT_IOU)
        .collect()
}

impl DetectorStats {
    /// The statistics over `sequences`, each (detections, truth), counts summed first.
    pub fn compute<'a>(
        sequences: impl IntoIterator<Item = (&'a [Detection], &'a [GtBox])>,
    ) -> Self {
        let mut s = Sums::default();
        for (d, g) in sequences {
            add_sequence(&mut s, d, g);
        }
        let share = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let mean = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
        Self {
            truths: s.truths,
            detections: s.detections,
            by_threshold: THRESHOLDS
                .iter()
                .enumerate()
                .map(|(k, &threshold)| AtThreshold {
                    threshold,
                    detections: s.kept_at[k],
                    recall: share(s.hits_at[k], s.truths),
                    precision: share(s.hits_at[k], s.kept_at[k]),
                })
                .collect(),
            mean_hit_iou: mean(s.hit_iou, s.hits),
            false_recurring: share(s.false_recurring, s.false_boxes),
            false_near_truth: share(s.false_near, s.false_boxes),
            true_found_again: share(s.hits_again, s.hits_followed),
            mean_score_true: mean(s.score_true, s.hits),
            mean_score_false: mean(s.score_false, s.false_boxes),
            hit_size_ratio: (mean(s.size_ratio.0, s.hits), mean(s.size_ratio.1, s.hits)),
            nested: share(s.nested, s.detections),
            shifted_neighbours: share(s.shifted, s.detections - s.nested),
        }
    }

    /// The figures as a few lines for a terminal.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} true boxes, {} detections\nrecall / precision at IoU 0.5 by score threshold:",
            self.truths, self.detections
        );
        for t in &self.by_threshold {
            s += &format!(
                " {:.1}: {:.3} / {:.3} ({} boxes);",
                t.threshold, t.recall, t.precision, t.detections
            );
        }
        s.pop();
        s += &format!(
            "\nmean IoU of a hit {:.3} (height x{:.2}, width x{:.2} of the object's)\n\
             false boxes: {:.0}% recur at the same place in the next frame, {:.0}% near a true \
             object (IoU 0.3-0.5)\ntrue objects: {:.0}% of those found are found again in the \
             next frame\nmean score: true {:.2}, false {:.2}\n\
             as the tracker sees it: {:.1}% of the boxes nested in a higher-scored one (duplicates \
             left out above {:.0}%), {:.1}% of the rest with one beside them at IoU 0.3-0.6 \
             (shifted copies: births beside matched boxes held back above {:.0}%, with \
             duplicates)\n",
            self.mean_hit_iou,
            self.hit_size_ratio.0,
            self.hit_size_ratio.1,
            100.0 * self.false_recurring,
            100.0 * self.false_near_truth,
            100.0 * self.true_found_again,
            self.mean_score_true,
            self.mean_score_false,
            100.0 * self.nested,
            100.0 * crate::track::duplicates::DUPLICATE_SHARE,
            100.0 * self.shifted_neighbours,
            100.0 * crate::track::duplicates::NEIGHBOUR_SHARE,
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(l: f64, t: f64, w: f64, h: f64) -> BoxLTWH {
        BoxLTWH {
            left: l,
            top: t,
            width: w,
            height: h,
        }
    }

    fn det(frame: u32, bbox: BoxLTWH, score: f32) -> Detection {
        Detection {
            frame,
            bbox,
            score,
            class: 1,
        }
    }

    fn gt(frame: u32, id: u32, bbox: BoxLTWH) -> GtBox {
        GtBox {
            frame,
            id,
            bbox,
            flag: 1,
            class: 1,
            visibility: 1.0,
        }
    }

    #[test]
    fn hits_false_boxes_recurrence_and_duplicates_are_counted() {
        // Two frames, two objects. Frame 1: one exact hit (0.9), a duplicate half of the
        // second object (IoU 0.5 is a hit... so a third of it: near, false), a clutter box
        // (0.4). Frame 2: the first object missed, the second hit (0.6), the clutter again.
        let (o1, o2) = (b(0.0, 0.0, 10.0, 10.0), b(50.0, 0.0, 10.0, 10.0));
        let clutter = b(100.0, 100.0, 8.0, 8.0);
        let truth = [gt(1, 1, o1), gt(1, 2, o2), gt(2, 1, o1), gt(2, 2, o2)];
        let dets = [
            det(1, o1, 0.9),
            det(1, b(50.0, 0.0, 10.0, 4.0), 0.35),
            det(1, clutter, 0.4),
            det(2, o2, 0.6),
            det(2, b(100.5, 100.0, 8.0, 8.0), 0.45),
        ];
        let s = DetectorStats::compute([(&dets[..], &truth[..])]);
        assert_eq!((s.truths, s.detections), (4, 5));
        let at = |th: f32| s.by_threshold.iter().find(|t| t.threshold == th).unwrap();
        assert_eq!((at(0.0).recall, at(0.0).precision), (0.5, 0.4));
        assert_eq!((at(0.7).recall, at(0.7).precision), (0.25, 1.0));
        assert_eq!(at(0.5).detections, 2);
        assert_eq!(s.mean_hit_iou, 1.0);
        // Three false boxes: the clutter recurs once (frame 1 -> 2), the part is near a truth.
        assert!((s.false_recurring - 1.0 / 3.0).abs() < 1e-12);
        assert!((s.false_near_truth - 1.0 / 3.0).abs() < 1e-12);
        assert!((s.mean_score_true - 0.75).abs() < 1e-6);
        assert!((s.mean_score_false - 0.4).abs() < 1e-6);
        assert!(s.text().contains("recall / precision"));
    }

    #[test]
    fn a_true_object_found_again_is_counted_among_those_still_there() {
        // Object 1 hit in frames 1, 2 and 3; object 2 hit in frame 1, missed in 2, gone in 3;
        // object 3 hit in frame 3 only (no frame after it).
        let (o1, o2, o3) = (
            b(0.0, 0.0, 10.0, 10.0),
            b(50.0, 0.0, 10.0, 10.0),
            b(90.0, 0.0, 10.0, 10.0),
        );
        let truth = [
            gt(1, 1, o1),
            gt(1, 2, o2),
            gt(2, 1, o1),
            gt(2, 2, o2),
            gt(3, 1, o1),
            gt(3, 3, o3),
        ];
        let dets = [
            det(1, o1, 0.9),
            det(1, o2, 0.9),
            det(2, o1, 0.9),
            det(3, o1, 0.9),
            det(3, o3, 0.9),
        ];
        let s = DetectorStats::compute([(&dets[..], &truth[..])]);
        // Followed: o1 in frames 1 and 2 (found again both times), o2 in frame 1 (not).
        assert!((s.true_found_again - 2.0 / 3.0).abs() < 1e-12);
        assert!(s.text().contains("67% of those found are found again"));
    }
}
