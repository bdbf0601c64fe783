//! `homview track`: tracks each sequence (or every sequence of a dataset root) and writes
//! `OUT_DIR/<seq>.txt`. A batch carries on past a failed sequence and exits non-zero at the end.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};
use homview::io::detections::{read_any, DetFormat, FrameSpace};
use homview::io::Sequence;
use homview::track::TrackOptions;

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Sequence folders or dataset roots (a MOTChallenge split, a VisDrone-MOT split with
    /// sequences/<seq>/, a UAVDT root with <seq>/ folders); every sequence inside is tracked.
    #[arg(required = true)]
    seq_dirs: Vec<PathBuf>,
    /// Where <seq>.txt results are written.
    #[arg(long)]
    out_dir: PathBuf,
    /// Detections: a file (one sequence) or a folder with <seq>.txt, <seq>.json or <seq>/
    /// (YOLO) per sequence. Default: each sequence's det/det.txt.
    #[arg(long)]
    det: Option<PathBuf>,
    /// Layout of the detections (auto sniffs it and says what it chose).
    #[arg(long, value_enum, default_value_t = DetFormat::Auto)]
    det_format: DetFormat,
    /// Keep only detections of these classes, e.g. --classes 1,4,5.
    #[arg(long, value_delimiter = ',')]
    classes: Option<Vec<i32>>,
    /// Key-frame interval (the same as --set fhe.h=N).
    #[arg(long)]
    h: Option<usize>,
    /// Plain IoU association, no homographies (like ByteTrack); VCIL stays as configured.
    #[arg(long)]
    no_hmf: bool,
    /// The paper's "w/o FHE": frames between key frames take the time-interpolated key
    /// homography.
    #[arg(long)]
    no_fhe: bool,
    /// Settings from a TOML file (any subset; `homview config` prints them all).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one setting, e.g. --set fhe.h=20 or --set track.high_score=0.6 (a bare name
    /// is a [track] setting); repeatable.
    #[arg(long = "set")]
    sets: Vec<String>,
    /// Also write VisDrone-format results (with the class column) to OUT_DIR/visdrone/<seq>.txt.
    #[arg(long)]
    visdrone: bool,
    /// Turn VCIL (view-centric appearance) off.
    #[arg(long)]
    no_vcil: bool,
    /// External embeddings from your own ReID model, replacing the built-in descriptor: a file
    /// (one sequence) or a folder of <seq>.txt, lines `frame,left,top,width,height,v1,...,vD`.
    #[arg(long)]
    embeddings: Option<PathBuf>,
    /// Replace results files that already exist (without it, existing results are an error).
    #[arg(long)]
    force: bool,
    /// Leave sequences whose results exist alone (resume a batch).
    #[arg(long, conflicts_with = "force")]
    skip_existing: bool,
    /// The live path: exactly what `Tracker::step` gives frame by frame (online FHE, no
    /// look-ahead, no gap filling).
    #[arg(long)]
    online: bool,
    /// Sequences tracked at once (default: the cores, fewer when their frames would take more
    /// than 4 GiB); the results are the same as one at a time.
    #[arg(long)]
    jobs: Option<usize>,
    /// Also draw each result: OUT/<seq>.mp4 with ids, classes and ground-fixed trails.
    #[arg(long)]
    render: Option<PathBuf>,
    /// Track only shard I of N (0-based), every N-th sequence by name. Default: from
    /// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX with
    /// HOMVIEW_SHARD_COUNT (Kubernetes Indexed Job), else all.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected I/N such as 0/4, got {s:?}"))?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("bad shard index in {s:?}"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("bad shard count in {s:?}"))?,
    );
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 <= I < N"));
    }
    Ok((i, n))
}

/// The shard from the environment of an array job, if any.
fn shard_from_env() -> anyhow::Result<Option<(usize, usize)>> {
    let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    let num = |k: &str, v: String| -> anyhow::Result<usize> {
        v.trim()
            .parse()
            .with_context(|| format!("{k}={v:?} is not a whole number"))
    };
    if let (Some(id), Some(count)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT")) {
        let min = match var("SLURM_ARRAY_TASK_MIN") {
            Some(m) => num("SLURM_ARRAY_TASK_MIN", m)?,
            None => 0,
        };
        let (id, count) = (
            num("SLURM_ARRAY_TASK_ID", id)?,
            num("SLURM_ARRAY_TASK_COUNT", count)?,
        );
        let i = id.checked_sub(min).filter(|&i| i < count);
        let i = i.with_context(|| format!("SLURM array task {id} outside {min}..{min}+{count}"))?;
        return Ok(Some((i, count)));
    }
    if let Some(idx) = var("JOB_COMPLETION_INDEX") {
        let count = var("HOMVIEW_SHARD_COUNT").context(
            "JOB_COMPLETION_INDEX is set: set HOMVIEW_SHARD_COUNT to the job's completions",
        )?;
        let (i, n) = (
            num("JOB_COMPLETION_INDEX", idx)?,
            num("HOMVIEW_SHARD_COUNT", count)?,
        );
        anyhow::ensure!(n > 0 && i < n, "JOB_COMPLETION_INDEX {i} outside 0..{n}");
        return Ok(Some((i, n)));
    }
    Ok(None)
}

/// One sequence to track and where its results go.
struct Job {
    dir: PathBuf,
    seq: Sequence,
    file: String,
}

/// Checks everything that can be checked before any tracking: the output folder, results
/// names plain and distinct, nothing overwritten without `--force`. Sequences that do not open
/// are returned as failures (the batch carries on without them).
fn prepare(a: &Args, dirs: &[PathBuf]) -> anyhow::Result<(Vec<Job>, Vec<String>, usize)> {
    if a.out_dir.exists() && !a.out_dir.is_dir() {
        bail!(
            "--out-dir {}: exists and is not a folder",
            a.out_dir.display()
        );
    }
    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("--out-dir {}: cannot create it", a.out_dir.display()))?;
    let mut jobs = Vec::new();
    let mut failures = Vec::new();
    let mut skipped = 0;
    let mut seen: std::collections::HashMap<String, PathBuf> = Default::default();
    for dir in dirs {
        let seq = match Sequence::open(dir) {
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
        let mut targets = vec![a.out_dir.join(&file)];
        if a.visdrone {
            targets.push(a.out_dir.join("visdrone").join(&file));
        }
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
        jobs.push(Job {
            dir: dir.clone(),
            seq,
            file,
        });
    }
    Ok((jobs, failures, skipped))
}

/// The detections file or folder of `seq` under `--det`, if one is there.
fn detections_path(det: &Path, seq: &Sequence, single: bool) -> Option<PathBuf> {
    if det.is_file() {
        return single.then(|| det.to_path_buf());
    }
    let candidates = [
        det.join(format!("{}.txt", seq.name)),
        det.join(format!("{}.json", seq.name)),
        det.join(&seq.name),
    ];
    candidates
        .into_iter()
        .find(|p| p.exists())
        .or_else(|| single.then(|| det.to_path_buf()))
}

/// Tracks one job; returns the line to print.
fn track_one(
    compute: &homview::gpu::Compute,
    a: &Args,
    opts: &TrackOptions,
    job: &Job,
    single: bool,
    label: &str,
    show_progress: bool,
) -> anyhow::Result<String> {
    let seq = &job.seq;
    let mut opts = opts.clone();
    opts.tracker = opts.tracker.for_frame_rate(seq.frame_rate);
    if let Some(e) = &a.embeddings {
        let file = if e.is_dir() {
            e.join(format!("{}.txt", seq.name))
        } else {
            e.clone()
        };
        opts.embeddings = Some(std::sync::Arc::new(
            homview::appearance::embeddings::Embeddings::read(&file)?,
        ));
    }
    let space = FrameSpace {
        frames: seq.len() as u32,
        width: seq.width,
        height: seq.height,
    };
    let (path, format) = match &a.det {
        Some(det) => (
            detections_path(det, seq, single).with_context(|| {
                format!(
                    "--det {}: no {1}.txt, {1}.json or {1}/ for this sequence",
                    det.display(),
                    seq.name
                )
            })?,
            a.det_format,
        ),
        None => (
            seq.det_path.clone().with_context(|| {
                format!(
                    "{}: no det/det.txt (give detections with --det)",
                    job.dir.display()
                )
            })?,
            if a.det_format == DetFormat::Auto {
                DetFormat::Mot
            } else {
                a.det_format
            },
        ),
    };
    let (rows, chosen) = read_any(&path, format, space, a.classes.as_deref())?;
    if a.det_format == DetFormat::Auto && a.det.is_some() {
        eprintln!(
            "homview: {}: detections read as {}",
            path.display(),
            chosen.name()
        );
    }
    let notes = rows.report(&path);
    let bar = if show_progress {
        super::progress_bar(seq.len(), format!("{label} track {}", seq.name))
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut progress = |done: usize, _: usize| bar.set_position(done as u64);
    let (rows, s) = if a.online {
        homview::track::track_online(compute, seq, rows.rows, notes, &opts, &mut progress)?
    } else {
        homview::track::track_detections(compute, seq, rows.rows, notes, &opts, &mut progress)?
    };
    bar.finish_and_clear();
    for note in &s.input_notes {
        eprintln!("homview: warning: {note}");
    }
    let out = a.out_dir.join(&job.file);
    homview::io::write_mot_results(&out, &rows)?;
    if a.visdrone {
        homview::io::write_visdrone_results(&a.out_dir.join("visdrone").join(&job.file), &rows)?;
    }
    if let Some(dir) = &a.render {
        let video = dir.join(format!("{}.mp4", seq.name));
        homview::render::render_sequence(seq, &rows, &s.homographies, 30, &video)?;
    }
    Ok(format!(
        "{label} {}: {} frames in {:.2} s ({:.1} fps, decoding included), {} tracks, {} homography fallbacks; ms/frame: decode wait {:.2}, homography {:.2}, appearance {:.2}, hmf {:.2}, assign {:.2} -> {}",
        seq.name, s.frames, s.seconds, s.fps(), s.tracks, s.fallbacks, s.ms_decode, s.ms_homography, s.ms_appearance, s.ms_hmf, s.ms_assign, out.display()
    ))
}

/// How many sequences to track at once: `--jobs`, else the cores, fewer when that many
/// sequences' frames in flight (about 16 frames each) would pass 4 GiB.
fn worker_count(a: &Args, jobs: &[Job]) -> usize {
    let frame_bytes = jobs
        .iter()
        .map(|j| j.seq.width as usize * j.seq.height as usize * 4)
        .max()
        .unwrap_or(1);
    let by_memory = ((4usize << 30) / (16 * frame_bytes).max(1)).max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    a.jobs
        .unwrap_or(cores.min(by_memory))
        .clamp(1, jobs.len().max(1))
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let mut config = match &a.config {
        Some(p) => homview::Config::from_toml_file(p)?,
        None => homview::Config::default(),
    };
    config = config.with_overrides(&a.sets)?;
    if let Some(h) = a.h {
        config.fhe.h = h;
    }
    if config.fhe.h == 0 {
        bail!("the key-frame interval (--h, fhe.h) must be at least 1");
    }
    if a.no_hmf {
        config.track.hmf = false;
    }
    if a.no_vcil {
        config.track.vcil = false;
    }
    // Every sequence of every root, sorted within each root; then this machine's shard.
    let mut dirs = Vec::new();
    for p in &a.seq_dirs {
        let (layout, seqs) = homview::io::dataset::expand(p)?;
        if layout != homview::io::dataset::Layout::Sequence {
            eprintln!(
                "homview: {}: {} with {} sequences",
                p.display(),
                layout.name(),
                seqs.len()
            );
        }
        dirs.extend(seqs);
    }
    let shard = match a.shard {
        Some(s) => Some(s),
        None => shard_from_env()?,
    };
    if let Some((i, n)) = shard {
        dirs = homview::io::dataset::shard(&dirs, i, n);
        eprintln!("homview: shard {i}/{n}: {} sequences", dirs.len());
    }
    let (jobs, mut failures, skipped) = prepare(&a, &dirs)?;
    if skipped > 0 {
        eprintln!("homview: {skipped} sequences already have results (--skip-existing)");
    }
    let compute = choice.open()?;
    let opts = TrackOptions {
        tracker: config.track.clone(),
        fhe: config.fhe_config(),
        use_fhe: !a.no_fhe,
        embeddings: None,
    };
    let single = jobs.len() == 1 && dirs.len() == 1;
    let mut totals = (0usize, 0f64);
    let started = std::time::Instant::now();
    let workers = worker_count(&a, &jobs);
    // Each worker takes the next sequence; lines are printed as sequences finish.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::Mutex::new((Vec::<String>::new(), 0usize));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(job) = jobs.get(k) else {
                    return;
                };
                let label = format!("[{}/{}]", k + 1, jobs.len());
                let r = track_one(&compute, &a, &opts, job, single, &label, workers == 1);
                let mut d = done.lock().unwrap_or_else(|p| p.into_inner());
                match r {
                    Ok(line) => {
                        println!("{line}");
                        d.1 += job.seq.len();
                    }
                    Err(e) => {
                        eprintln!("homview: error: {}: {e:#}", job.dir.display());
                        d.0.push(format!("{}: {e:#}", job.dir.display()));
                    }
                }
            });
        }
    });
    let (failed, frames) = done.into_inner().unwrap_or_else(|p| p.into_inner());
    failures.extend(failed);
    totals.0 = frames;
    totals.1 = started.elapsed().as_secs_f64();
    if jobs.len() > 1 {
        println!(
            "all: {} frames in {:.2} s ({:.1} fps)",
            totals.0,
            totals.1,
            totals.0 as f64 / totals.1.max(1e-9)
        );
    }
    if failures.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!(
        "homview: {} of {} sequences failed:",
        failures.len(),
        dirs.len()
    );
    for f in &failures {
        eprintln!("  {f}");
    }
    Ok(ExitCode::FAILURE)
}
