//! `homview fhe`: the per-frame homographies the tracker would use, in `homography.txt` format.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use homview::fhe::{FheConfig, Interp, Mode, Source};

use super::ComputeChoice;

#[derive(clap::Args)]
pub struct Args {
    seq_dir: PathBuf,
    /// Key-frame interval.
    #[arg(long, default_value_t = 10)]
    h: usize,
    #[arg(long, value_enum, default_value_t = Mode::Offline)]
    mode: Mode,
    /// How frames between key frames are derived.
    #[arg(long, value_enum, default_value_t = Interp::Fit)]
    interp: Interp,
    /// Re-estimate a key homography on the ground plane where the dominant plane does not
    /// explain the footprints (`fhe.ground_plane`, off by default).
    #[arg(long)]
    ground_plane: bool,
    /// Run the quick guided search on the tracking level, as before issue 31
    /// (`fhe.quick_search_level0` false).
    #[arg(long)]
    no_finest_quick_search: bool,
    /// The homographies as the tracker used them: the whole tracker runs over the sequence's
    /// `det/det.txt` (default settings), so the frames whose motion came from the boxes
    /// (`track.box_motion`) are theirs, and they are named. A sequence without frames needs
    /// this (the boxes give every frame's motion).
    #[arg(long)]
    tracked: bool,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(choice: &ComputeChoice, a: Args) -> anyhow::Result<ExitCode> {
    if a.h == 0 {
        bail!("--h must be at least 1");
    }
    let compute = choice.open()?;
    let seq = homview::io::Sequence::open(&a.seq_dir)?;
    let cfg = FheConfig {
        h: a.h,
        mode: a.mode,
        interp: a.interp,
        ground_plane: a.ground_plane,
        quick_search_level0: !a.no_finest_quick_search,
        ..FheConfig::default()
    };
    if a.tracked {
        return tracked(&compute, &seq, cfg, &a.out);
    }
    if seq.is_frameless() {
        bail!(
            "{}: no frames (its image folder is absent); `--tracked` gives the camera motion from the boxes",
            seq.dir.display()
        );
    }
    let t = std::time::Instant::now();
    let bar = super::progress_bar(seq.len(), format!("fhe {}", seq.name));
    let r = homview::fhe::run_sequence(&compute, &seq, &cfg, &mut |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    homview::io::write_atomic(&a.out, r.to_text().as_bytes())?;
    let st = r.stats();
    println!(
        "wrote {}: {} frames in {:.2} s ({:.1} fps incl. decoding); key frames {} ({:.1} ms each), derived {} ({:.1} ms each), fallbacks {}",
        a.out.display(),
        r.to_prev.len(),
        secs,
        r.to_prev.len() as f64 / secs,
        st.key_frames,
        st.key_ms,
        st.derived_frames,
        st.derived_ms,
        st.fallbacks
    );
    // Where the key homographies were wrong around the objects (see fhe::ground).
    let judged: Vec<(u32, f64, f64, bool)> = r
        .diags
        .iter()
        .filter_map(|d| {
            let f = d.footprint?;
            Some((
                d.frame,
                f.inlier_ratio()?,
                f.median_residual_px,
                f.ground_plane,
            ))
        })
        .collect();
    if let Some(worst) = judged.iter().min_by(|a, b| a.1.total_cmp(&b.1)) {
        let mean = judged.iter().map(|j| j.1).sum::<f64>() / judged.len() as f64;
        let median_px = judged.iter().map(|j| j.2).sum::<f64>() / judged.len() as f64;
        println!(
            "footprint support on {} key frames: mean share explained {:.3} (lowest {:.3} at frame {}), mean median residual {:.2} px; ground plane re-estimated on {}",
            judged.len(),
            mean,
            worst.1,
            worst.0,
            median_px,
            judged.iter().filter(|j| j.3).count()
        );
    }
    for d in r
        .diags
        .iter()
        .filter(|d| d.source.is_fallback() || d.source == Source::Rekey)
    {
        println!("  frame {}: {:?} ({} points)", d.frame, d.source, d.points);
    }
    Ok(ExitCode::SUCCESS)
}

/// `--tracked`: the tracker over the sequence's detections, its homographies written as used.
fn tracked(
    compute: &homview::gpu::Compute,
    seq: &homview::io::Sequence,
    fhe: FheConfig,
    out: &std::path::Path,
) -> anyhow::Result<ExitCode> {
    let Some(det_path) = &seq.det_path else {
        bail!(
            "{}: no det/det.txt, which `--tracked` needs (the boxes' motion comes from the tracks)",
            seq.dir.display()
        );
    };
    let read = homview::io::read_detections(det_path, Some(seq.len() as u32))?;
    let notes = read.report(det_path);
    let mode = fhe.mode;
    let opts = homview::track::TrackOptions {
        fhe,
        ..homview::track::TrackOptions::from_config(
            &homview::Config::default(),
            Some(seq.frame_rate),
        )
    };
    let t = std::time::Instant::now();
    let bar = super::progress_bar(seq.len(), format!("fhe --tracked {}", seq.name));
    let mut progress = |done: usize, _: usize| bar.set_position(done as u64);
    let (_, summary) = match mode {
        Mode::Offline => {
            homview::run::track_detections(compute, seq, read.rows, notes, &opts, &mut progress)?
        }
        Mode::Online => {
            homview::run::track_online(compute, seq, read.rows, notes, &opts, &mut progress)?
        }
    };
    bar.finish_and_clear();
    let normalized: Vec<_> = summary
        .homographies
        .iter()
        .map(|h| h.normalized())
        .collect();
    homview::io::write_atomic(out, homview::io::homography_txt(&normalized, 12).as_bytes())?;
    let boxes: Vec<u32> = summary
        .sources
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_some_and(|s| s == Source::Boxes))
        .map(|(i, _)| i as u32 + 1)
        .collect();
    println!(
        "wrote {}: {} frames as tracked in {:.2} s; from the boxes {}, stand-ins {}",
        out.display(),
        normalized.len(),
        t.elapsed().as_secs_f64(),
        boxes.len(),
        summary.fallbacks
    );
    if !boxes.is_empty() {
        println!("  from the boxes: frames {}", ranges(&boxes));
    }
    Ok(ExitCode::SUCCESS)
}

/// Ascending frame numbers as runs: `2-5, 9, 12-13`.
fn ranges(frames: &[u32]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut k = 0;
    while k < frames.len() {
        let mut e = k;
        while e + 1 < frames.len() && frames[e + 1] == frames[e] + 1 {
            e += 1;
        }
        out.push(match e > k {
            true => format!("{}-{}", frames[k], frames[e]),
            false => frames[k].to_string(),
        });
        k = e + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn frame_numbers_are_written_as_runs() {
        assert_eq!(super::ranges(&[2, 3, 4, 5, 9, 12, 13]), "2-5, 9, 12-13");
        assert_eq!(super::ranges(&[7]), "7");
        assert_eq!(super::ranges(&[]), "");
    }
}
