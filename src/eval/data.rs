//! Per-timestep data the metrics read: ids (relabelled to 0..n) and the IoU of every pair of
//! boxes that overlap (the rest are 0; see [`super::sparse`]), after the protocol's
//! preprocessing. Mirrors TrackEval's `get_preprocessed_seq_data`, in memory linear in the
//! boxes.

use crate::detection::TrackRow;
use crate::geometry::BoxLTWH;
use crate::io::mot::GtBox;

/// One frame: gt ids, tracker ids and the IoU of the pairs that overlap.
#[derive(Clone, Debug, Default)]
pub struct Timestep {
    /// Ground-truth ids present in this frame (dense, 0-based).
    pub gt_ids: Vec<usize>,
    /// Tracker ids present in this frame (dense, 0-based).
    pub tracker_ids: Vec<usize>,
    /// (ground-truth box, tracker box, IoU) of every pair whose IoU is above 0 (indices into
    /// `gt_ids` and `tracker_ids`), sorted by (gt, tracker).
    pub pairs: Vec<super::sparse::Entry>,
}

impl Timestep {
    /// Similarity of ground-truth box `g` to tracker box `t` of this frame (0 when they do not
    /// overlap).
    pub fn sim(&self, g: usize, t: usize) -> f64 {
        let key = (g as u32, t as u32);
        self.pairs
            .binary_search_by(|p| (p.0, p.1).cmp(&key))
            .map_or(0.0, |i| self.pairs[i].2)
    }
}

/// One sequence prepared for scoring: per-frame ids and similarities, ids made dense.
#[derive(Clone, Debug, Default)]
pub struct SeqData {
    /// One entry per frame.
    pub steps: Vec<Timestep>,
    /// Distinct ground-truth ids.
    pub num_gt_ids: usize,
    /// Distinct tracker ids.
    pub num_tracker_ids: usize,
    /// Ground-truth boxes in all.
    pub num_gt_dets: usize,
    /// Tracker boxes in all.
    pub num_tracker_dets: usize,
    /// The file's ground-truth id of each dense id (empty when not known).
    pub gt_names: Vec<u32>,
    /// The file's tracker id of each dense id (empty when not known).
    pub tracker_names: Vec<u32>,
    /// Matchings over at most this many table entries are solved densely, as TrackEval
    /// (see [`super::sparse::max_score_matching`]).
    pub dense_limit: usize,
}

const EPS: f64 = f64::EPSILON;

/// IoU exactly as TrackEval's `_calculate_box_ious` (xywh).
pub fn box_iou(a: &BoxLTWH, b: &BoxLTWH) -> f64 {
    let iw = (a.right().min(b.right()) - a.left.max(b.left)).max(0.0);
    let ih = (a.bottom().min(b.bottom()) - a.top.max(b.top)).max(0.0);
    let mut inter = iw * ih;
    let (area_a, area_b) = (a.width * a.height, b.width * b.height);
    let mut union = area_a + area_b - inter;
    if area_a <= EPS || area_b <= EPS || inter < EPS || union <= EPS {
        inter = 0.0;
    }
    if union <= EPS {
        union = 1.0;
    }
    inter / union
}

/// Which rows the protocol evaluates, and which tracker boxes it removes first.
pub struct FramePrep<'a> {
    /// Ground truth of this frame that is evaluated.
    pub gt: Vec<&'a GtBox>,
    /// Tracker boxes of this frame that are evaluated.
    pub tracker: Vec<&'a TrackRow>,
}

/// Why a sequence cannot be scored (an id twice in one frame, as TrackEval refuses too).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct InvalidData {
    /// What is wrong.
    pub message: String,
    /// True when the ground truth is at fault, false for the tracker's results.
    pub in_ground_truth: bool,
}

/// Builds the metric input from per-frame evaluated rows; relabels ids to be contiguous and
/// rejects an id that appears twice in one frame, as TrackEval does.
pub fn build(frames: &[FramePrep<'_>], seq: &str) -> Result<SeqData, InvalidData> {
    let mut gt_map = std::collections::BTreeMap::new();
    let mut tr_map = std::collections::BTreeMap::new();
    for (t, f) in frames.iter().enumerate() {
        let mut seen = std::collections::HashSet::new();
        for g in &f.gt {
            if !seen.insert(g.id) {
                return Err(InvalidData {
                    message: format!(
                        "{seq}: ground-truth id {} appears twice in frame {}",
                        g.id,
                        t + 1
                    ),
                    in_ground_truth: true,
                });
            }
            gt_map.insert(g.id, 0usize);
        }
        seen.clear();
        for r in &f.tracker {
            if !seen.insert(r.id) {
                return Err(InvalidData {
                    message: format!(
                        "{seq}: tracker id {} appears twice in frame {}",
                        r.id,
                        t + 1
                    ),
                    in_ground_truth: false,
                });
            }
            tr_map.insert(r.id, 0usize);
        }
    }
    for (i, v) in gt_map.values_mut().enumerate() {
        *v = i;
    }
    for (i, v) in tr_map.values_mut().enumerate() {
        *v = i;
    }
    let mut out = SeqData {
        num_gt_ids: gt_map.len(),
        num_tracker_ids: tr_map.len(),
        gt_names: gt_map.keys().copied().collect(),
        tracker_names: tr_map.keys().copied().collect(),
        dense_limit: super::sparse::DENSE_LIMIT,
        ..Default::default()
    };
    for f in frames {
        let gt_ids: Vec<usize> = f.gt.iter().map(|g| gt_map[&g.id]).collect();
        let tracker_ids: Vec<usize> = f.tracker.iter().map(|r| tr_map[&r.id]).collect();
        let gt_boxes: Vec<BoxLTWH> = f.gt.iter().map(|g| g.bbox).collect();
        let tracker_boxes: Vec<BoxLTWH> = f.tracker.iter().map(|r| r.bbox).collect();
        let pairs = super::sparse::overlapping_pairs(&gt_boxes, &tracker_boxes);
        out.num_gt_dets += gt_ids.len();
        out.num_tracker_dets += tracker_ids.len();
        out.steps.push(Timestep {
            gt_ids,
            tracker_ids,
            pairs,
        });
    }
    Ok(out)
}

/// Indices of tracker boxes matched (Hungarian on IoU >= 0.5) to a ground-truth box for which
/// `is_distractor` holds: TrackEval's MOT17 step 2.
pub fn distractor_matches(
    gt: &[&GtBox],
    tracker: &[&TrackRow],
    is_distractor: impl Fn(&GtBox) -> bool,
) -> Vec<usize> {
    if gt.is_empty() || tracker.is_empty() {
        return Vec::new();
    }
    let gt_boxes: Vec<BoxLTWH> = gt.iter().map(|g| g.bbox).collect();
    let tracker_boxes: Vec<BoxLTWH> = tracker.iter().map(|r| r.bbox).collect();
    let mut pairs = super::sparse::overlapping_pairs(&gt_boxes, &tracker_boxes);
    pairs.retain(|p| p.2 >= 0.5 - EPS);
    let limit = super::sparse::DENSE_LIMIT;
    super::sparse::max_score_matching(gt.len(), tracker.len(), &pairs, limit)
        .into_iter()
        .filter(|&(g, _)| is_distractor(gt[g]))
        .map(|(_, t)| t)
        .collect()
}
