//! `homview bench`: the standard synthetic suite (every preset, held-out seeds, `--degrade`,
//! `--hard-detector` and `--traffic` variants), tracked offline and online, scored, written as `OUT/report.json` and
//! `OUT/report.md`; `--baseline` compares with an earlier report and fails on a regression.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use homview::eval::{evaluate_sequence, Protocol, Stats};
use homview::synth::{Preset, SynthConfig};
use homview::track::TrackOptions;
use serde_json::{json, Value};

use super::ComputeChoice;

/// Seeds of the suite: held out, never used to tune a setting.
const SEEDS: [u64; 3] = [1001, 1002, 1003];
/// Largest drop (points of HOTA, IDF1, MOTA) not counted as a regression.
const TOLERANCE_POINTS: f64 = 0.5;

#[derive(clap::Args)]
pub struct Args {
    /// Where report.json and report.md (and the synthetic data) go.
    #[arg(long, default_value = "homview-bench")]
    out: PathBuf,
    /// The short suite (one seed, 60 frames at 640x360): about a minute on lavapipe.
    #[arg(long)]
    quick: bool,
    /// An earlier report.json: exit 1 when HOTA, IDF1 or MOTA (offline or online, per preset or
    /// combined) drops by more than 0.5 points.
    #[arg(long)]
    baseline: Option<PathBuf>,
    /// Frames per sequence instead of the suite's (tests of the command itself).
    #[arg(long, hide = true)]
    frames: Option<usize>,
}

/// Scores rows of one sequence.
fn score(
    dir: &std::path::Path,
    rows: &[homview::TrackRow],
    frames: usize,
) -> anyhow::Result<Stats> {
    let gt = homview::io::read_gt(&dir.join("gt/gt.txt"), None)?.rows;
    Ok(
        evaluate_sequence("bench", &gt, rows, frames, Protocol::Default)
            .map_err(|e| anyhow::anyhow!("{}", e.message))?
            .stats,
    )
}

fn figures(s: &Stats, fps: f64, extra: Value) -> Value {
    let m = s.summary();
    let mut v = json!({
        "HOTA": 100.0 * m.hota, "IDF1": 100.0 * m.idf1, "MOTA": 100.0 * m.mota, "IDSW": m.idsw,
        "fps": fps,
    });
    if let (Value::Object(a), Value::Object(b)) = (&mut v, extra) {
        a.extend(b);
    }
    v
}

/// The live path: `Tracker::step` frame by frame, no look-ahead.
fn track_online(
    compute: &homview::gpu::Compute,
    seq: &homview::io::Sequence,
) -> anyhow::Result<(Vec<homview::TrackRow>, f64)> {
    let det = seq.det_path.as_ref().context("no det/det.txt")?;
    let dets = homview::io::read_detections(det, Some(seq.len() as u32))?.rows;
    let (rows, s) = homview::run::track_online(
        compute,
        seq,
        dets,
        Vec::new(),
        &TrackOptions::default(),
        &mut |_, _| {},
    )?;
    Ok((rows, s.seconds))
}

/// Frames per second over (frames, seconds) summed across sequences.
fn fps_of(t: &Timing) -> f64 {
    t.0 / t.1.max(1e-9)
}

/// (frames, seconds) summed over sequences, for a set's end-to-end frames per second.
#[derive(Clone, Copy, Default)]
struct Timing(f64, f64);

impl Timing {
    fn add(&mut self, frames: usize, seconds: f64) {
        self.0 += frames as f64;
        self.1 += seconds;
    }
}

/// The backend the bench measures: as asked, except that `auto` under `CI=true` means the
/// WGSL kernels on whatever adapter exists (software Vulkan included), because a CI job that
/// installs lavapipe to benchmark means the kernels; without an adapter that is an error.
fn bench_compute(choice: &ComputeChoice) -> anyhow::Result<homview::gpu::Compute> {
    use homview::gpu::{Backend, Compute};
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    if choice.backend == Backend::Auto && ci {
        eprintln!("homview: bench under CI=true: the WGSL kernels on any adapter (--backend gpu)");
        return Compute::open(Backend::Gpu, choice.adapter.as_deref())
            .context("CI=true: the bench runs the GPU path and needs an adapter");
    }
    choice.open()
}

/// Whether the GPU path's rows equal the CPU twins' on a sequence; `None` on the CPU twins.
fn twins_agree(
    compute: &homview::gpu::Compute,
    seq: &homview::io::Sequence,
    offline: &[homview::TrackRow],
    online: &[homview::TrackRow],
) -> anyhow::Result<Option<bool>> {
    if compute.gpu().is_none() {
        return Ok(None);
    }
    let cpu = homview::gpu::Compute::Cpu;
    let (rows, _) =
        homview::run::track_sequence(&cpu, seq, &TrackOptions::default(), &mut |_, _| {})?;
    let (online_rows, _) = track_online(&cpu, seq)?;
    Ok(Some(rows == offline && online_rows == online))
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let compute = bench_compute(choice)?;
    let (frames, size, seeds) = if a.quick {
        (60, (640, 360), &SEEDS[..1])
    } else {
        (150, (1280, 720), &SEEDS[..])
    };
    let frames = a.frames.unwrap_or(frames);
    let data = a.out.join("data");
    let mut suite: Vec<SynthConfig> = Vec::new();
    for &seed in seeds {
        for p in Preset::ALL {
            suite.push(SynthConfig::new(p, seed, frames, size.0, size.1));
        }
    }
    // The hard variants: exposure changes, motion blur, JPEG 35; and the harder detector
    // (misses correlated in time, more jitter on small boxes).
    for p in [Preset::Jerky, Preset::Pan] {
        let mut c = SynthConfig::new(p, seeds[0], frames, size.0, size.1);
        c.degrade = true;
        suite.push(c);
    }
    for p in [Preset::Turn, Preset::Jerky, Preset::Orbit] {
        let mut c = SynthConfig::new(p, seeds[0], frames, size.0, size.1);
        c.hard_detector = true;
        suite.push(c);
    }
    // The traffic scene (queues, overtaking, pedestrian groups, trees) with the hard detector.
    for p in [Preset::Hover, Preset::Pan] {
        let mut c = SynthConfig::new(p, seeds[0], frames, size.0, size.1);
        c.traffic = true;
        c.hard_detector = true;
        suite.push(c);
    }
    type Set = (Stats, Stats, Timing, Timing);
    let mut per_preset: BTreeMap<String, Set> = BTreeMap::new();
    let mut all: Set = Default::default();
    let mut sequences = serde_json::Map::new();
    let mut disagree = Vec::new();
    let started = Instant::now();
    for (k, cfg) in suite.iter().enumerate() {
        let name = cfg.name();
        eprintln!("[{}/{}] {name}", k + 1, suite.len());
        let dir = data.join(&name);
        if !dir.join(homview::synth::SYNTH_MARKER).exists() {
            homview::synth::generate(cfg, &data)?;
        }
        let seq = homview::io::Sequence::open(&dir)?;
        // This sequence's own engine counters (the device and its kernels are shared).
        let scoped = compute.scoped();
        let (rows, sum) =
            homview::run::track_sequence(&scoped, &seq, &TrackOptions::default(), &mut |_, _| {})?;
        let off = score(&dir, &rows, seq.len())?;
        let (online_rows, online_seconds) = track_online(&scoped, &seq)?;
        let online_fps = seq.len() as f64 / online_seconds.max(1e-9);
        let on = score(&dir, &online_rows, seq.len())?;
        let gpu = scoped
            .gpu()
            .map(|c| homview::run::profile::GpuProfile::new(c.counters(), 2 * seq.len()));
        let agree = twins_agree(&compute, &seq, &rows, &online_rows)?;
        if agree == Some(false) {
            eprintln!("homview: {name}: the GPU path's results differ from the CPU twins'");
            disagree.push(name.clone());
        }
        sequences.insert(
            name.clone(),
            json!({
                "offline": figures(&off, sum.fps(), json!({
                    "ms_homography": sum.ms_homography, "ms_appearance": sum.ms_appearance,
                    "ms_hmf": sum.ms_hmf, "ms_assign": sum.ms_assign, "ms_decode": sum.ms_decode,
                    "fallbacks": sum.fallbacks,
                })),
                "online": figures(&on, online_fps, json!({})),
                "gpu": gpu,
                "gpu_equals_cpu_twins": agree,
            }),
        );
        let key = match (cfg.traffic, cfg.degrade, cfg.hard_detector) {
            (true, _, _) => format!("{}-traffic", cfg.preset.name()),
            (_, true, _) => format!("{}-hard", cfg.preset.name()),
            (_, _, true) => format!("{}-occl", cfg.preset.name()),
            _ => cfg.preset.name().to_string(),
        };
        for e in [per_preset.entry(key).or_default(), &mut all] {
            e.0.add(&off);
            e.1.add(&on);
            e.2.add(seq.len(), sum.seconds);
            e.3.add(seq.len(), online_seconds);
        }
    }
    // A set's fps: its frames over its seconds, end to end (decoding included).
    let set_figures = |(off, on, t_off, t_on): &Set| json!({"offline": figures(off, fps_of(t_off), json!({})), "online": figures(on, fps_of(t_on), json!({}))});
    let presets: serde_json::Map<String, Value> = per_preset
        .iter()
        .map(|(p, set)| (p.clone(), set_figures(set)))
        .collect();
    let report = json!({
        "suite": if a.quick { "quick" } else { "full" },
        "seeds": seeds, "frames": frames, "size": format!("{}x{}", size.0, size.1),
        "backend": if compute.gpu().is_some() { "gpu" } else { "cpu" },
        "adapter": compute.name(),
        "gpu": compute.gpu().map(|c| c.process_counters()),
        "gpu_differs_from_cpu_twins": disagree,
        "seconds": started.elapsed().as_secs_f64(),
        "combined": set_figures(&all),
        "presets": presets,
        "sequences": sequences,
    });
    std::fs::create_dir_all(&a.out)?;
    homview::io::write_atomic(
        &a.out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    homview::io::write_atomic(&a.out.join("report.md"), markdown(&report).as_bytes())?;
    print!("{}", markdown(&report));
    println!("wrote {}", a.out.join("report.json").display());
    if !disagree.is_empty() {
        eprintln!(
            "homview: the GPU path's results differ from the CPU twins' on {}: {}",
            disagree.len(),
            disagree.join(", ")
        );
        return Ok(ExitCode::FAILURE);
    }
    if let Some(b) = &a.baseline {
        let text = std::fs::read_to_string(b).with_context(|| b.display().to_string())?;
        let base: Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", b.display()))?;
        let regressions = compare(&base, &report);
        if !regressions.is_empty() {
            eprintln!(
                "homview: {} regressions against {}:",
                regressions.len(),
                b.display()
            );
            for r in &regressions {
                eprintln!("  {r}");
            }
            return Ok(ExitCode::FAILURE);
        }
        println!(
            "no regression against {} (tolerance {TOLERANCE_POINTS} points)",
            b.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Every figure of `new` that dropped more than the tolerance below `base`.
fn compare(base: &Value, new: &Value) -> Vec<String> {
    let mut out = Vec::new();
    let mut groups: Vec<(String, &Value, &Value)> =
        vec![("combined".into(), &base["combined"], &new["combined"])];
    if let Some(p) = base["presets"].as_object() {
        for (k, v) in p {
            groups.push((k.clone(), v, &new["presets"][k]));
        }
    }
    for (name, b, n) in groups {
        for mode in ["offline", "online"] {
            for key in ["HOTA", "IDF1", "MOTA"] {
                let (Some(was), Some(now)) = (b[mode][key].as_f64(), n[mode][key].as_f64()) else {
                    continue;
                };
                if now < was - TOLERANCE_POINTS {
                    out.push(format!("{name} {mode} {key}: {was:.2} -> {now:.2}"));
                }
            }
        }
    }
    out
}

fn markdown(r: &Value) -> String {
    let mut s = format!(
        "# HomView bench ({} suite, {} frames at {}, seeds {}, {})\n\n| preset | offline HOTA / IDF1 / MOTA / IDSW | online HOTA / IDF1 / MOTA / IDSW |\n| --- | --- | --- |\n",
        r["suite"].as_str().unwrap_or(""),
        r["frames"],
        r["size"].as_str().unwrap_or(""),
        r["seeds"],
        r["adapter"].as_str().unwrap_or("")
    );
    let cell = |v: &Value| {
        format!(
            "{:.1} / {:.1} / {:.1} / {}",
            v["HOTA"].as_f64().unwrap_or(0.0),
            v["IDF1"].as_f64().unwrap_or(0.0),
            v["MOTA"].as_f64().unwrap_or(0.0),
            v["IDSW"]
        )
    };
    if let Some(p) = r["presets"].as_object() {
        for (k, v) in p {
            s.push_str(&format!(
                "| {k} | {} | {} |\n",
                cell(&v["offline"]),
                cell(&v["online"])
            ));
        }
    }
    let c = &r["combined"];
    s.push_str(&format!(
        "| **all** | {} | {} |\n\n",
        cell(&c["offline"]),
        cell(&c["online"])
    ));
    s.push_str("| sequence | offline fps | ms/frame homography / appearance / hmf / assign | online fps |\n| --- | --- | --- | --- |\n");
    if let Some(q) = r["sequences"].as_object() {
        for (k, v) in q {
            let o = &v["offline"];
            s.push_str(&format!(
                "| {k} | {:.1} | {:.2} / {:.2} / {:.2} / {:.2} | {:.1} |\n",
                o["fps"].as_f64().unwrap_or(0.0),
                o["ms_homography"].as_f64().unwrap_or(0.0),
                o["ms_appearance"].as_f64().unwrap_or(0.0),
                o["ms_hmf"].as_f64().unwrap_or(0.0),
                o["ms_assign"].as_f64().unwrap_or(0.0),
                v["online"]["fps"].as_f64().unwrap_or(0.0)
            ));
        }
    }
    s
}
