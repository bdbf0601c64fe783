//! `homview homography`: the key-frame homography between two images; exit status 3 when the
//! estimate fails.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::geometry::BoxLTWH;

use super::ComputeChoice;

/// Exit status of an estimate that failed its gates.
const ESTIMATE_FAILED: u8 = 3;

#[derive(clap::Args)]
pub struct Args {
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
}

fn load(p: &Path) -> anyhow::Result<(Vec<u32>, usize, usize)> {
    let f = homview::io::frames::decode_image(p, None)?;
    Ok((
        homview::features::pyramid::pack_rgba(&f.rgba),
        f.width as usize,
        f.height as usize,
    ))
}

fn boxes(p: &Option<PathBuf>) -> anyhow::Result<Vec<BoxLTWH>> {
    Ok(match p {
        Some(p) => homview::io::read_detections(p, None)?
            .rows
            .iter()
            .map(|d| d.bbox)
            .collect(),
        None => Vec::new(),
    })
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    let compute = choice.open()?;
    let (img_a, wa, ha) = load(&a.img_a)?;
    let (img_b, wb, hb) = load(&a.img_b)?;
    let mut he = KeyframeEstimator::new(&compute, HeConfig::default());
    let fa = he.features(&img_a, wa, ha)?;
    let fb = he.features(&img_b, wb, hb)?;
    let e = he.estimate(&fa, &fb, &boxes(&a.boxes_a)?, &boxes(&a.boxes_b)?, wa, ha)?;
    let m = e.h.to_row_major();
    if a.json {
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
    let _ = (wb, hb);
    Ok(if e.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(ESTIMATE_FAILED)
    })
}
