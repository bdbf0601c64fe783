//! CLEAR MOT metrics (MOTA, MOTP, FP, FN, IDSW, Frag, MT, PT, ML), as TrackEval's `clear.py`.

use super::data::SeqData;
use super::sparse::{max_score_matching, Entry};

/// CLEAR MOT counts of one sequence (or a sum of sequences), as TrackEval's `CLEAR` computes them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clear {
    /// True positives: matched ground-truth boxes.
    pub tp: u64,
    /// False negatives: unmatched ground-truth boxes.
    pub fn_: u64,
    /// False positives: unmatched tracker boxes.
    pub fp: u64,
    /// Identity switches.
    pub idsw: u64,
    /// Mostly tracked ground-truth trajectories (matched at least 80% of their length).
    pub mt: u64,
    /// Partly tracked trajectories.
    pub pt: u64,
    /// Mostly lost trajectories (matched under 20% of their length).
    pub ml: u64,
    /// Fragmentations: a tracked trajectory interrupted and resumed.
    pub frag: u64,
    /// Sum of the similarity (IoU) of the matches, for MOTP.
    pub motp_sum: f64,
    /// Identity switches where the object was matched in the previous frame and another
    /// existing track takes it (a swap while continuously tracked).
    pub idsw_swap: u64,
    /// Identity switches after a gap (the object unmatched in the previous frame) where an
    /// existing track picks it up.
    pub idsw_taken_after_gap: u64,
    /// Identity switches to a track born in this frame (a lost track not recovered).
    pub idsw_new_track: u64,
    /// Each identity switch of the sequence, in frame order (kept per sequence: [`Self::add`]
    /// does not gather them).
    pub switches: Vec<Switch>,
}

/// Why an identity switch happened (the classes of `homview eval --explain`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum SwitchKind {
    /// Two tracks exchange an object matched in the previous frame.
    Swap,
    /// After a gap, an existing track picks the object up.
    TakenAfterGap,
    /// A track born in this frame takes the object.
    NewTrack,
}

impl SwitchKind {
    /// The short name `--explain` prints.
    pub fn name(&self) -> &'static str {
        match self {
            SwitchKind::Swap => "swap",
            SwitchKind::TakenAfterGap => "gap+old",
            SwitchKind::NewTrack => "new",
        }
    }
}

/// One identity switch: ground-truth object `gt` matched to track `to` in `frame`, after
/// track `from`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Switch {
    /// 1-based frame of the switch.
    pub frame: u32,
    /// Ground-truth id (as in the file).
    pub gt: u32,
    /// The track that had the object (as in the results file).
    pub from: u32,
    /// The track that has it now.
    pub to: u32,
    /// Why.
    pub kind: SwitchKind,
}

const EPS: f64 = f64::EPSILON;

impl Clear {
    /// Counts of one sequence; matches need a similarity of at least `threshold` (0.5).
    pub fn compute(d: &SeqData, threshold: f64) -> Self {
        let mut r = Clear::default();
        let n = d.num_gt_ids;
        let mut gt_id_count = vec![0u64; n];
        let mut gt_matched_count = vec![0u64; n];
        let mut gt_frag_count = vec![0u64; n];
        let mut prev_tracker_id: Vec<Option<usize>> = vec![None; n];
        let mut prev_timestep_tracker_id: Vec<Option<usize>> = vec![None; n];
        // The step in which each tracker id first appears (for classifying switches).
        let mut first_seen: Vec<Option<usize>> = vec![None; d.num_tracker_ids];
        for (step, s) in d.steps.iter().enumerate() {
            for &t in &s.tracker_ids {
                first_seen[t].get_or_insert(step);
            }
        }
        for (step, s) in d.steps.iter().enumerate() {
            let (ng, nt) = (s.gt_ids.len(), s.tracker_ids.len());
            if ng == 0 {
                r.fp += nt as u64;
                continue;
            }
            if nt == 0 {
                r.fn_ += ng as u64;
                for &g in &s.gt_ids {
                    gt_id_count[g] += 1;
                }
                continue;
            }
            // Prefer continuing last frame's matches (1000), then IoU; pairs below the
            // threshold score 0.
            let score: Vec<Entry> = s
                .pairs
                .iter()
                .filter(|p| p.2 >= threshold - EPS)
                .map(|&(gi, ti, sim)| {
                    let g = s.gt_ids[gi as usize];
                    let cont = prev_timestep_tracker_id[g] == Some(s.tracker_ids[ti as usize]);
                    (gi, ti, 1000.0 * cont as u8 as f64 + sim)
                })
                .collect();
            let matches = max_score_matching(ng, nt, &score, d.dense_limit);
            for &(gi, ti) in &matches {
                let (g, t) = (s.gt_ids[gi], s.tracker_ids[ti]);
                if let Some(p) = prev_tracker_id[g] {
                    if p != t {
                        r.idsw += 1;
                        let kind = if first_seen[t] == Some(step) {
                            r.idsw_new_track += 1;
                            SwitchKind::NewTrack
                        } else if prev_timestep_tracker_id[g].is_none() {
                            r.idsw_taken_after_gap += 1;
                            SwitchKind::TakenAfterGap
                        } else {
                            r.idsw_swap += 1;
                            SwitchKind::Swap
                        };
                        let name =
                            |names: &[u32], i: usize| names.get(i).copied().unwrap_or(i as u32);
                        r.switches.push(Switch {
                            frame: step as u32 + 1,
                            gt: name(&d.gt_names, g),
                            from: name(&d.tracker_names, p),
                            to: name(&d.tracker_names, t),
                            kind,
                        });
                    }
                }
            }
            for &g in &s.gt_ids {
                gt_id_count[g] += 1;
            }
            let not_previously: Vec<bool> = prev_timestep_tracker_id
                .iter()
                .map(|p| p.is_none())
                .collect();
            prev_timestep_tracker_id.iter_mut().for_each(|p| *p = None);
            for &(gi, ti) in &matches {
                let (g, t) = (s.gt_ids[gi], s.tracker_ids[ti]);
                gt_matched_count[g] += 1;
                prev_tracker_id[g] = Some(t);
                prev_timestep_tracker_id[g] = Some(t);
                r.motp_sum += s.sim(gi, ti);
            }
            for g in 0..n {
                if not_previously[g] && prev_timestep_tracker_id[g].is_some() {
                    gt_frag_count[g] += 1;
                }
            }
            let m = matches.len() as u64;
            r.tp += m;
            r.fn_ += ng as u64 - m;
            r.fp += nt as u64 - m;
        }
        let mut mt = 0;
        let mut pt = 0;
        for g in 0..n {
            if gt_id_count[g] > 0 {
                let ratio = gt_matched_count[g] as f64 / gt_id_count[g] as f64;
                if ratio > 0.8 {
                    mt += 1;
                } else if ratio >= 0.2 {
                    pt += 1;
                }
            }
        }
        r.mt = mt;
        r.pt = pt;
        r.ml = n as u64 - mt - pt;
        r.frag = gt_frag_count
            .iter()
            .filter(|&&c| c > 0)
            .map(|c| c - 1)
            .sum();
        r
    }

    /// Adds another sequence's counts.
    pub fn add(&mut self, o: &Clear) {
        self.tp += o.tp;
        self.fn_ += o.fn_;
        self.fp += o.fp;
        self.idsw += o.idsw;
        self.mt += o.mt;
        self.pt += o.pt;
        self.ml += o.ml;
        self.frag += o.frag;
        self.motp_sum += o.motp_sum;
        self.idsw_swap += o.idsw_swap;
        self.idsw_taken_after_gap += o.idsw_taken_after_gap;
        self.idsw_new_track += o.idsw_new_track;
    }

    /// MOTA = 1 - (FN + FP + IDSW) / ground-truth boxes.
    pub fn mota(&self) -> f64 {
        (self.tp as f64 - self.fp as f64 - self.idsw as f64) / ((self.tp + self.fn_).max(1) as f64)
    }

    /// MOTP: the mean similarity of the matches.
    pub fn motp(&self) -> f64 {
        self.motp_sum / (self.tp.max(1) as f64)
    }
}
