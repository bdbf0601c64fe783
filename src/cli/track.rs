//! `homview track`: tracks each sequence folder and writes `OUT_DIR/<seq>.txt`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use homview::track::TrackOptions;

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Sequence folders (MOTChallenge layout with det/det.txt, or a folder of frames with
    /// det/det.txt).
    #[arg(required = true)]
    seq_dirs: Vec<PathBuf>,
    /// Where <seq>.txt results are written.
    #[arg(long)]
    out_dir: PathBuf,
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
    /// Replace results files that already exist (without it, existing results are an error).
    #[arg(long)]
    force: bool,
}

/// Checks everything that can be checked before any tracking: the output folder, every
/// sequence opens, results names are plain and distinct, nothing is overwritten without
/// `--force`. Returns the sequences with their results file names.
fn prepare(a: &Args) -> anyhow::Result<Vec<(homview::io::Sequence, String)>> {
    if a.out_dir.exists() && !a.out_dir.is_dir() {
        bail!("--out-dir {}: exists and is not a folder", a.out_dir.display());
    }
    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("--out-dir {}: cannot create it", a.out_dir.display()))?;
    let mut out = Vec::new();
    let mut seen: std::collections::HashMap<String, PathBuf> = Default::default();
    for dir in &a.seq_dirs {
        let seq = homview::io::Sequence::open(dir)?;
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
        let targets = [
            a.out_dir.join(&file),
            a.out_dir.join("visdrone").join(&file),
        ];
        for t in &targets[..if a.visdrone { 2 } else { 1 }] {
            if t.exists() && !a.force {
                bail!(
                    "{} exists (pass --force to replace results files)",
                    t.display()
                );
            }
        }
        out.push((seq, file));
    }
    Ok(out)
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
    let sequences = prepare(&a)?;
    let compute = choice.open()?;
    let opts = TrackOptions {
        tracker: config.track.clone(),
        fhe: config.fhe_config(),
        use_fhe: !a.no_fhe,
        embeddings: match &a.embeddings {
            Some(p) => Some(std::sync::Arc::new(
                homview::appearance::embeddings::Embeddings::read(p)?,
            )),
            None => None,
        },
    };
    let mut totals = (0usize, 0f64);
    for (seq, file) in &sequences {
        let dir = &seq.dir;
        let bar = super::progress_bar(seq.len(), format!("track {}", seq.name));
        let (rows, s) = homview::track::track_sequence(&compute, seq, &opts, &mut |done, _| {
            bar.set_position(done as u64)
        })
        .with_context(|| format!("tracking {}", dir.display()))?;
        bar.finish_and_clear();
        for note in &s.input_notes {
            eprintln!("homview: warning: {note}");
        }
        let out = a.out_dir.join(file);
        homview::io::write_mot_results(&out, &rows)?;
        if a.visdrone {
            homview::io::write_visdrone_results(&a.out_dir.join("visdrone").join(file), &rows)?;
        }
        println!(
            "{}: {} frames in {:.2} s ({:.1} fps, decoding included), {} tracks, {} homography fallbacks; ms/frame: decode wait {:.2}, homography {:.2}, appearance {:.2}, hmf {:.2}, assign {:.2} -> {}",
            seq.name, s.frames, s.seconds, s.fps(), s.tracks, s.fallbacks, s.ms_decode, s.ms_homography, s.ms_appearance, s.ms_hmf, s.ms_assign, out.display()
        );
        totals.0 += s.frames;
        totals.1 += s.seconds;
    }
    if a.seq_dirs.len() > 1 {
        println!(
            "all: {} frames in {:.2} s ({:.1} fps)",
            totals.0,
            totals.1,
            totals.0 as f64 / totals.1.max(1e-9)
        );
    }
    Ok(ExitCode::SUCCESS)
}
