//! The `homview` command line. It only parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

use homview::eval::{evaluate_dirs, EvalRequest, Protocol};
use homview::fhe::{FheConfig, HeConfig, Interp, KeyframeEstimator, Mode};
use homview::gpu::{Backend, Compute};
use homview::synth::{self, Preset, SynthConfig};
use homview::track::{TrackOptions, TrackerConfig};

#[derive(Parser)]
#[command(
    name = "homview",
    version,
    about = "Multi-object tracking for moving-camera (drone) video"
)]
struct Cli {
    /// Compute backend: a GPU adapter when one exists (auto), require one (gpu), or the CPU twins.
    #[arg(long, global = true, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Adapter to use: a substring of its name (also HOMVIEW_ADAPTER).
    #[arg(long, global = true)]
    adapter: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the adapter in use and the limits HomView depends on.
    Info,
    /// Write one synthetic moving-camera sequence with exact ground truth.
    Synth {
        #[arg(long, value_enum)]
        preset: Preset,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 300)]
        frames: usize,
        /// Frame size, WxH.
        #[arg(long, default_value = "1280x720", value_parser = parse_size)]
        size: (u32, u32),
        /// Output root; the sequence goes to OUT/<preset>-s<seed>/.
        #[arg(long)]
        out: PathBuf,
        /// Hard conditions: exposure changes, motion blur, heavy JPEG compression
        /// (the sequence is named <preset>-s<seed>-hard).
        #[arg(long)]
        degrade: bool,
    },
    /// Estimate the homography mapping pixels of IMG_A to pixels of IMG_B (key-frame HE).
    Homography {
        img_a: PathBuf,
        img_b: PathBuf,
        /// Print JSON: {"h": [[..],[..],[..]], "inliers": n, "matches": m, "ok": bool}.
        #[arg(long)]
        json: bool,
        /// Detection boxes of A (det.txt format; every line is used), masked out of the features.
        #[arg(long)]
        boxes_a: Option<PathBuf>,
        /// Detection boxes of B (det.txt format).
        #[arg(long)]
        boxes_b: Option<PathBuf>,
    },
    /// Track each sequence; writes OUT_DIR/<seq>.txt (MOTChallenge results).
    Track {
        /// Sequence folders (MOTChallenge layout with det/det.txt, or a folder of frames with
        /// det/det.txt).
        #[arg(required = true)]
        seq_dirs: Vec<PathBuf>,
        /// Where <seq>.txt results are written.
        #[arg(long)]
        out_dir: PathBuf,
        /// Key-frame interval.
        #[arg(long, default_value_t = 10)]
        h: usize,
        /// Plain IoU association, no homographies (like ByteTrack).
        #[arg(long)]
        no_hmf: bool,
        /// The paper's "w/o FHE": frames between key frames take the time-interpolated key
        /// homography.
        #[arg(long)]
        no_fhe: bool,
        /// Tracker settings from a TOML file (any subset of the fields).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override one tracker setting, e.g. --set high_score=0.6 (repeatable).
        #[arg(long = "set")]
        sets: Vec<String>,
        /// Also write VisDrone-format results (with the class column).
        #[arg(long)]
        visdrone: bool,
        /// Turn VCIL (view-centric appearance) off.
        #[arg(long)]
        no_vcil: bool,
        /// External embeddings from your own ReID model, replacing the built-in descriptor:
        /// text lines `frame,left,top,width,height,v1,...,vD` matching det.txt lines.
        #[arg(long)]
        embeddings: Option<PathBuf>,
    },
    /// Write the per-frame homographies the tracker uses (homography.txt format).
    Fhe {
        seq_dir: PathBuf,
        /// Key-frame interval.
        #[arg(long, default_value_t = 10)]
        h: usize,
        #[arg(long, value_enum, default_value_t = Mode::Offline)]
        mode: Mode,
        /// How frames between key frames are derived.
        #[arg(long, value_enum, default_value_t = Interp::Fit)]
        interp: Interp,
        #[arg(long)]
        out: PathBuf,
    },
    /// Score tracker results with HOTA, CLEAR and Identity metrics (TrackEval's definitions).
    Eval {
        /// Folder of sequences: <seq>/gt/gt.txt (and seqinfo.ini), or annotations/<seq>.txt.
        #[arg(long)]
        gt_root: PathBuf,
        /// Folder of results: <seq>.txt in MOTChallenge format.
        #[arg(long)]
        res_dir: PathBuf,
        /// Comma-separated sequence names (default: every sequence under --gt-root).
        #[arg(long, value_delimiter = ',')]
        seqs: Option<Vec<String>>,
        #[arg(long, value_enum, default_value_t = Protocol::Default)]
        protocol: Protocol,
        /// Also write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Synthesize a short drone sequence, track it with and without HMF, score both, draw overlays.
    Demo {
        /// Where to write the demo's files.
        #[arg(long, default_value = "homview-demo")]
        out: PathBuf,
    },
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH such as 1280x720, got {s:?}"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    if !(64..=8192).contains(&w) || !(48..=8192).contains(&h) {
        return Err(format!("size {w}x{h} out of range (64x48 to 8192x8192)"));
    }
    Ok((w, h))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("homview: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info => {
            let compute = Compute::open(cli.backend, cli.adapter.as_deref())?;
            match compute {
                Compute::Gpu(ctx) => println!("{}", ctx.describe()),
                Compute::Cpu => {
                    if cli.backend == Backend::Cpu {
                        println!("backend: CPU twins (--backend cpu)");
                    } else {
                        bail!(
                            "no GPU adapter found; HomView runs on the CPU twins (--backend cpu)"
                        );
                    }
                }
            }
            Ok(())
        }
        Command::Synth {
            preset,
            seed,
            frames,
            size,
            out,
            degrade,
        } => {
            let mut cfg = SynthConfig::new(preset, seed, frames, size.0, size.1);
            cfg.degrade = degrade;
            cfg.progress = true;
            let s = synth::generate(&cfg, &out)
                .with_context(|| format!("writing {}", out.join(cfg.name()).display()))?;
            println!(
                "wrote {}: {} frames {}x{}, {} ground-truth boxes ({} ids, {}..{} per frame), {} detections",
                s.dir.display(),
                s.frames,
                size.0,
                size.1,
                s.gt_rows,
                s.ids,
                s.min_objects,
                s.max_objects,
                s.det_rows
            );
            Ok(())
        }
        Command::Homography {
            img_a,
            img_b,
            json,
            boxes_a,
            boxes_b,
        } => {
            let compute = Compute::open(cli.backend, cli.adapter.as_deref())?;
            let load = |p: &PathBuf| -> Result<(Vec<u32>, usize, usize)> {
                let f = homview::io::frames::decode_frame(p, 1, None)?;
                Ok((
                    homview::features::pyramid::pack_rgba(&f.rgba),
                    f.width as usize,
                    f.height as usize,
                ))
            };
            let boxes = |p: &Option<PathBuf>| -> Result<Vec<homview::geometry::BoxLTWH>> {
                Ok(match p {
                    Some(p) => homview::io::read_detections(p, None)?
                        .rows
                        .iter()
                        .map(|d| d.bbox)
                        .collect(),
                    None => Vec::new(),
                })
            };
            let (a, wa, ha) = load(&img_a)?;
            let (b, wb, hb) = load(&img_b)?;
            let mut he = KeyframeEstimator::new(&compute, HeConfig::default());
            let fa = he.features(&a, wa, ha)?;
            let fb = he.features(&b, wb, hb)?;
            let e = he.estimate(&fa, &fb, &boxes(&boxes_a)?, &boxes(&boxes_b)?, wa, ha)?;
            let m = e.h.to_row_major();
            if json {
                let v = serde_json::json!({
                    "h": [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]],
                    "inliers": e.inliers,
                    "matches": e.matches,
                    "ok": e.ok(),
                    "reason": e.rejection.as_ref().map(|r| r.to_string()),
                    "features": [fa.keypoints.len(), fb.keypoints.len()],
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                for r in 0..3 {
                    println!(
                        "{:>14.8e} {:>14.8e} {:>14.8e}",
                        m[3 * r],
                        m[3 * r + 1],
                        m[3 * r + 2]
                    );
                }
                println!(
                    "features {} / {}, matches {}, inliers {}: {}",
                    fa.keypoints.len(),
                    fb.keypoints.len(),
                    e.matches,
                    e.inliers,
                    match &e.rejection {
                        None => "ok".to_string(),
                        Some(r) => format!("FAILED: {r}"),
                    }
                );
            }
            if !e.ok() {
                std::process::exit(3);
            }
            Ok(())
        }
        Command::Track {
            seq_dirs,
            out_dir,
            h,
            no_hmf,
            no_fhe,
            config,
            sets,
            visdrone,
            no_vcil,
            embeddings,
        } => {
            if h == 0 {
                bail!("--h must be at least 1");
            }
            let mut tracker = match &config {
                Some(p) => TrackerConfig::from_toml_file(p).map_err(anyhow::Error::msg)?,
                None => TrackerConfig::default(),
            };
            tracker = tracker.with_overrides(&sets).map_err(anyhow::Error::msg)?;
            if no_hmf {
                tracker.hmf = false;
            }
            if no_vcil {
                tracker.vcil = false;
            }
            let compute = Compute::open(cli.backend, cli.adapter.as_deref())?;
            let opts = TrackOptions {
                tracker,
                fhe: FheConfig {
                    h,
                    ..FheConfig::default()
                },
                use_fhe: !no_fhe,
                embeddings: match &embeddings {
                    Some(p) => Some(std::sync::Arc::new(
                        homview::appearance::embeddings::Embeddings::read(p)?,
                    )),
                    None => None,
                },
            };
            let mut totals = (0usize, 0f64);
            for dir in &seq_dirs {
                let seq = homview::io::Sequence::open(dir)?;
                let bar = indicatif::ProgressBar::new(seq.len() as u64);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{msg} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
                    )
                    .expect("valid template"),
                );
                bar.set_message(format!("track {}", seq.name));
                let (rows, s) = homview::track::track_sequence(&compute, &seq, &opts, &bar)
                    .with_context(|| format!("tracking {}", dir.display()))?;
                bar.finish_and_clear();
                let out = out_dir.join(format!("{}.txt", seq.name));
                homview::io::write_mot_results(&out, &rows)?;
                if visdrone {
                    homview::io::write_visdrone_results(
                        &out_dir.join("visdrone").join(format!("{}.txt", seq.name)),
                        &rows,
                    )?;
                }
                println!(
                    "{}: {} frames in {:.2} s ({:.1} fps, decoding included), {} tracks, {} homography fallbacks; ms/frame: decode wait {:.2}, homography {:.2}, appearance {:.2}, hmf {:.2}, assign {:.2} -> {}",
                    seq.name, s.frames, s.seconds, s.fps(), s.tracks, s.fallbacks, s.ms_decode, s.ms_homography, s.ms_appearance, s.ms_hmf, s.ms_assign, out.display()
                );
                totals.0 += s.frames;
                totals.1 += s.seconds;
            }
            if seq_dirs.len() > 1 {
                println!(
                    "all: {} frames in {:.2} s ({:.1} fps)",
                    totals.0,
                    totals.1,
                    totals.0 as f64 / totals.1.max(1e-9)
                );
            }
            Ok(())
        }
        Command::Fhe {
            seq_dir,
            h,
            mode,
            interp,
            out,
        } => {
            if h == 0 {
                bail!("--h must be at least 1");
            }
            let compute = Compute::open(cli.backend, cli.adapter.as_deref())?;
            let seq = homview::io::Sequence::open(&seq_dir)?;
            let cfg = FheConfig {
                h,
                mode,
                interp,
                ..FheConfig::default()
            };
            let t = std::time::Instant::now();
            let bar = progress_bar(seq.len(), format!("fhe {}", seq.name));
            let r = homview::fhe::run_sequence(&compute, &seq, &cfg, &mut |done, _| {
                bar.set_position(done as u64)
            })?;
            bar.finish_and_clear();
            let secs = t.elapsed().as_secs_f64();
            homview::io::write_atomic(&out, r.to_text().as_bytes())?;
            let st = r.stats();
            println!(
                "wrote {}: {} frames in {:.2} s ({:.1} fps incl. decoding); key frames {} ({:.1} ms each), derived {} ({:.1} ms each), fallbacks {}",
                out.display(),
                r.to_prev.len(),
                secs,
                r.to_prev.len() as f64 / secs,
                st.key_frames,
                st.key_ms,
                st.derived_frames,
                st.derived_ms,
                st.fallbacks
            );
            for d in r
                .diags
                .iter()
                .filter(|d| d.source.is_fallback() || d.source == homview::fhe::Source::Rekey)
            {
                println!("  frame {}: {:?} ({} points)", d.frame, d.source, d.points);
            }
            Ok(())
        }
        Command::Eval {
            gt_root,
            res_dir,
            seqs,
            protocol,
            json,
        } => {
            let report = evaluate_dirs(&EvalRequest {
                gt_root,
                res_dir,
                seqs,
                protocol,
            })?;
            for w in &report.warnings {
                eprintln!("homview: warning: {w}");
            }
            print!("{}", report.table());
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&report)?;
                homview::io::write_atomic(&path, text.as_bytes())?;
                println!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Demo { out } => {
            let compute = Compute::open(cli.backend, cli.adapter.as_deref())?;
            println!("compute: {}", compute.name());
            // 1. Synthesize: a jerky drone flight with exact ground truth.
            let data = out.join("data");
            let mut cfg = SynthConfig::new(Preset::Jerky, 1, 90, 960, 540);
            cfg.progress = true;
            let s = synth::generate(&cfg, &data)?;
            println!(
                "synthesized {}: {} frames 960x540, {} ground-truth boxes ({} ids), {} detections",
                s.dir.display(),
                s.frames,
                s.gt_rows,
                s.ids,
                s.det_rows
            );
            // 2. Track it, with HMF and without (plain IoU, as ByteTrack associates).
            let seq = homview::io::Sequence::open(&s.dir)?;
            let name = seq.name.clone();
            for (label, hmf) in [("homview", true), ("no-hmf", false)] {
                let mut opts = TrackOptions::default();
                opts.tracker.hmf = hmf;
                let bar = indicatif::ProgressBar::new(seq.len() as u64);
                let (rows, sum) = homview::track::track_sequence(&compute, &seq, &opts, &bar)?;
                bar.finish_and_clear();
                let res_dir = out.join("results").join(label);
                homview::io::write_mot_results(&res_dir.join(format!("{name}.txt")), &rows)?;
                println!(
                    "tracked ({label}): {} frames at {:.1} fps, {} tracks",
                    sum.frames,
                    sum.fps(),
                    sum.tracks
                );
                if hmf {
                    // 3. An overlay of every 30th frame.
                    let ov = out.join("overlay");
                    std::fs::create_dir_all(&ov).with_context(|| ov.display().to_string())?;
                    for f in (1..=seq.len() as u32).step_by(30) {
                        let mut img = image::open(&seq.frames[f as usize - 1])?.to_rgb8();
                        let these: Vec<_> = rows.iter().filter(|r| r.frame == f).copied().collect();
                        homview::render::draw_tracks(&mut img, &these);
                        img.save(ov.join(format!("{f:06}.png")))?;
                    }
                    println!("overlays: {}", ov.display());
                }
            }
            // 4. Score both with the evaluator.
            for label in ["homview", "no-hmf"] {
                let report = evaluate_dirs(&EvalRequest {
                    gt_root: data.clone(),
                    res_dir: out.join("results").join(label),
                    seqs: Some(vec![name.clone()]),
                    protocol: Protocol::Default,
                })?;
                let c = report.combined;
                println!(
                    "{label:<8} HOTA {:.3}  IDF1 {:.3}  MOTA {:.3}  IDSW {}  (homview eval --gt-root {} --res-dir {})",
                    c.hota,
                    c.idf1,
                    c.mota,
                    c.idsw,
                    data.display(),
                    out.join("results").join(label).display()
                );
            }
            Ok(())
        }
    }
}

/// A progress bar for `len` frames, labelled `msg`.
fn progress_bar(len: usize, msg: String) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_message(msg);
    bar
}
