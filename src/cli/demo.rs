//! `homview demo`: synthesizes a short drone sequence, tracks it with and without HMF, scores
//! both and draws overlays — the quick start's first command.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use homview::eval::{evaluate_dirs, EvalRequest, Protocol};
use homview::render::ClassNames;
use homview::synth::{self, Preset, SynthConfig};
use homview::track::TrackOptions;

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Where to write the demo's files.
    #[arg(long, default_value = "homview-demo")]
    out: PathBuf,
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let out = a.out;
    let compute = choice.open()?;
    println!("compute: {}", compute.name());
    // 1. Synthesize: a jerky drone flight with exact ground truth.
    let data = out.join("data");
    let cfg = SynthConfig::new(Preset::Jerky, 1, 90, 960, 540);
    let bar = super::progress_bar(cfg.frames, format!("synth {}", cfg.name()));
    let s = synth::generate_with_progress(&cfg, &data, &|done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    println!(
        "synthesized {}: {} frames 960x540, {} ground-truth boxes ({} ids), {} detections",
        s.dir.display(),
        s.frames,
        s.gt_rows,
        s.ids,
        s.det_rows
    );
    // 2. Track it, with HMF and without (plain IoU and no appearance, as ByteTrack associates).
    let seq = homview::io::Sequence::open(&s.dir)?;
    let name = seq.name.clone();
    for (label, hmf) in [("homview", true), ("no-hmf", false)] {
        let mut opts = TrackOptions::default();
        opts.tracker.hmf = hmf;
        opts.tracker.vcil = hmf;
        let bar = super::progress_bar(seq.len(), format!("track {label}"));
        let (rows, sum) = homview::run::track_sequence(&compute, &seq, &opts, &mut |done, _| {
            bar.set_position(done as u64)
        })?;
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
            // 3. Pictures: every frame with ids and ground-fixed trails as an MP4 (PNG
            // frames when ffmpeg is missing), and the stabilized mosaic.
            let video = out.join("homview.mp4");
            match homview::render::render_sequence(
                &seq,
                &rows,
                &sum.homographies,
                30,
                &ClassNames::Visdrone,
                &video,
            ) {
                Ok(()) => println!("video: {}", video.display()),
                Err(e) => {
                    let frames = out.join("overlay");
                    eprintln!(
                        "homview: {e}; writing PNG frames to {} instead",
                        frames.display()
                    );
                    homview::render::render_sequence(
                        &seq,
                        &rows,
                        &sum.homographies,
                        30,
                        &ClassNames::Visdrone,
                        &frames,
                    )?;
                }
            }
            let mosaic = out.join("mosaic.png");
            homview::render::render_mosaic(&seq, &rows, &sum.homographies, 5, 2048)?
                .save(&mosaic)
                .with_context(|| mosaic.display().to_string())?;
            println!("stabilized mosaic: {}", mosaic.display());
        }
    }
    // 4. Score both with the evaluator.
    for label in ["homview", "no-hmf"] {
        let report = evaluate_dirs(&EvalRequest {
            gt_root: data.clone(),
            res_dir: out.join("results").join(label),
            seqs: Some(vec![name.clone()]),
            protocol: Protocol::Default,
            allow_missing: false,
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
    Ok(ExitCode::SUCCESS)
}
