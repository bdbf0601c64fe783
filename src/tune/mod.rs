//! `homview tune`: fitting the settings to a user's own labelled sequences. Each trial applies
//! values of the [`space`] to the base settings, tracks the tuning sequences (offline, or
//! online as a live run would) and scores them against their ground truth with the built-in
//! evaluation; the [`tpe`] sampler chooses the next trial from the finished ones, and a trial
//! clearly worse than the others after the first sequences is stopped (successive rungs of
//! sequences, the median rule). Every finished trial is appended to a journal, so an
//! interrupted search continues where it stopped.

pub mod space;
pub mod tpe;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::config::Config;
use crate::detection::Detection;
use crate::eval::{evaluate_sequence, Protocol, Summary};
use crate::gpu::Compute;
use crate::io::mot::GtBox;
use crate::io::{IoError, Sequence};
use crate::run::{track_detections, track_online};
use crate::track::TrackOptions;
use space::{Param, Value};

/// What a trial maximizes, the mean over sequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Objective {
    /// HOTA.
    #[default]
    Hota,
    /// IDF1.
    Idf1,
    /// MOTA.
    Mota,
}

impl Objective {
    /// The figure of `s`.
    pub fn of(&self, s: &Summary) -> f64 {
        match self {
            Objective::Hota => s.hota,
            Objective::Idf1 => s.idf1,
            Objective::Mota => s.mota,
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Hota => "HOTA",
            Objective::Idf1 => "IDF1",
            Objective::Mota => "MOTA",
        }
    }
}

/// One labelled sequence, read once for every trial.
pub struct LabelledSequence {
    /// The sequence.
    pub seq: Sequence,
    /// Its detections.
    pub detections: Vec<Detection>,
    /// Its ground truth.
    pub gt: Vec<GtBox>,
    /// How it is scored: TrackEval's default for MOTChallenge ground truth, the VisDrone
    /// toolkit's rules (classes, ignored regions) for VisDrone annotations.
    pub protocol: Protocol,
}

impl LabelledSequence {
    /// Opens the sequence folder `dir` with its detections and ground truth: the detections by
    /// the file path's input rule (`det`, `--det`: a file when `single`, else a folder of
    /// `<seq>.txt`; without it the sequence's `det/det.txt`), the ground truth from
    /// `gt/gt.txt` (MOTChallenge) or, for a VisDrone-MOT split (`sequences/<seq>/`), its
    /// `annotations/<seq>.txt`.
    pub fn open(
        dir: &Path,
        det: Option<&Path>,
        format: crate::io::detections::DetFormat,
        single: bool,
    ) -> crate::Result<Self> {
        let seq = Sequence::open(dir)?;
        let (det_path, det_format) =
            crate::run::input::locate_detections(&seq, det, format, single)
                .map_err(|e| IoError::invalid(dir, e))?;
        let space = crate::io::detections::FrameSpace {
            frames: seq.len() as u32,
            width: seq.width,
            height: seq.height,
        };
        let detections =
            crate::run::input::read_detections(&det_path, det_format, space, None)?.rows;
        let mot = dir.join("gt/gt.txt");
        let visdrone = dir
            .parent()
            .filter(|p| p.file_name().is_some_and(|n| n == "sequences"))
            .and_then(Path::parent)
            .map(|root| root.join("annotations").join(format!("{}.txt", seq.name)));
        let (gt, protocol) = if mot.is_file() {
            (
                crate::io::read_gt(&mot, Some(seq.len() as u32))?.rows,
                Protocol::Default,
            )
        } else if let Some(v) = visdrone.filter(|v| v.is_file()) {
            (
                crate::io::visdrone::read_annotations(&v)?.rows,
                Protocol::Visdrone,
            )
        } else {
            return Err(IoError::invalid(
                dir,
                "no ground truth (gt/gt.txt, or annotations/<seq>.txt beside sequences/): tune \
                 needs it",
            )
            .into());
        };
        Ok(Self {
            seq,
            detections,
            gt,
            protocol,
        })
    }
}

/// How trials are run.
#[derive(Clone, Debug)]
pub struct TuneSettings {
    /// What to maximize.
    pub objective: Objective,
    /// Trials in all (those of a resumed journal included).
    pub trials: usize,
    /// Sequences tracked at once within a trial.
    pub jobs: usize,
    /// Track online (no look-ahead), `latency` frames late.
    pub online: bool,
    /// Frames each frame is decided late, online.
    pub latency: usize,
    /// Seeds the sampler.
    pub seed: u64,
    /// Stop trials clearly worse than the others after the first sequences (the median rule).
    pub prune: bool,
}

/// One trial as the journal keeps it.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Trial {
    /// Its number, from 0.
    pub number: usize,
    /// The settings' names, in the order of `values`.
    pub names: Vec<String>,
    /// The values tried.
    pub values: Vec<Value>,
    /// The objective on each tuning sequence scored (in order; fewer when stopped early).
    pub scores: Vec<f64>,
    /// The mean of `scores`.
    pub objective: f64,
    /// Stopped early: clearly worse than the others on the first sequences, or not a valid
    /// combination of settings (see `invalid`).
    pub pruned: bool,
    /// Why the values are not valid settings together (a low score above the high one, ...):
    /// such a trial is not run and counts as the worst.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invalid: Option<String>,
}

/// The objective a trial of invalid settings counts as (below any metric).
pub const INVALID_OBJECTIVE: f64 = -1e9;

/// Tracks `s` with `config` and scores it.
pub fn score(
    compute: &Compute,
    config: &Config,
    s: &LabelledSequence,
    settings: &TuneSettings,
) -> crate::Result<Summary> {
    let opts = TrackOptions {
        latency: settings.latency,
        ..TrackOptions::from_config(config, Some(s.seq.frame_rate))
    };
    let dets = s.detections.clone();
    let (rows, _) = if settings.online {
        track_online(compute, &s.seq, dets, Vec::new(), &opts, &mut |_, _| {})?
    } else {
        track_detections(compute, &s.seq, dets, Vec::new(), &opts, &mut |_, _| {})?
    };
    let r = evaluate_sequence(&s.seq.name, &s.gt, &rows, s.seq.len(), s.protocol)
        .map_err(|e| crate::Error::Input(e.message))?;
    Ok(r.stats.summary())
}

/// Scores `config` on every sequence of `seqs`, `jobs` at a time; results in order.
pub fn score_all(
    compute: &Compute,
    config: &Config,
    seqs: &[&LabelledSequence],
    settings: &TuneSettings,
) -> crate::Result<Vec<Summary>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<crate::Result<Summary>>>> =
        std::sync::Mutex::new((0..seqs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..settings.jobs.clamp(1, seqs.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(seq) = seqs.get(k) else { break };
                let r = score(&compute.scoped(), config, seq, settings);
                results.lock().unwrap_or_else(|p| p.into_inner())[k] = Some(r);
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(crate::Error::Input("a sequence was not scored".into()))))
        .collect()
}

/// The journal of a search: one JSON line per finished trial, appended as trials end.
pub struct Journal {
    path: PathBuf,
}

impl Journal {
    /// The journal at `path`.
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
        }
    }

    /// The trials recorded so far (none when there is no file); each must be over `space`.
    pub fn read(&self, space: &[Param]) -> crate::Result<Vec<Trial>> {
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(IoError::file(&self.path, e).into()),
        };
        let names: Vec<&str> = space.iter().map(|p| p.name.as_str()).collect();
        let mut out = Vec::new();
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let t: Trial = serde_json::from_str(line).map_err(|e| {
                IoError::invalid(
                    &self.path,
                    format!("line {}: not a trial record ({e})", i + 1),
                )
            })?;
            if t.names != names {
                return Err(IoError::invalid(
                    &self.path,
                    format!(
                        "line {}: a trial over {:?}, but this search is over {names:?}",
                        i + 1,
                        t.names
                    ),
                )
                .into());
            }
            if t.values.len() != space.len() {
                return Err(IoError::invalid(
                    &self.path,
                    format!(
                        "line {}: {} values for {} settings",
                        i + 1,
                        t.values.len(),
                        space.len()
                    ),
                )
                .into());
            }
            if let Some(why) = space.iter().zip(&t.values).find_map(|(p, v)| p.refuse(v)) {
                return Err(IoError::invalid(
                    &self.path,
                    format!("line {}: {why} (a journal of another search?)", i + 1),
                )
                .into());
            }
            if !(t.objective.is_finite() || t.pruned) || t.scores.iter().any(|s| !s.is_finite()) {
                return Err(IoError::invalid(
                    &self.path,
                    format!("line {}: an objective or score that is not a number", i + 1),
                )
                .into());
            }
            out.push(t);
        }
        Ok(out)
    }

    /// Appends one trial (flushed, so a stopped search keeps it).
    pub fn append(&self, t: &Trial) -> crate::Result<()> {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(|e| IoError::file(&self.path, e))?;
        let line = serde_json::to_string(t).map_err(|e| crate::Error::Input(e.to_string()))?;
        writeln!(f, "{line}")
            .and_then(|()| f.sync_data())
            .map_err(|e| IoError::file(&self.path, e))?;
        Ok(())
    }
}

/// How many of `n` sequences each rung scores before the median rule looks: a third, two
/// thirds, all (fewer rungs with fewer sequences).
fn rungs(n: usize) -> Vec<usize> {
    let r = n.min(3);
    let mut out: Vec<usize> = (1..=r).map(|k| (n * k).div_ceil(r)).collect();
    out.dedup();
    out
}

/// Earlier trials a rung needs before the median rule stops anything (Optuna's
/// `MedianPruner` default).
const PRUNE_AFTER: usize = 5;

/// Whether a trial with `scores` on the first `upto` sequences is below the median of the
/// earlier trials that were scored on as many (at least [`PRUNE_AFTER`] of them).
fn below_median(scores: &[f64], upto: usize, earlier: &[Trial]) -> bool {
    let mut means: Vec<f64> = earlier
        .iter()
        .filter(|t| t.scores.len() >= upto)
        .map(|t| t.scores[..upto].iter().sum::<f64>() / upto as f64)
        .collect();
    if means.len() < PRUNE_AFTER {
        return false;
    }
    means.sort_by(f64::total_cmp);
    let median = means[means.len() / 2];
    scores[..upto].iter().sum::<f64>() / (upto as f64) < median
}

/// Runs trials until `settings.trials` are recorded (counting `journal`'s) or `stop` is set,
/// each appended to the journal as it ends; `first` are values to try before the sampler's
/// (the base settings, the defaults). `on_trial` sees each finished trial. Returns every trial.
#[allow(clippy::too_many_arguments)]
pub fn search(
    compute: &Compute,
    base: &Config,
    space: &[Param],
    seqs: &[LabelledSequence],
    settings: &TuneSettings,
    journal: &Journal,
    first: &[Vec<Value>],
    stop: &AtomicBool,
    on_trial: &mut dyn FnMut(&Trial),
) -> crate::Result<Vec<Trial>> {
    let mut trials = journal.read(space)?;
    let mut rng = tpe::Rng::new(settings.seed ^ trials.len() as u64);
    let names: Vec<String> = space.iter().map(|p| p.name.clone()).collect();
    let rung_sizes = rungs(seqs.len());
    while trials.len() < settings.trials && !stop.load(Ordering::SeqCst) {
        let number = trials.len();
        let values = match first.get(number) {
            Some(v) => v.clone(),
            None => {
                let done: Vec<(Vec<Value>, f64)> = trials
                    .iter()
                    .map(|t| (t.values.clone(), t.objective))
                    .collect();
                tpe::suggest(space, &done, &mut rng)
            }
        };
        let config = match space::apply(base, space, &values) {
            Ok(c) => c,
            Err(e) => {
                let t = Trial {
                    number,
                    names: names.clone(),
                    values,
                    scores: Vec::new(),
                    objective: INVALID_OBJECTIVE,
                    pruned: true,
                    invalid: Some(e.to_string()),
                };
                journal.append(&t)?;
                on_trial(&t);
                trials.push(t);
                continue;
            }
        };
        let mut scores = Vec::new();
        let mut pruned = false;
        let mut from = 0;
        for (k, &upto) in rung_sizes.iter().enumerate() {
            let part: Vec<&LabelledSequence> = seqs[from..upto].iter().collect();
            for s in score_all(compute, &config, &part, settings)? {
                scores.push(settings.objective.of(&s));
            }
            from = upto;
            if settings.prune && k + 1 < rung_sizes.len() && below_median(&scores, upto, &trials) {
                pruned = true;
                break;
            }
            if stop.load(Ordering::SeqCst) {
                break;
            }
        }
        if stop.load(Ordering::SeqCst) && !pruned && scores.len() < seqs.len() {
            // Interrupted mid-trial: not recorded, it runs again on --resume.
            break;
        }
        let objective = scores.iter().sum::<f64>() / scores.len().max(1) as f64;
        let t = Trial {
            number,
            names: names.clone(),
            values,
            scores,
            objective,
            pruned,
            invalid: None,
        };
        journal.append(&t)?;
        on_trial(&t);
        trials.push(t);
    }
    Ok(trials)
}

/// The best trial scored on every sequence (the highest objective; the earliest on ties).
pub fn best(trials: &[Trial]) -> Option<&Trial> {
    trials
        .iter()
        .filter(|t| !t.pruned)
        .fold(None, |b: Option<&Trial>, t| match b {
            Some(b) if b.objective >= t.objective => Some(b),
            _ => Some(t),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rungs_and_the_median_rule() {
        assert_eq!(rungs(1), vec![1]);
        assert_eq!(rungs(2), vec![1, 2]);
        assert_eq!(rungs(6), vec![2, 4, 6]);
        assert_eq!(rungs(7), vec![3, 5, 7]);
        let t = |s: Vec<f64>| Trial {
            number: 0,
            names: vec![],
            values: vec![],
            objective: 0.0,
            scores: s,
            pruned: false,
            invalid: None,
        };
        let earlier = vec![
            t(vec![0.5, 0.6]),
            t(vec![0.7, 0.7]),
            t(vec![0.6, 0.9]),
            t(vec![0.55, 0.1]),
            t(vec![0.65, 0.2]),
        ];
        // First-sequence scores 0.5 0.55 0.6 0.65 0.7: median 0.6.
        assert!(below_median(&[0.58, 0.5], 1, &earlier));
        assert!(!below_median(&[0.61, 0.5], 1, &earlier));
        assert!(!below_median(&[0.1], 1, &earlier[..4]), "too few to judge");
    }
}
