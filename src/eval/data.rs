//! Per-timestep data the metrics read: ids (relabelled to 0..n) and the IoU matrix, after the
//! protocol's preprocessing. Mirrors TrackEval's `get_preprocessed_seq_data`.

use crate::assign::maximize;
use crate::detection::TrackRow;
use crate::geometry::BoxLTWH;
use crate::io::mot::GtBox;

/// Most entries of the per-frame IoU tables together, and of the id alignment matrices, that
/// an evaluation builds (2^28: 1 GB of f32, 2 GB of f64).
pub const MAX_DENSE_ENTRIES: u128 = 1 << 28;
/// One frame: gt ids, tracker ids and the gt x tracker IoU matrix (row-major).
#[derive(Clone, Debug, Default)]
pub struct Timestep {
    /// Ground-truth ids present in this frame (dense, 0-based).
    pub gt_ids: Vec<usize>,
    /// Tracker ids present in this frame (dense, 0-based).
    pub tracker_ids: Vec<usize>,
    /// Similarity (IoU) of every ground-truth box to every tracker box, row-major.
    pub similarity: Vec<f64>,
}

impl Timestep {
    /// Similarity of ground-truth box `g` to tracker box `t` of this frame.
    pub fn sim(&self, g: usize, t: usize) -> f64 {
        self.similarity[g * self.tracker_ids.len() + t]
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
    // TrackEval's evaluation is dense: every frame's ground truth x tracker IoU table is kept,
    // and HOTA and Identity align every ground-truth id with every tracker id. Past these
    // bounds (1 GB of f32 tables, 2 GB per f64 alignment matrix) it would exhaust memory; say so
    // rather than be killed.
    let frame_pairs: u128 = frames
        .iter()
        .map(|f| f.gt.len() as u128 * f.tracker.len() as u128)
        .sum();
    let id_pairs = gt_map.len() as u128 * tr_map.len() as u128;
    if frame_pairs > MAX_DENSE_ENTRIES || id_pairs > MAX_DENSE_ENTRIES {
        return Err(InvalidData {
            message: format!(
                "{seq}: {} ground-truth ids x {} tracker ids and {frame_pairs} per-frame box pairs: \
                 beyond what the dense evaluation (TrackEval's) holds in memory (at most \
                 {MAX_DENSE_ENTRIES} of each); evaluate shorter or less crowded sequences",
                gt_map.len(),
                tr_map.len()
            ),
            in_ground_truth: false,
        });
    }
    let mut out = SeqData {
        num_gt_ids: gt_map.len(),
        num_tracker_ids: tr_map.len(),
        gt_names: gt_map.keys().copied().collect(),
        tracker_names: tr_map.keys().copied().collect(),
        ..Default::default()
    };
    for f in frames {
        let gt_ids: Vec<usize> = f.gt.iter().map(|g| gt_map[&g.id]).collect();
        let tracker_ids: Vec<usize> = f.tracker.iter().map(|r| tr_map[&r.id]).collect();
        let mut similarity = Vec::with_capacity(gt_ids.len() * tracker_ids.len());
        for g in &f.gt {
            for r in &f.tracker {
                similarity.push(box_iou(&g.bbox, &r.bbox));
            }
        }
        out.num_gt_dets += gt_ids.len();
        out.num_tracker_dets += tracker_ids.len();
        out.steps.push(Timestep {
            gt_ids,
            tracker_ids,
            similarity,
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
    let mut score = Vec::with_capacity(gt.len() * tracker.len());
    for g in gt {
        for r in tracker {
            let s = box_iou(&g.bbox, &r.bbox);
            score.push(if s < 0.5 - EPS { 0.0 } else { s });
        }
    }
    maximize(&score, gt.len(), tracker.len())
        .into_iter()
        .filter(|&(g, t)| score[g * tracker.len() + t] > EPS && is_distractor(gt[g]))
        .map(|(_, t)| t)
        .collect()
}
