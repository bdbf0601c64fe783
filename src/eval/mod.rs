//! Evaluation with the standard MOT metrics — HOTA, CLEAR and Identity — with TrackEval's
//! definitions, matching and combination over sequences. Needs neither the GPU nor the tracker:
//! a judge must not know the contestant.

pub mod clear;
pub mod data;
pub mod detector;
pub mod hota;
pub mod html;
pub mod identity;
mod protocol;
mod report;
pub mod sparse;
pub mod visdrone;

pub use clear::Clear;
pub use data::{box_iou, SeqData};
pub use hota::Hota;
pub use identity::Identity;
pub use protocol::{evaluate_cleaned_classes, evaluate_sequence, Protocol, SequenceResult};
pub use report::{evaluate_dirs, EvalReport, EvalRequest};

/// IoU threshold of CLEAR and Identity matching.
pub const THRESHOLD: f64 = 0.5;

/// The raw, additive statistics of one sequence (or a combination of them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// CLEAR MOT counts.
    pub clear: Clear,
    /// Identity counts.
    pub identity: Identity,
    /// HOTA counts.
    pub hota: Hota,
}

impl Stats {
    /// Every metric family of one sequence.
    pub fn compute(d: &SeqData) -> Self {
        Self {
            clear: Clear::compute(d, THRESHOLD),
            identity: Identity::compute(d, THRESHOLD),
            hota: Hota::compute(d),
        }
    }

    /// Adds another sequence's counts.
    pub fn add(&mut self, o: &Stats) {
        self.clear.add(&o.clear);
        self.identity.add(&o.identity);
        self.hota.add(&o.hota);
    }

    /// The figures (fractions and counts) from the counts.
    pub fn summary(&self) -> Summary {
        let h = self.hota.mean();
        Summary {
            hota: h.hota,
            det_a: h.det_a,
            ass_a: h.ass_a,
            loc_a: h.loc_a,
            det_re: h.det_re,
            det_pr: h.det_pr,
            ass_re: h.ass_re,
            ass_pr: h.ass_pr,
            mota: self.clear.mota(),
            motp: self.clear.motp(),
            idf1: self.identity.idf1(),
            idp: self.identity.idp(),
            idr: self.identity.idr(),
            idsw: self.clear.idsw,
            fp: self.clear.fp,
            fn_: self.clear.fn_,
            mt: self.clear.mt,
            pt: self.clear.pt,
            ml: self.clear.ml,
            frag: self.clear.frag,
        }
    }
}

/// The reported figures: fractions in [0, 1] (MOTA may be negative) and integer counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Summary {
    #[serde(rename = "HOTA")]
    /// Higher Order Tracking Accuracy.
    pub hota: f64,
    #[serde(rename = "DetA")]
    /// Detection accuracy.
    pub det_a: f64,
    #[serde(rename = "AssA")]
    /// Association accuracy.
    pub ass_a: f64,
    #[serde(rename = "LocA")]
    /// Localization accuracy.
    pub loc_a: f64,
    #[serde(rename = "DetRe")]
    /// Detection recall.
    pub det_re: f64,
    #[serde(rename = "DetPr")]
    /// Detection precision.
    pub det_pr: f64,
    #[serde(rename = "AssRe")]
    /// Association recall.
    pub ass_re: f64,
    #[serde(rename = "AssPr")]
    /// Association precision.
    pub ass_pr: f64,
    #[serde(rename = "MOTA")]
    /// Multiple Object Tracking Accuracy.
    pub mota: f64,
    #[serde(rename = "MOTP")]
    /// Multiple Object Tracking Precision (mean IoU of matches).
    pub motp: f64,
    #[serde(rename = "IDF1")]
    /// Identity F1.
    pub idf1: f64,
    #[serde(rename = "IDP")]
    /// Identity precision.
    pub idp: f64,
    #[serde(rename = "IDR")]
    /// Identity recall.
    pub idr: f64,
    #[serde(rename = "IDSW")]
    /// Identity switches.
    pub idsw: u64,
    #[serde(rename = "FP")]
    /// False positives.
    pub fp: u64,
    #[serde(rename = "FN")]
    /// False negatives.
    pub fn_: u64,
    #[serde(rename = "MT")]
    /// Mostly tracked trajectories.
    pub mt: u64,
    #[serde(rename = "PT")]
    /// Partly tracked trajectories.
    pub pt: u64,
    #[serde(rename = "ML")]
    /// Mostly lost trajectories.
    pub ml: u64,
    #[serde(rename = "Frag")]
    /// Fragmentations.
    pub frag: u64,
}

impl Summary {
    /// Mean of several summaries (VisDrone's mean over classes): fractions averaged, counts
    /// summed.
    pub fn class_mean(items: &[Summary]) -> Summary {
        let n = items.len().max(1) as f64;
        let mut m = Summary::default();
        for s in items {
            m.hota += s.hota / n;
            m.det_a += s.det_a / n;
            m.ass_a += s.ass_a / n;
            m.loc_a += s.loc_a / n;
            m.det_re += s.det_re / n;
            m.det_pr += s.det_pr / n;
            m.ass_re += s.ass_re / n;
            m.ass_pr += s.ass_pr / n;
            m.mota += s.mota / n;
            m.motp += s.motp / n;
            m.idf1 += s.idf1 / n;
            m.idp += s.idp / n;
            m.idr += s.idr / n;
            m.idsw += s.idsw;
            m.fp += s.fp;
            m.fn_ += s.fn_;
            m.mt += s.mt;
            m.pt += s.pt;
            m.ml += s.ml;
            m.frag += s.frag;
        }
        m
    }
}
