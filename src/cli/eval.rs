//! `homview eval`: HOTA, CLEAR and Identity metrics as TrackEval defines them.

use std::path::PathBuf;
use std::process::ExitCode;

use homview::eval::{evaluate_dirs, EvalRequest, Protocol};

#[derive(clap::Args)]
pub struct Args {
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
    /// Score a missing results file as an empty tracker (a warning) instead of an error.
    #[arg(long)]
    allow_missing: bool,
    /// Also classify each identity switch (swap while tracked / taken by an existing track
    /// after a gap / a new track) and count fragmentations, per sequence (and class); in the
    /// JSON too.
    #[arg(long)]
    explain: bool,
    /// Also write a self-contained HTML report here: the metric table, bar charts per sequence
    /// and of the switch classes, and a gallery of identity switches (crops from the
    /// sequences' frames where they are there).
    #[arg(long)]
    html: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let mut report = evaluate_dirs(&EvalRequest {
        gt_root: a.gt_root.clone(),
        res_dir: a.res_dir,
        seqs: a.seqs,
        protocol: a.protocol,
        allow_missing: a.allow_missing,
    })?;
    for w in &report.warnings {
        eprintln!("homview: warning: {w}");
    }
    print!("{}", report.table());
    if a.explain {
        print!("\n{}", report.explain());
    }
    if let Some(path) = &a.html {
        let page = homview::eval::html::html_report(&report, &a.gt_root);
        homview::io::write_atomic(path, page.as_bytes())?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = a.json {
        let text = serde_json::to_string_pretty(&report)?;
        homview::io::write_atomic(&path, text.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
