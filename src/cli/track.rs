//! `homview track`: tracks each sequence (or every sequence of a dataset root) and writes
//! `OUT_DIR/<seq>.txt`. A batch carries on past a failed sequence and exits non-zero at the end.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use homview::io::det_stream::is_stream;
use homview::io::detections::DetFormat;
use homview::render::ClassNames;
use homview::run::job::{track_to_file, TrackJob};
use homview::track::TrackOptions;

use super::ComputeChoice;

mod prepare;
use homview::run::profile::{Profile, SequenceProfile};
use prepare::{prepare, Job};
use std::collections::BTreeMap;

#[derive(clap::Args)]
pub struct Args {
    /// Video files (.mp4, .mkv, .avi, .mov, .webm, ..., read with ffmpeg; detections with
    /// --det), sequence folders or dataset roots (a MOTChallenge split, a VisDrone-MOT split with
    /// sequences/<seq>/, a UAVDT root with <seq>/ folders); every sequence inside is tracked.
    /// Or live sources, tracked as they arrive, all at once: rtsp://, udp://, tcp://,
    /// http(s)://, srt:// URLs, a V4L2 device (/dev/video0), or - (a stream on standard input);
    /// stream k's results go to OUT_DIR/stream<k>.txt, flushed frame by frame.
    #[arg(required_unless_present = "size")]
    seq_dirs: Vec<PathBuf>,
    /// Where <seq>.txt results are written (live sources: - writes one stream's rows to
    /// standard output).
    #[arg(long)]
    out_dir: PathBuf,
    /// Live sources: how each frame's rows are written (mot lines, or jsonl: one JSON object
    /// per frame with its tracks).
    #[arg(long, value_enum, default_value_t = super::live::OutFormat::Mot)]
    out_format: super::live::OutFormat,
    /// Live sources: after a source drops, keep reopening it for this many seconds without a
    /// frame (tracks coast meanwhile), then end the stream cleanly.
    #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
    reconnect: f64,
    /// Live sources: when more than N frames wait to be tracked, drop the oldest (counted on
    /// stderr and in the profile). Default: never drop.
    #[arg(long, value_name = "N")]
    max_lag: Option<usize>,
    /// Detections: a file (one sequence) or a folder with <seq>.txt, <seq>.json or <seq>/
    /// (YOLO) per sequence. Default: each sequence's det/det.txt. For a live source also a
    /// detector's stream: JSON lines {"frame": N, "detections": [[x1, y1, x2, y2, score,
    /// class], ...]} on `-` (stdin), a FIFO, tcp://HOST:PORT[?listen] or udp://HOST:PORT.
    #[arg(long)]
    det: Option<PathBuf>,
    /// Streamed detections: how long (ms) a frame waits for its line, at most 600000 (ten
    /// minutes); a frame whose line does not come in time is tracked with none and counted.
    #[arg(long, value_name = "MS", default_value_t = 1000,
          value_parser = clap::value_parser!(u64).range(0..=600_000))]
    det_wait: u64,
    /// Layout of the detections (auto sniffs it and says what it chose).
    #[arg(long, value_enum, default_value_t = DetFormat::Auto)]
    det_format: DetFormat,
    /// Detections without frames: with --det FILE and no sequence, track the detections alone
    /// as frames of this size (WIDTH x HEIGHT pixels, e.g. 1920x1080), as many frames as the
    /// last detection's number; the camera motion comes from the boxes, and there is no
    /// built-in appearance. (A sequence folder whose seqinfo.ini names an image folder that is
    /// absent is tracked the same way, at the ini's imWidth x imHeight.)
    #[arg(long, value_name = "WxH", value_parser = parse_size, requires = "det")]
    size: Option<(u32, u32)>,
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
    /// Override one setting, e.g. --set fhe.h=20, --set track.high_score=0.6 or --set
    /// birth=fixed (a bare name is a [track] setting; a bare word a string); repeatable.
    #[arg(long = "set")]
    sets: Vec<String>,
    /// Also write VisDrone-format results (with the class column) to OUT_DIR/visdrone/<seq>.txt.
    #[arg(long)]
    visdrone: bool,
    /// Turn VCIL (view-centric appearance) off.
    #[arg(long)]
    no_vcil: bool,
    /// Report the detections' boxes (coasted boxes predicted, gaps interpolated) instead of
    /// the filtered / smoothed ones (`track.filtered_boxes=false`).
    #[arg(long)]
    raw_boxes: bool,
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
    /// With --online: decide each frame N frames late (a track missed and found again within
    /// N frames is filled in by interpolation instead of its prediction); 0 is the live path.
    #[arg(long, default_value_t = 0, value_name = "N")]
    latency: usize,
    /// Sequences tracked at once (default: the cores, fewer when their frames would take more
    /// than 4 GiB); the results are the same as one at a time.
    #[arg(long)]
    jobs: Option<usize>,
    /// Also draw each result: OUT/<seq>.mp4 with ids, classes and ground-fixed trails.
    #[arg(long)]
    render: Option<PathBuf>,
    /// How --render names classes: coco (a COCO-trained detector, 0-based), visdrone, numbers,
    /// or a file (one name per line, or ultralytics' data.yaml). Default: VisDrone's names for
    /// VisDrone and UAVDT detections, else the numbers.
    #[arg(long)]
    class_names: Option<String>,
    /// Track only shard I of N (0-based), every N-th sequence by name. Default: from
    /// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX with
    /// HOMVIEW_SHARD_COUNT (Kubernetes Indexed Job), else all.
    #[arg(long, value_parser = super::shard::parse_shard)]
    shard: Option<(usize, usize)>,
    /// Write what the run cost to this JSON file: per sequence and for the process, wall time,
    /// ms per frame per stage and, on the GPU path, the engine's counters (pipelines compiled,
    /// submissions, readbacks, bytes uploaded and read back).
    #[arg(long)]
    profile: Option<PathBuf>,
}

/// `WIDTHxHEIGHT` (both at least 1).
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WIDTHxHEIGHT in pixels, e.g. 1920x1080, got {s:?}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    match (w.trim().parse::<u32>(), h.trim().parse::<u32>()) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(bad()),
    }
}

/// The tracking options the arguments and settings give (file and live runs alike).
fn track_options(a: &Args, config: &homview::Config) -> TrackOptions {
    TrackOptions {
        use_fhe: !a.no_fhe,
        latency: a.latency,
        ..TrackOptions::from_config(config, None)
    }
}

/// Live sources: every input must be one; tracked online whatever the flags say.
fn run_live(
    choice: &ComputeChoice,
    a: &Args,
    config: &homview::Config,
) -> anyhow::Result<ExitCode> {
    if let Some(p) = a
        .seq_dirs
        .iter()
        .find(|p| !p.to_str().is_some_and(homview::io::live::is_live))
    {
        bail!(
            "{}: live sources and files cannot be tracked in one run (track the files separately)",
            p.display()
        );
    }
    // What a live run cannot do is refused by name, never ignored.
    let given = [a.visdrone, a.shard.is_some(), a.skip_existing];
    super::live::refuse_file_only(given)?;
    if !a.online {
        eprintln!("homview: live sources have no end: tracking online, as with --online");
    }
    let compute = choice.open()?;
    let opts = track_options(a, config);
    let live = super::live::LiveArgs {
        inputs: a
            .seq_dirs
            .iter()
            .map(|p| p.to_string_lossy().into_owned())
            .collect(),
        out_dir: a.out_dir.clone(),
        det: a.det.clone(),
        det_wait_ms: a.det_wait,
        classes: a.classes.clone(),
        det_format: a.det_format,
        embeddings: a.embeddings.clone(),
        format: a.out_format,
        reconnect: a.reconnect,
        max_lag: a.max_lag,
        force: a.force,
        profile: a.profile.clone(),
        render: a.render.clone(),
        class_names: a
            .class_names
            .as_deref()
            .map(ClassNames::parse)
            .transpose()?
            .unwrap_or(ClassNames::Numbers),
    };
    super::live::run(&compute, &opts, &live)
}

/// How long a frame's GPU work waits for other sequences' to share a submission.
pub const GATHER_WINDOW: std::time::Duration = std::time::Duration::from_micros(500);

/// "1 sequence", "3 sequences".
fn sequences(n: usize) -> String {
    if n == 1 {
        "1 sequence".into()
    } else {
        format!("{n} sequences")
    }
}

/// Tracks one job through the library's [`homview::run::job::track_to_file`], then writes
/// what only the command line adds (VisDrone results, rendering); returns the line to print
/// and the sequence's profile.
fn track_one(
    compute: &homview::gpu::Compute,
    a: &Args,
    opts: &TrackOptions,
    job: &Job,
    names: Option<&ClassNames>,
    label: &str,
    show_progress: bool,
) -> anyhow::Result<(String, SequenceProfile)> {
    let seq = &job.seq;
    let mut opts = opts.clone();
    if let Some(e) = &a.embeddings {
        opts.embeddings = Some(std::sync::Arc::new(homview::run::input::read_embeddings(
            e, &seq.name,
        )?));
    }
    let bar = if show_progress {
        super::progress_bar(seq.len(), format!("{label} track {}", seq.name))
    } else {
        indicatif::ProgressBar::hidden()
    };
    let out = a.out_dir.join(&job.file);
    let spec = TrackJob {
        seq,
        detections: job.det.clone(),
        classes: a.classes.as_deref(),
        out: out.clone(),
        replace: job.replace(a, &out),
        online: a.online,
    };
    let mut progress = |done: usize, _: usize| bar.set_position(done as u64);
    let done = track_to_file(compute, &spec, &opts, &mut progress);
    bar.finish_and_clear();
    let done = done?;
    for note in &done.notes {
        eprintln!("homview: {note}");
    }
    let (rows, s) = (&done.rows, &done.summary);
    for note in &s.input_notes {
        eprintln!("homview: warning: {note}");
    }
    if a.visdrone {
        let vd = a.out_dir.join("visdrone").join(&job.file);
        homview::io::write_visdrone_results_as(&vd, rows, job.replace(a, &vd))?;
    }
    let mut rendered = String::new();
    if let Some(dir) = &a.render {
        let video = dir.join(format!("{}.mp4", seq.name));
        // The data's own convention unless --class-names says otherwise.
        let names = match names {
            Some(n) => n.clone(),
            None if matches!(done.format, DetFormat::Visdrone | DetFormat::Uavdt) => {
                ClassNames::Visdrone
            }
            None => ClassNames::Numbers,
        };
        homview::render::render_sequence(seq, rows, &s.homographies, 30, &names, &video)?;
        rendered = format!(", rendered -> {}", video.display());
    }
    let duplicates = s.duplicates_left_out.map_or(String::new(), |share| {
        format!(
            "; duplicate detections left out (the detector nests {:.1}% of its boxes)",
            100.0 * share
        )
    });
    let shifted = s.shifted_copies_held_back.map_or(String::new(), |share| {
        format!(
            "; births beside matched boxes held back ({:.1}% of its boxes have a shifted copy)",
            100.0 * share
        )
    });
    let births = s.births_raised_to.map_or(String::new(), |t| {
        format!("; births from score {t:.2} (calibrated to the detector)")
    });
    let coasting = s.coasting_cut_to.map_or(String::new(), |a| {
        format!("; coasting cut to {a} frames (its boxes missed the tracks found again)")
    });
    let gaps = s.gaps_cut_to.map_or(String::new(), |g| {
        format!("; gaps filled up to {g} frames (the interpolation missed beyond)")
    });
    let line = format!(
        "{label} {}: {} frames in {:.2} s ({:.1} fps, decoding included), {} tracks, {} homography fallbacks, {} from boxes; ms/frame: decode wait {:.2}, homography {:.2}, boxes {:.2}, appearance {:.2}, hmf {:.2}, assign {:.2}{duplicates}{shifted}{births}{coasting}{gaps} -> {}{rendered}",
        seq.name, s.frames, s.seconds, s.fps(), s.tracks, s.fallbacks, s.from_boxes, s.ms_decode, s.ms_homography, s.ms_boxes, s.ms_appearance, s.ms_hmf, s.ms_assign, out.display()
    );
    Ok((line, done.profile))
}

/// The jobs' indices, the most work first: the pixels to decode (frames x width x height),
/// then the size of the detections file (all that a sequence without frames has); ties keep
/// the order given.
fn largest_first(jobs: &[Job]) -> Vec<usize> {
    let work = |j: &Job| {
        let pixels = if j.seq.frameless.is_some() {
            0
        } else {
            j.seq.len() as u64 * u64::from(j.seq.width) * u64::from(j.seq.height)
        };
        let det_bytes = std::fs::metadata(&j.det.0).map_or(0, |m| m.len());
        (pixels, det_bytes)
    };
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(work(&jobs[k])));
    order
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
    if a.raw_boxes {
        config.track.filtered_boxes = false;
    }
    let live: Vec<&PathBuf> = a
        .seq_dirs
        .iter()
        .filter(|p| p.to_str().is_some_and(homview::io::live::is_live))
        .collect();
    if !live.is_empty() {
        return run_live(choice, &a, &config);
    }
    if a.out_format != super::live::OutFormat::Mot || a.max_lag.is_some() {
        bail!("--out-format jsonl and --max-lag are for live sources (URLs, /dev/video*, -)");
    }
    if let Some(d) = a.det.as_deref().filter(|d| is_stream(d)) {
        let d = d.display();
        bail!("--det {d}: not a regular file (a detection stream feeds live sources)");
    }
    // Every sequence of every root, sorted within each root; then this machine's shard.
    let mut dirs = Vec::new();
    for p in &a.seq_dirs {
        let (layout, seqs) = homview::io::dataset::expand(p)?;
        if layout != homview::io::dataset::Layout::Sequence {
            eprintln!(
                "homview: {}: {} with {}",
                p.display(),
                layout.name(),
                sequences(seqs.len())
            );
        }
        dirs.extend(seqs);
    }
    let shard = match a.shard {
        Some(s) => Some(s),
        None => super::shard::shard_from_env()?,
    };
    if let Some((i, n)) = shard {
        dirs = homview::io::dataset::shard(&dirs, i, n);
        eprintln!("homview: shard {i}/{n}: {}", sequences(dirs.len()));
    }
    // A bad --class-names fails here, before any tracking.
    let names = a
        .class_names
        .as_deref()
        .map(ClassNames::parse)
        .transpose()?;
    let (jobs, mut failures, skipped) = prepare(&a, &dirs)?;
    if skipped > 0 {
        eprintln!(
            "homview: {} already {} results (--skip-existing)",
            sequences(skipped),
            if skipped == 1 { "has" } else { "have" }
        );
    }
    let compute = choice.open()?;
    let opts = track_options(&a, &config);
    let mut totals = (0usize, 0f64);
    let started = std::time::Instant::now();
    let workers = worker_count(&a, &jobs);
    // Sequences tracked at once share the device: their frames go in shared submissions.
    if let Some(g) = compute.gpu() {
        g.gather_streams(workers, GATHER_WINDOW);
    }
    // Each worker takes the next sequence, the largest first (so no long one starts last and
    // runs alone at the end); lines are printed as sequences finish, numbered as given.
    let order = largest_first(&jobs);
    let next = std::sync::atomic::AtomicUsize::new(0);
    // Workers still tracking: a worker that runs out of sequences says so, so the others'
    // frames no longer wait for its.
    let active = std::sync::atomic::AtomicUsize::new(workers);
    let done = std::sync::Mutex::new((
        Vec::<String>::new(),
        0usize,
        BTreeMap::<String, SequenceProfile>::new(),
    ));
    // Sequences tracked side by side share the cores: each worker runs on a thread pool of its
    // share, so its per-frame loops over a few dozen tracks stay on its own threads instead of
    // being handed to the shared pool and waited for every stage of every frame (a wake-up and a
    // wait that cost more than such work: frameless sequences two at a time 4% faster, the rows
    // the same). One worker keeps the shared pool, every core for its crowd.
    let cores_each = (std::thread::available_parallelism().map_or(1, |n| n.get()) / workers).max(1);
    let own_pool = || {
        (workers > 1)
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(cores_each)
                    .build()
                    .ok()
            })
            .flatten()
    };
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                let pool = own_pool();
                let work = || loop {
                    let turn = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((k, job)) = order.get(turn).map(|&k| (k, &jobs[k])) else {
                        let left = active.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) - 1;
                        if let Some(g) = compute.gpu() {
                            g.gather_streams(left.max(1), GATHER_WINDOW);
                        }
                        return;
                    };
                    let label = format!("[{}/{}]", k + 1, jobs.len());
                    let r = track_one(
                        &compute,
                        &a,
                        &opts,
                        job,
                        names.as_ref(),
                        &label,
                        workers == 1,
                    );
                    let mut d = done.lock().unwrap_or_else(|p| p.into_inner());
                    match r {
                        Ok((line, profile)) => {
                            println!("{line}");
                            d.1 += job.seq.len();
                            d.2.insert(job.seq.name.clone(), profile);
                        }
                        Err(e) => {
                            eprintln!("homview: error: {}: {e:#}", job.dir.display());
                            d.0.push(format!("{}: {e:#}", job.dir.display()));
                        }
                    }
                };
                match &pool {
                    Some(pool) => pool.install(work),
                    None => work(),
                }
            });
        }
    });
    let (failed, frames, profiles) = done.into_inner().unwrap_or_else(|p| p.into_inner());
    failures.extend(failed);
    totals.0 = frames;
    totals.1 = started.elapsed().as_secs_f64();
    if let Some(path) = &a.profile {
        let p = Profile::new(&compute, totals.1, workers, profiles, failures.clone());
        homview::io::write_atomic(path, p.to_json().as_bytes())?;
        eprintln!("homview: profile -> {}", path.display());
    }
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
        "homview: {} of {} failed:",
        failures.len(),
        sequences(dirs.len())
    );
    for f in &failures {
        eprintln!("  {f}");
    }
    Ok(ExitCode::FAILURE)
}
