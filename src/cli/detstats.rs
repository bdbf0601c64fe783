//! `homview detstats PATH...`: what a detector is like against the truth (see
//! [`homview::eval::detector`]), for labelled sequences with their detections.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use homview::eval::detector::DetectorStats;
use homview::io::detections::{DetFormat, FrameSpace};

#[derive(clap::Args)]
pub struct Args {
    /// Labelled sequences (folders with gt/gt.txt), or folders of them.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Detections: a file (one sequence) or a folder of <seq>.txt (any format `track --det`
    /// reads); default: each sequence's det/det.txt.
    #[arg(long)]
    det: Option<PathBuf>,
    /// The format of --det (default: sniffed).
    #[arg(long, value_enum, default_value_t = DetFormat::Auto)]
    det_format: DetFormat,
    /// Also write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let mut dirs = Vec::new();
    for p in &a.paths {
        let (_, seqs) = homview::io::dataset::expand(p)?;
        dirs.extend(seqs);
    }
    if dirs.is_empty() {
        bail!("no sequences in {:?}", a.paths);
    }
    let single = dirs.len() == 1;
    let mut data = Vec::new();
    for d in &dirs {
        let seq = homview::io::Sequence::open(d)?;
        let Some(gt) = &seq.gt_path else {
            bail!(
                "{}: no gt/gt.txt to measure the detections against",
                d.display()
            );
        };
        let truth = homview::io::read_gt(gt, Some(seq.len() as u32))?;
        let (file, format) =
            homview::run::input::locate_detections(&seq, a.det.as_deref(), a.det_format, single)
                .map_err(|e| anyhow::anyhow!(e))?;
        let space = FrameSpace {
            frames: seq.len() as u32,
            width: seq.width,
            height: seq.height,
        };
        let read = homview::run::input::read_detections(&file, format, space, None)
            .with_context(|| file.display().to_string())?;
        for note in read.chosen.iter().chain(&read.notes) {
            eprintln!("homview: {note}");
        }
        data.push((read.rows, truth.rows));
    }
    let stats = DetectorStats::compute(data.iter().map(|(d, g)| (&d[..], &g[..])));
    print!("{}", stats.text());
    if let Some(p) = &a.json {
        homview::io::write_atomic(p, serde_json::to_string_pretty(&stats)?.as_bytes())?;
        println!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
