//! HOTA and its parts (DetA, AssA, LocA, DetRe, DetPr, AssRe, AssPr), as TrackEval's `hota.py`,
//! at alpha = 0.05, 0.10, ..., 0.95.

use std::collections::HashMap;

use super::data::SeqData;
use super::sparse::{max_score_matching, Entry};

/// Localization thresholds alpha = 0.05, 0.10, ..., 0.95.
pub const ALPHAS: usize = 19;

/// TrackEval's `np.arange(0.05, 0.99, 0.05)`.
pub fn alpha(a: usize) -> f64 {
    0.05 + a as f64 * 0.05
}

const EPS: f64 = f64::EPSILON;

/// Per-alpha sums; final fields are derived from these, so sequences combine by adding.
#[derive(Clone, Debug, PartialEq)]
pub struct Hota {
    /// True positives per alpha.
    pub tp: [f64; ALPHAS],
    /// False negatives per alpha.
    pub fn_: [f64; ALPHAS],
    /// False positives per alpha.
    pub fp: [f64; ALPHAS],
    /// AssA, AssRe, AssPr and LocA per alpha, each already multiplied by tp (for combining).
    pub ass_a_w: [f64; ALPHAS],
    /// Association recall per alpha, weighted by true positives.
    pub ass_re_w: [f64; ALPHAS],
    /// Association precision per alpha, weighted by true positives.
    pub ass_pr_w: [f64; ALPHAS],
    /// Localization accuracy per alpha, weighted by true positives.
    pub loc_a_w: [f64; ALPHAS],
}

impl Default for Hota {
    fn default() -> Self {
        Self {
            tp: [0.0; ALPHAS],
            fn_: [0.0; ALPHAS],
            fp: [0.0; ALPHAS],
            ass_a_w: [0.0; ALPHAS],
            ass_re_w: [0.0; ALPHAS],
            ass_pr_w: [0.0; ALPHAS],
            loc_a_w: [0.0; ALPHAS],
        }
    }
}

/// The final per-alpha fields.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HotaFields {
    /// HOTA: the geometric mean of DetA and AssA, averaged over alpha.
    pub hota: f64,
    /// Detection accuracy.
    pub det_a: f64,
    /// Association accuracy.
    pub ass_a: f64,
    /// Localization accuracy.
    pub loc_a: f64,
    /// Detection recall.
    pub det_re: f64,
    /// Detection precision.
    pub det_pr: f64,
    /// Association recall.
    pub ass_re: f64,
    /// Association precision.
    pub ass_pr: f64,
}

impl Hota {
    /// Counts of one sequence.
    pub fn compute(d: &SeqData) -> Self {
        let mut r = Hota::default();
        if d.num_tracker_dets == 0 {
            r.fn_ = [d.num_gt_dets as f64; ALPHAS];
            // TrackEval sets LocA = 1 here; with tp = 0 it carries no weight when combined.
            return r;
        }
        if d.num_gt_dets == 0 {
            r.fp = [d.num_tracker_dets as f64; ALPHAS];
            return r;
        }
        let (ng, nt) = (d.num_gt_ids, d.num_tracker_ids);
        // The alignment of every gt id with every tracker id, on the pairs that ever overlap
        // (TrackEval's table is dense; its other entries are 0). Each entry sums its frames in
        // order, as the dense table does.
        let mut potential: HashMap<(usize, usize), f64> = HashMap::new();
        let mut gt_count = vec![0.0f64; ng];
        let mut tr_count = vec![0.0f64; nt];
        for s in &d.steps {
            let (g_n, t_n) = (s.gt_ids.len(), s.tracker_ids.len());
            let mut row_sum = vec![0.0; g_n];
            let mut col_sum = vec![0.0; t_n];
            for &(gi, ti, v) in &s.pairs {
                row_sum[gi as usize] += v;
                col_sum[ti as usize] += v;
            }
            for &(gi, ti, v) in &s.pairs {
                let (gi, ti) = (gi as usize, ti as usize);
                let denom = col_sum[ti] + row_sum[gi] - v;
                if denom > EPS {
                    *potential
                        .entry((s.gt_ids[gi], s.tracker_ids[ti]))
                        .or_insert(0.0) += v / denom;
                }
            }
            for &g in &s.gt_ids {
                gt_count[g] += 1.0;
            }
            for &t in &s.tracker_ids {
                tr_count[t] += 1.0;
            }
        }
        let global: HashMap<(usize, usize), f64> = potential
            .iter()
            .map(|(&(g, t), &p)| ((g, t), p / (gt_count[g] + tr_count[t] - p)))
            .collect();
        // matches[a] is sparse in practice: a map from (gt, tracker) to a count, ordered so the sums
        // below add up in the same order on every run (a HashMap made the last digit vary).
        let mut matches: Vec<std::collections::BTreeMap<(usize, usize), f64>> =
            vec![Default::default(); ALPHAS];
        let mut loc = [0.0f64; ALPHAS];
        for s in &d.steps {
            let (g_n, t_n) = (s.gt_ids.len(), s.tracker_ids.len());
            if g_n == 0 {
                for a in 0..ALPHAS {
                    r.fp[a] += t_n as f64;
                }
                continue;
            }
            if t_n == 0 {
                for a in 0..ALPHAS {
                    r.fn_[a] += g_n as f64;
                }
                continue;
            }
            let score: Vec<Entry> = s
                .pairs
                .iter()
                .map(|&(gi, ti, v)| {
                    let key = (s.gt_ids[gi as usize], s.tracker_ids[ti as usize]);
                    (gi, ti, global.get(&key).copied().unwrap_or(0.0) * v)
                })
                .collect();
            let pairs = max_score_matching(g_n, t_n, &score, d.dense_limit);
            for a in 0..ALPHAS {
                let al = alpha(a);
                let mut m = 0usize;
                for &(gi, ti) in &pairs {
                    let v = s.sim(gi, ti);
                    if v >= al - EPS {
                        m += 1;
                        loc[a] += v;
                        *matches[a]
                            .entry((s.gt_ids[gi], s.tracker_ids[ti]))
                            .or_insert(0.0) += 1.0;
                    }
                }
                r.tp[a] += m as f64;
                r.fn_[a] += (g_n - m) as f64;
                r.fp[a] += (t_n - m) as f64;
            }
        }
        for a in 0..ALPHAS {
            let (mut ass_a, mut ass_re, mut ass_pr) = (0.0, 0.0, 0.0);
            for (&(g, t), &c) in &matches[a] {
                ass_a += c * c / (gt_count[g] + tr_count[t] - c).max(1.0);
                ass_re += c * c / gt_count[g].max(1.0);
                ass_pr += c * c / tr_count[t].max(1.0);
            }
            let tp = r.tp[a].max(1.0);
            // Stored multiplied by tp, as TrackEval's weighted combination needs.
            r.ass_a_w[a] = ass_a / tp * r.tp[a];
            r.ass_re_w[a] = ass_re / tp * r.tp[a];
            r.ass_pr_w[a] = ass_pr / tp * r.tp[a];
            r.loc_a_w[a] = loc[a].max(1e-10) / r.tp[a].max(1e-10) * r.tp[a];
        }
        r
    }

    /// Adds another sequence's counts (TrackEval's combination).
    pub fn add(&mut self, o: &Hota) {
        for a in 0..ALPHAS {
            self.tp[a] += o.tp[a];
            self.fn_[a] += o.fn_[a];
            self.fp[a] += o.fp[a];
            self.ass_a_w[a] += o.ass_a_w[a];
            self.ass_re_w[a] += o.ass_re_w[a];
            self.ass_pr_w[a] += o.ass_pr_w[a];
            self.loc_a_w[a] += o.loc_a_w[a];
        }
    }

    /// Fields at one alpha.
    pub fn at(&self, a: usize) -> HotaFields {
        let tp = self.tp[a];
        let w = tp.max(1.0);
        let det_re = tp / (tp + self.fn_[a]).max(1.0);
        let det_pr = tp / (tp + self.fp[a]).max(1.0);
        let det_a = tp / (tp + self.fn_[a] + self.fp[a]).max(1.0);
        let ass_a = self.ass_a_w[a] / w;
        let loc_a = if tp > 0.0 {
            self.loc_a_w[a].max(1e-10) / tp.max(1e-10)
        } else {
            1.0
        };
        HotaFields {
            hota: (det_a * ass_a).sqrt(),
            det_a,
            ass_a,
            loc_a,
            det_re,
            det_pr,
            ass_re: self.ass_re_w[a] / w,
            ass_pr: self.ass_pr_w[a] / w,
        }
    }

    /// Fields averaged over the 19 alphas, as TrackEval reports them.
    pub fn mean(&self) -> HotaFields {
        let mut m = HotaFields::default();
        for a in 0..ALPHAS {
            let f = self.at(a);
            m.hota += f.hota / ALPHAS as f64;
            m.det_a += f.det_a / ALPHAS as f64;
            m.ass_a += f.ass_a / ALPHAS as f64;
            m.loc_a += f.loc_a / ALPHAS as f64;
            m.det_re += f.det_re / ALPHAS as f64;
            m.det_pr += f.det_pr / ALPHAS as f64;
            m.ass_re += f.ass_re / ALPHAS as f64;
            m.ass_pr += f.ass_pr / ALPHAS as f64;
        }
        m
    }
}
