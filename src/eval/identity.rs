//! Identity metrics (IDF1, IDP, IDR), as TrackEval's `identity.py`: a global one-to-one
//! assignment of gt ids to tracker ids maximizing the frames where they overlap at IoU >= 0.5.

use std::collections::BTreeMap;

use super::data::SeqData;
use super::sparse::{max_score_matching, Entry};

/// Identity counts (IDF1) of one sequence or a sum of sequences.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Identity {
    /// Identity true positives.
    pub idtp: u64,
    /// Identity false negatives.
    pub idfn: u64,
    /// Identity false positives.
    pub idfp: u64,
}

impl Identity {
    /// Counts of one sequence; matches need a similarity of at least `threshold` (0.5).
    pub fn compute(d: &SeqData, threshold: f64) -> Self {
        let (ng, nt) = (d.num_gt_ids, d.num_tracker_ids);
        // Frames each (gt id, tracker id) pair overlaps at the threshold, for the pairs that
        // ever do (the dense table's other entries are 0).
        let mut potential: BTreeMap<(usize, usize), f64> = BTreeMap::new();
        let mut gt_count = vec![0.0f64; ng];
        let mut tr_count = vec![0.0f64; nt];
        for s in &d.steps {
            for &(gi, ti, v) in &s.pairs {
                if v >= threshold {
                    let key = (s.gt_ids[gi as usize], s.tracker_ids[ti as usize]);
                    *potential.entry(key).or_insert(0.0) += 1.0;
                }
            }
            for &g in &s.gt_ids {
                gt_count[g] += 1.0;
            }
            for &t in &s.tracker_ids {
                tr_count[t] += 1.0;
            }
        }
        // TrackEval minimizes IDFN + IDFP over an (ng + nt) square matrix with dummy rows and
        // columns for unmatched ids. A matched pair costs gt + tr - 2 * potential and an
        // unmatched id its count, so that minimum is total_gt + total_tr - 2 * (the maximum
        // total potential of a one-to-one matching): the same optimum from a smaller problem,
        // here on the pairs that overlap (whole numbers: any optimum gives the same sum).
        let entries: Vec<Entry> = potential
            .iter()
            .map(|(&(g, t), &p)| (g as u32, t as u32, p))
            .collect();
        let idtp: f64 = max_score_matching(ng, nt, &entries, d.dense_limit)
            .into_iter()
            .map(|(g, t)| potential[&(g, t)])
            .sum();
        let total_gt: f64 = gt_count.iter().sum();
        let total_tr: f64 = tr_count.iter().sum();
        Identity {
            idtp: idtp as u64,
            idfn: (total_gt - idtp) as u64,
            idfp: (total_tr - idtp) as u64,
        }
    }

    /// Adds another sequence's counts.
    pub fn add(&mut self, o: &Identity) {
        self.idtp += o.idtp;
        self.idfn += o.idfn;
        self.idfp += o.idfp;
    }

    /// IDF1 = 2 IDTP / (2 IDTP + IDFP + IDFN).
    pub fn idf1(&self) -> f64 {
        self.idtp as f64
            / (self.idtp as f64 + 0.5 * self.idfp as f64 + 0.5 * self.idfn as f64).max(1.0)
    }
    /// Identity precision.
    pub fn idp(&self) -> f64 {
        self.idtp as f64 / ((self.idtp + self.idfp) as f64).max(1.0)
    }
    /// Identity recall.
    pub fn idr(&self) -> f64 {
        self.idtp as f64 / ((self.idtp + self.idfn) as f64).max(1.0)
    }
}
