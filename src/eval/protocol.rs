//! Which rows are evaluated: TrackEval's default (classes ignored, GT flag 0 dropped), its
//! MOTChallenge pedestrian rules (`mot17`), and the VisDrone-MOT toolkit's rules (`visdrone`).

use super::data::{build, distractor_matches, FramePrep};
use super::Stats;
use crate::detection::TrackRow;
use crate::geometry::BoxLTWH;
use crate::io::mot::GtBox;

/// Which boxes count and how classes are treated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Protocol {
    /// Classes ignored; GT rows with flag 0 dropped (a tracker box on one counts as FP).
    #[default]
    Default,
    /// MOTChallenge pedestrians: tracker boxes matched to distractor classes (2, 7, 8, 12)
    /// removed, then only pedestrian (class 1) GT with flag != 0 evaluated.
    Mot17,
    /// VisDrone-MOT: classes 1, 4, 5, 6, 9 evaluated separately; boxes inside ignored regions
    /// (class 0 and 11) dropped; counts summed over classes and sequences, as the toolkit's
    /// `evaluateTrackB.m` aggregates (results need their class column).
    Visdrone,
}

/// VisDrone-MOT's evaluated classes and their names.
pub const VISDRONE_CLASSES: [(i32, &str); 5] = [
    (1, "pedestrian"),
    (4, "car"),
    (5, "van"),
    (6, "truck"),
    (9, "bus"),
];

const MOT17_DISTRACTORS: [i32; 4] = [2, 7, 8, 12];

/// One sequence's statistics; for VisDrone also per class.
#[derive(Clone, Debug)]
pub struct SequenceResult {
    /// All classes together.
    pub stats: Stats,
    /// Per class (the VisDrone protocol), by class name.
    pub per_class: Vec<(&'static str, Stats)>,
}

fn by_frame<T>(rows: &[T], frame: impl Fn(&T) -> u32, frames: usize) -> Vec<Vec<&T>> {
    let mut out: Vec<Vec<&T>> = (0..frames).map(|_| Vec::new()).collect();
    for r in rows {
        let f = frame(r) as usize;
        if f >= 1 && f <= frames {
            out[f - 1].push(r);
        }
    }
    out
}

/// Share of `b`'s area covered by the region `r`.
fn covered(b: &BoxLTWH, r: &BoxLTWH) -> f64 {
    let iw = (b.right().min(r.right()) - b.left.max(r.left)).max(0.0);
    let ih = (b.bottom().min(r.bottom()) - b.top.max(r.top)).max(0.0);
    let a = b.area();
    if a > 0.0 {
        iw * ih / a
    } else {
        0.0
    }
}

/// Scores one sequence's results against its ground truth under `protocol`.
pub fn evaluate_sequence(
    name: &str,
    gt: &[GtBox],
    tracker: &[TrackRow],
    frames: usize,
    protocol: Protocol,
) -> Result<SequenceResult, super::data::InvalidData> {
    let gt_f = by_frame(gt, |g| g.frame, frames);
    let tr_f = by_frame(tracker, |r| r.frame, frames);
    match protocol {
        Protocol::Default => {
            let prep: Vec<FramePrep> = gt_f
                .iter()
                .zip(&tr_f)
                .map(|(g, t)| FramePrep {
                    gt: g.iter().copied().filter(|g| g.flag != 0).collect(),
                    tracker: t.clone(),
                })
                .collect();
            Ok(SequenceResult {
                stats: Stats::compute(&build(&prep, name)?),
                per_class: Vec::new(),
            })
        }
        Protocol::Mot17 => {
            let mut prep = Vec::with_capacity(frames);
            for (g, t) in gt_f.iter().zip(&tr_f) {
                let remove = distractor_matches(g, t, |x| MOT17_DISTRACTORS.contains(&x.class));
                let tracker = t
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !remove.contains(i))
                    .map(|(_, r)| *r)
                    .collect();
                prep.push(FramePrep {
                    gt: g
                        .iter()
                        .copied()
                        .filter(|g| g.flag != 0 && g.class == 1)
                        .collect(),
                    tracker,
                });
            }
            Ok(SequenceResult {
                stats: Stats::compute(&build(&prep, name)?),
                per_class: Vec::new(),
            })
        }
        Protocol::Visdrone => {
            if let Some(r) = tracker.iter().find(|r| r.class < 0) {
                return Err(super::data::InvalidData {
                    message: format!(
                        "{name}: track {} in frame {} has no class (-1): the VisDrone protocol \
                         scores per class (write results with their class column, `--visdrone`)",
                        r.id, r.frame
                    ),
                    in_ground_truth: false,
                });
            }
            let mut per_class = Vec::new();
            let mut total = Stats::default();
            for (class, cname) in VISDRONE_CLASSES {
                let mut prep = Vec::with_capacity(frames);
                for (g, t) in gt_f.iter().zip(&tr_f) {
                    let ignored: Vec<&BoxLTWH> = g
                        .iter()
                        .filter(|g| g.class == 0 || g.class == 11)
                        .map(|g| &g.bbox)
                        .collect();
                    let outside = |b: &BoxLTWH| ignored.iter().all(|r| covered(b, r) <= 0.5);
                    prep.push(FramePrep {
                        gt: g
                            .iter()
                            .copied()
                            .filter(|g| g.class == class && g.flag != 0 && outside(&g.bbox))
                            .collect(),
                        tracker: t
                            .iter()
                            .copied()
                            .filter(|r| r.class == class && outside(&r.bbox))
                            .collect(),
                    });
                }
                let s = Stats::compute(&build(&prep, &format!("{name} ({cname})"))?);
                total.add(&s);
                per_class.push((cname, s));
            }
            Ok(SequenceResult {
                stats: total,
                per_class,
            })
        }
    }
}
