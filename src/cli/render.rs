//! `homview render`: pictures of a result — boxes with id and class, ground-fixed trails, as
//! PNG frames or an MP4; `--stabilized` draws the mosaic in the first frame's view instead.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    /// The sequence (folder or video).
    seq: PathBuf,
    /// The results file (MOTChallenge or VisDrone columns).
    #[arg(long)]
    results: PathBuf,
    /// A folder (PNG frames), an `.mp4`, or (with --stabilized) a `.png`.
    #[arg(long)]
    out: PathBuf,
    /// Trail length, frames.
    #[arg(long, default_value_t = 30)]
    trail: usize,
    /// Render the stabilized mosaic: frames warped into the first frame's view, trajectories
    /// as ground paths.
    #[arg(long)]
    stabilized: bool,
    /// How classes are named: coco (0-based, a COCO-trained detector), visdrone, numbers (the
    /// default), or a file (one name per line, or ultralytics' data.yaml). Rows without a class
    /// (-1, as MOTChallenge results have) show the id alone.
    #[arg(long, default_value = "numbers")]
    class_names: String,
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let names = homview::render::ClassNames::parse(&a.class_names)?;
    let seq = homview::io::Sequence::open(&a.seq)?;
    let rows = homview::io::read_results(&a.results, Some(seq.len() as u32))?.rows;
    let compute = choice.open()?;
    // The homographies the tracker would use (offline FHE).
    let bar = super::progress_bar(seq.len(), format!("fhe {}", seq.name));
    let fhe = homview::fhe::run_sequence(&compute, &seq, &Default::default(), &mut |d, _| {
        bar.set_position(d as u64)
    })?;
    bar.finish_and_clear();
    if a.stabilized {
        let img = homview::render::render_mosaic(&seq, &rows, &fhe.to_prev, 5, 4096)?;
        img.save(&a.out)
            .with_context(|| format!("writing {}", a.out.display()))?;
    } else {
        homview::render::render_sequence(&seq, &rows, &fhe.to_prev, a.trail, &names, &a.out)?;
    }
    println!("wrote {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}
