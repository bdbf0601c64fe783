//! What `homview track` checks before tracking anything: the output folders writable and none
//! of them an input, result names plain and distinct, nothing overwritten without `--force`,
//! each sequence's detections located.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use homview::io::detections::DetFormat;
use homview::io::{Replace, Sequence};

use super::Args;

/// One sequence to track and where its results go.
pub(super) struct Job {
    pub(super) dir: PathBuf,
    pub(super) seq: Sequence,
    pub(super) file: String,
    /// The detections file (or YOLO folder) and its format.
    pub(super) det: (PathBuf, DetFormat),
    /// Outputs that existed before the run (replaced only with --force or --skip-existing).
    pub(super) existing: Vec<PathBuf>,
}

impl Job {
    /// How a write to `target` may treat a file already there: replaced with --force, or
    /// when it was there before the run and --skip-existing resumes; else the write fails if
    /// one appeared meanwhile (another run's results are never replaced silently).
    pub(super) fn replace(&self, a: &Args, target: &Path) -> Replace {
        if a.force || (a.skip_existing && self.existing.iter().any(|e| e == target)) {
            Replace::Yes
        } else {
            Replace::No
        }
    }
}

/// Fails unless `dir` can be created and written (checked before any tracking, so a bad
/// output path does not cost a run).
fn check_writable(dir: &Path, what: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{what} {}: cannot create it", dir.display()))?;
    let probe = homview::io::temp_path(&dir.join(".homview-probe"), "tmp");
    std::fs::write(&probe, b"")
        .with_context(|| format!("{what} {}: cannot write there", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The same file or folder (after following links), when both exist.
fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Where the detections of `seq` are and in which format (the library's one rule).
fn detections_of(a: &Args, seq: &Sequence, single: bool) -> Result<(PathBuf, DetFormat), String> {
    homview::run::input::locate_detections(seq, a.det.as_deref(), a.det_format, single)
}

/// The detections file `det` as a sequence without frames of `size` (width, height), named by
/// the file's stem, as many frames as its last detection's number.
fn frameless(a: &Args, det: &Path, size: (u32, u32)) -> anyhow::Result<Sequence> {
    if det.is_dir() {
        bail!(
            "--det {} is a folder: --size tracks one detections file without frames",
            det.display()
        );
    }
    let space = homview::io::detections::FrameSpace {
        frames: u32::MAX,
        width: size.0,
        height: size.1,
    };
    let read =
        homview::run::input::read_detections(det, a.det_format, space, a.classes.as_deref())?;
    let frames = read.rows.iter().map(|d| d.frame).max().unwrap_or(0) as usize;
    if frames == 0 {
        bail!(
            "--det {}: no detections, so no frames to track",
            det.display()
        );
    }
    // Named by the file, or by its sequence folder for a MOTChallenge `<seq>/det/det.txt`.
    let stem = |p: &Path| p.file_stem().map(|s| s.to_string_lossy().into_owned());
    let folder = det
        .parent()
        .filter(|p| p.file_name().is_some_and(|n| n == "det"));
    let name = match (
        stem(det).as_deref(),
        folder.and_then(Path::parent).and_then(stem),
    ) {
        (Some("det"), Some(seq)) => seq,
        (Some(s), _) => s.to_string(),
        (None, _) => "detections".into(),
    };
    let dir = det.parent().unwrap_or(Path::new("."));
    Ok(Sequence::frameless(&name, dir, size.0, size.1, frames))
}

/// Checks everything that can be checked before any tracking: the output folders writable and
/// none of them an input, results names plain and distinct, nothing overwritten without
/// `--force`. Sequences that do not open, or have no detections, are returned as failures (the
/// batch carries on without them).
pub(super) fn prepare(
    a: &Args,
    dirs: &[PathBuf],
) -> anyhow::Result<(Vec<Job>, Vec<String>, usize)> {
    if a.latency > 0 && !a.online {
        bail!(
            "--latency {} needs --online (offline runs look at the whole sequence already)",
            a.latency
        );
    }
    if a.out_dir.exists() && !a.out_dir.is_dir() {
        bail!(
            "--out-dir {}: exists and is not a folder",
            a.out_dir.display()
        );
    }
    check_writable(&a.out_dir, "--out-dir")?;
    if a.visdrone {
        check_writable(&a.out_dir.join("visdrone"), "--out-dir")?;
    }
    if let Some(r) = &a.render {
        check_writable(r, "--render")?;
    }
    let mut outputs = vec![("--out-dir", a.out_dir.clone())];
    if let Some(r) = &a.render {
        outputs.push(("--render", r.clone()));
    }
    for (what, out) in &outputs {
        for (input, p) in [("--det", &a.det), ("--embeddings", &a.embeddings)] {
            if let Some(p) = p.as_ref().filter(|p| p.is_dir() && same_path(p, out)) {
                bail!(
                    "{what} {} is the {input} folder {}: outputs would mix with (and could \
                     replace) the inputs; write them elsewhere",
                    out.display(),
                    p.display()
                );
            }
        }
    }
    // The sequences: each folder opened, or the detections alone (--size).
    let opened: Vec<(PathBuf, Result<Sequence, String>)> = match (a.size, a.det.as_deref()) {
        (Some(_), _) if !dirs.is_empty() => bail!(
            "--size is for detections without frames (--det FILE and no sequence); a sequence \
             folder brings its own frames, or its seqinfo.ini's imWidth and imHeight"
        ),
        (Some(size), Some(det)) => vec![(det.to_path_buf(), Ok(frameless(a, det, size)?))],
        _ => dirs
            .iter()
            .map(|d| (d.clone(), Sequence::open(d).map_err(|e| e.to_string())))
            .collect(),
    };
    if a.render.is_some() {
        if let Some((d, _)) = opened
            .iter()
            .find(|(_, s)| s.as_ref().is_ok_and(Sequence::is_frameless))
        {
            bail!(
                "--render draws on the frames, and {} has none (detections only)",
                d.display()
            );
        }
    }
    let single = opened.len() == 1;
    let mut jobs = Vec::new();
    let mut failures = Vec::new();
    let mut skipped = 0;
    let mut seen: std::collections::HashMap<String, PathBuf> = Default::default();
    for (dir, seq) in opened {
        let dir = &dir;
        let seq = match seq {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{}: {e}", dir.display()));
                continue;
            }
        };
        let file = homview::io::results_file_name(&seq.name)
            .map_err(|why| anyhow::anyhow!("{}: {why}", dir.display()))?;
        if let Some(first) = seen.insert(file.clone(), dir.clone()) {
            bail!(
                "{} and {} are both named {:?}: the second would overwrite the first's results",
                first.display(),
                dir.display(),
                seq.name
            );
        }
        let det = match detections_of(a, &seq, single) {
            Ok(d) => d,
            Err(why) => {
                failures.push(format!("{}: {why}", dir.display()));
                continue;
            }
        };
        let mut targets = vec![a.out_dir.join(&file)];
        if a.visdrone {
            targets.push(a.out_dir.join("visdrone").join(&file));
        }
        if let Some(r) = &a.render {
            targets.push(r.join(format!("{}.mp4", seq.name)));
        }
        let mut inputs = vec![det.0.clone()];
        inputs.extend(a.embeddings.clone());
        inputs.extend(seq.det_path.clone());
        for t in &targets {
            if let Some(i) = inputs.iter().find(|i| same_path(i, t)) {
                bail!(
                    "{}: the output {} is the input {}: refusing to overwrite an input",
                    dir.display(),
                    t.display(),
                    i.display()
                );
            }
        }
        // A sequence is done only when every output asked for is there (results without
        // their requested video are not).
        if targets.iter().all(|t| t.exists()) && a.skip_existing {
            skipped += 1;
            continue;
        }
        if let Some(t) = targets.iter().find(|t| t.exists()) {
            if !a.force && !a.skip_existing {
                bail!(
                    "{} exists (pass --force to replace results files, --skip-existing to keep them)",
                    t.display()
                );
            }
        }
        let existing = targets.into_iter().filter(|t| t.exists()).collect();
        jobs.push(Job {
            dir: dir.clone(),
            seq,
            file,
            det,
            existing,
        });
    }
    Ok((jobs, failures, skipped))
}
