//! `homview tune PATH... --out best.toml`: fits the settings to labelled sequences (see
//! [`homview::tune`]), with a progress bar, a journal beside `--out` for `--resume`, and a
//! report of the best settings against the defaults on the tuning and the held-out sequences.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{bail, Context};
use homview::tune::space::{self, Param};
use homview::tune::{self as tune, LabelledSequence, Objective, Trial, TuneSettings};

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Labelled sequences (folders with det/det.txt and gt/gt.txt), or folders of them.
    #[arg(required_unless_present = "space_template")]
    paths: Vec<PathBuf>,
    /// Where the best settings go (a TOML file --config takes); the journal is OUT.journal.
    #[arg(long, required_unless_present = "space_template")]
    out: Option<PathBuf>,
    /// What to maximize: the mean over the tuning sequences.
    #[arg(long, value_enum, default_value_t = Objective::Hota)]
    objective: Objective,
    /// Trials in all (with --resume, those already in the journal count).
    #[arg(long, default_value_t = 40)]
    trials: usize,
    /// Sequences tracked at once within a trial (default: the cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Tune for live use: track online (no look-ahead).
    #[arg(long)]
    online: bool,
    /// With --online: each frame decided this many frames late.
    #[arg(long, default_value_t = 0, requires = "online")]
    latency: usize,
    /// Sequences held out of tuning, by name, to check the result generalises.
    #[arg(long, value_delimiter = ',', conflicts_with = "holdout_fraction")]
    holdout: Option<Vec<String>>,
    /// Hold out this share of the sequences (every k-th by name; default 0.25 with 4 or more
    /// sequences).
    #[arg(long)]
    holdout_fraction: Option<f64>,
    /// The search space (TOML as --space-template prints it; default: every tunable setting).
    #[arg(long)]
    space: Option<PathBuf>,
    /// Print the search space as TOML and exit.
    #[arg(long)]
    space_template: bool,
    /// Continue the search in OUT.journal.
    #[arg(long)]
    resume: bool,
    /// The settings to start from (a TOML file; default: the defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seeds the sampler.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Detections of every sequence: a file (one sequence) or a folder of <seq>.txt (any format
    /// `track --det` reads); default: each sequence's det/det.txt.
    #[arg(long)]
    det: Option<PathBuf>,
    /// Score every trial on every sequence (no early stopping).
    #[arg(long)]
    no_prune: bool,
    /// The format of --det (default: sniffed).
    #[arg(long, value_enum, default_value_t = homview::io::detections::DetFormat::Auto)]
    det_format: homview::io::detections::DetFormat,
}

/// Set by SIGINT: the trial under way is dropped, the finished ones are kept.
static STOP: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_sigint(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let full = space::default_space();
    let space: Vec<Param> = match &a.space {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("{}", p.display()))?;
            space::parse(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
        }
        None => full.clone(),
    };
    if a.space_template {
        print!("{}", space::template(&space));
        return Ok(ExitCode::SUCCESS);
    }
    let out = a.out.clone().expect("clap requires --out");
    let journal_path = PathBuf::from(format!("{}.journal", out.display()));
    if journal_path.exists() && !a.resume {
        bail!(
            "{} exists: pass --resume to continue that search, or remove it",
            journal_path.display()
        );
    }
    check_out(&out)?;
    if a.resume && !journal_path.exists() {
        eprintln!(
            "homview: --resume: no journal at {}: the search starts afresh",
            journal_path.display()
        );
    }
    let base = match &a.config {
        Some(p) => homview::Config::from_toml_file(p)?,
        None => homview::Config::default(),
    };
    // The sequences, sorted by name, split into tuning and held-out.
    let mut dirs = Vec::new();
    for p in &a.paths {
        let (_, seqs) = homview::io::dataset::expand(p)?;
        dirs.extend(seqs);
    }
    let mut seqs = Vec::new();
    let single = dirs.len() == 1;
    for d in &dirs {
        seqs.push(LabelledSequence::open(
            d,
            a.det.as_deref(),
            a.det_format,
            single,
        )?);
    }
    seqs.sort_by(|x, y| x.seq.name.cmp(&y.seq.name));
    if seqs.is_empty() {
        bail!("no labelled sequences in {:?}", a.paths);
    }
    // The settings and journal must not overwrite what the search reads.
    let mut inputs: Vec<PathBuf> = dirs.clone();
    inputs.extend(a.config.iter().chain(&a.space).chain(&a.det).cloned());
    for p in [&out, &journal_path] {
        if let Some(i) = inputs.iter().find(|i| inside(p, i)) {
            bail!(
                "--out {}: {} is one of the search's inputs ({}): write the settings elsewhere",
                out.display(),
                p.display(),
                i.display()
            );
        }
    }
    let held: Vec<bool> = match (&a.holdout, a.holdout_fraction) {
        (Some(names), _) => {
            for n in names {
                if !seqs.iter().any(|s| &s.seq.name == n) {
                    bail!("--holdout {n}: no such sequence among the inputs");
                }
            }
            seqs.iter().map(|s| names.contains(&s.seq.name)).collect()
        }
        (None, f) => {
            let f = f.unwrap_or(if seqs.len() >= 4 { 0.25 } else { 0.0 });
            if !(0.0..1.0).contains(&f) {
                bail!("--holdout-fraction {f}: expected 0 to below 1");
            }
            let k = (seqs.len() as f64 * f).round() as usize;
            let step = seqs.len().checked_div(k).unwrap_or(usize::MAX);
            (0..seqs.len())
                .map(|i| k > 0 && (i + 1) % step == 0 && (i + 1) / step <= k)
                .collect()
        }
    };
    let (tuning, holdout): (Vec<LabelledSequence>, Vec<LabelledSequence>) = {
        let mut t = Vec::new();
        let mut h = Vec::new();
        for (s, is_held) in seqs.into_iter().zip(held) {
            if is_held {
                h.push(s);
            } else {
                t.push(s);
            }
        }
        (t, h)
    };
    if tuning.is_empty() {
        bail!("every sequence is held out: nothing left to tune on");
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let settings = TuneSettings {
        objective: a.objective,
        trials: a.trials,
        jobs: a.jobs.unwrap_or(cores).max(1),
        online: a.online,
        latency: a.latency,
        seed: a.seed,
        prune: !a.no_prune,
    };
    let compute = choice.open()?;
    eprintln!(
        "homview: tuning {} settings on {} sequences ({}), {} held out ({}); objective {}; \
         journal {}",
        space.len(),
        tuning.len(),
        names(&tuning),
        holdout.len(),
        names(&holdout),
        a.objective.name(),
        journal_path.display()
    );
    #[cfg(unix)]
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t);
    }
    let bar = indicatif::ProgressBar::new(a.trials as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("trial {pos}/{len} [{bar:30}] {msg}, eta {eta}")
            .expect("valid template"),
    );
    let journal = tune::Journal::new(&journal_path);
    // The starting settings are tried first, then the defaults: the search can only end at
    // least as good as both on the tuning sequences.
    let first = vec![
        space::values_of(&base, &space),
        space::values_of(&homview::Config::default(), &space),
    ];
    let mut best_so_far = f64::NEG_INFINITY;
    let trials = tune::search(
        &compute,
        &base,
        &space,
        &tuning,
        &settings,
        &journal,
        &first,
        &STOP,
        &mut |t: &Trial| {
            if !t.pruned {
                best_so_far = best_so_far.max(t.objective);
            }
            bar.set_position(t.number as u64 + 1);
            bar.set_message(format!(
                "best {} {best_so_far:.4}",
                settings.objective.name()
            ));
        },
    )?;
    bar.finish_and_clear();
    let stopped = STOP.load(Ordering::SeqCst);
    let Some(best) = tune::best(&trials) else {
        bail!("no trial finished (journal {})", journal_path.display());
    };
    let tuned = space::apply(&base, &space, &best.values)?;
    // Best against the defaults, sequence by sequence.
    let defaults = homview::Config::default();
    let tune_refs: Vec<&LabelledSequence> = tuning.iter().collect();
    let hold_refs: Vec<&LabelledSequence> = holdout.iter().collect();
    let obj = |s: &homview::eval::Summary| settings.objective.of(s);
    let score = |cfg: &homview::Config, seqs: &[&LabelledSequence]| {
        tune::score_all(&compute, cfg, seqs, &settings)
    };
    let (t_def, t_best) = (score(&defaults, &tune_refs)?, score(&tuned, &tune_refs)?);
    let (h_def, h_best) = (score(&defaults, &hold_refs)?, score(&tuned, &hold_refs)?);
    let mean =
        |v: &[homview::eval::Summary]| v.iter().map(obj).sum::<f64>() / v.len().max(1) as f64;
    let mut report = format!(
        "{} trials ({} stopped early){}; best trial {}: {}\n\n| sequence | set | defaults | tuned |\n| --- | --- | --- | --- |\n",
        trials.len(),
        trials.iter().filter(|t| t.pruned).count(),
        if stopped { ", interrupted" } else { "" },
        best.number,
        best.names
            .iter()
            .zip(&best.values)
            .map(|(n, v)| format!("{n}={}", v.toml()))
            .collect::<Vec<_>>()
            .join(" ")
    );
    for (set, seqs, d, b) in [
        ("tuning", &tuning, &t_def, &t_best),
        ("held out", &holdout, &h_def, &h_best),
    ] {
        for ((s, d), b) in seqs.iter().zip(d).zip(b) {
            report += &format!(
                "| {} | {set} | {:.4} | {:.4} |\n",
                s.seq.name,
                obj(d),
                obj(b)
            );
        }
    }
    let (tune_gain, hold_gain) = (mean(&t_best) - mean(&t_def), mean(&h_best) - mean(&h_def));
    report += &format!(
        "\n{} mean: tuning {:.4} -> {:.4} ({tune_gain:+.4}), held out {}\n",
        settings.objective.name(),
        mean(&t_def),
        mean(&t_best),
        if holdout.is_empty() {
            "(none)".to_string()
        } else {
            format!(
                "{:.4} -> {:.4} ({hold_gain:+.4})",
                mean(&h_def),
                mean(&h_best)
            )
        }
    );
    let overfit = !holdout.is_empty() && tune_gain > 0.005 && hold_gain < 0.5 * tune_gain;
    if overfit {
        report += "warning: the held-out gain is much smaller than the tuning gain: the tuned \
                   settings fit these sequences more than they generalise (tune on more \
                   varied sequences, or narrow --space)\n";
    }
    print!("{report}");
    write_best(
        &out, &tuned, &a, best, &tuning, &holdout, tune_gain, hold_gain,
    )?;
    println!("wrote {}", out.display());
    Ok(if stopped {
        ExitCode::from(130)
    } else {
        ExitCode::SUCCESS
    })
}

/// Fails unless `out` can be written as a file: not a folder, its folder creatable and
/// writable (checked before the first trial, so a bad path does not cost the search).
fn check_out(out: &Path) -> anyhow::Result<()> {
    if out.is_dir() {
        bail!(
            "--out {}: a folder; give the settings file's name (e.g. {})",
            out.display(),
            out.join("best.toml").display()
        );
    }
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("--out {}: cannot create {}", out.display(), dir.display()))?;
    let probe = homview::io::temp_path(&dir.join(".homview-probe"), "tmp");
    std::fs::write(&probe, b"")
        .with_context(|| format!("--out {}: cannot write in {}", out.display(), dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Whether `p` is `input` or lies inside it (a file of an input sequence's folder), after
/// following links; `p` need not exist yet.
fn inside(p: &Path, input: &Path) -> bool {
    let Ok(input) = input.canonicalize() else {
        return false;
    };
    let resolved = match (p.parent(), p.file_name()) {
        (Some(d), Some(name)) => {
            let d = if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            };
            d.canonicalize().map(|d| d.join(name))
        }
        _ => p.canonicalize(),
    };
    resolved.is_ok_and(|p| p.starts_with(&input))
}

fn names(seqs: &[LabelledSequence]) -> String {
    seqs.iter()
        .map(|s| s.seq.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The tuned settings as a TOML file `--config` takes, with a header saying how they were
/// found; written atomically.
#[allow(clippy::too_many_arguments)]
fn write_best(
    out: &Path,
    tuned: &homview::Config,
    a: &Args,
    best: &Trial,
    tuning: &[LabelledSequence],
    holdout: &[LabelledSequence],
    tune_gain: f64,
    hold_gain: f64,
) -> anyhow::Result<()> {
    let body = toml::to_string(tuned).context("writing the settings as TOML")?;
    let header =
        format!(
        "# homview tune: objective {} ({} tracking{}), trial {} of the search, mean {:.4} on the \
         tuning sequences\n# tuning: {}\n# held out: {}\n# gain over the defaults: tuning \
         {tune_gain:+.4}, held out {}\n",
        a.objective.name(),
        if a.online { "online" } else { "offline" },
        if a.online && a.latency > 0 {
            format!(", latency {}", a.latency)
        } else {
            String::new()
        },
        best.number,
        best.objective,
        names(tuning),
        if holdout.is_empty() { "(none)".into() } else { names(holdout) },
        if holdout.is_empty() {
            "(none)".to_string()
        } else {
            format!("{hold_gain:+.4}")
        }
    );
    homview::io::write_atomic(out, format!("{header}\n{body}").as_bytes())?;
    Ok(())
}
