//! Runs the live (online) tracker, `Tracker::step`, frame by frame over a sequence folder and
//! writes its per-frame output in MOTChallenge results format. Used to record the online path's
//! output before and after a change (byte-identical check):
//! `cargo run --release --example online_dump -- SEQ_DIR OUT.txt [cpu|gpu|auto]`.

use homview::detection::Detection;
use homview::detection::TrackRow;
use homview::geometry::BoxLTWH;
use homview::gpu::{Backend, Compute};
use homview::run::Tracker;
use homview::track::TrackerConfig;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(
        args.len() >= 3,
        "usage: online_dump SEQ_DIR OUT.txt [cpu|gpu|auto]"
    );
    let backend = match args.get(3).map(String::as_str) {
        Some("cpu") => Backend::Cpu,
        Some("gpu") => Backend::Gpu,
        _ => Backend::Auto,
    };
    let compute = Compute::open(backend, None)?;
    let seq = homview::io::Sequence::open(std::path::Path::new(&args[1]))?;
    let det = seq
        .det_path
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("no det/det.txt"))?;
    let mut dets: Vec<Vec<Detection>> = vec![Vec::new(); seq.len()];
    for d in homview::io::read_detections(det, Some(seq.len() as u32))?.rows {
        dets[d.frame as usize - 1].push(d);
    }
    let mut tracker = Tracker::new(
        &compute,
        TrackerConfig::default(),
        seq.width as usize,
        seq.height as usize,
    );
    let mut rows = Vec::new();
    for (i, path) in seq.frames.iter().enumerate() {
        let frame =
            homview::io::frames::decode_frame(path, i as u32 + 1, Some((seq.width, seq.height)))?;
        for t in tracker.step(&frame.rgba, &dets[i])? {
            rows.push(TrackRow {
                frame: i as u32 + 1,
                id: t.id,
                // The box as reported (filtered, with `track.filtered_boxes`).
                bbox: BoxLTWH {
                    left: t.reported[0] as f64,
                    top: t.reported[1] as f64,
                    width: (t.reported[2] - t.reported[0]) as f64,
                    height: (t.reported[3] - t.reported[1]) as f64,
                },
                score: t.score,
                class: t.class,
            });
        }
    }
    homview::io::write_mot_results(std::path::Path::new(&args[2]), &rows)?;
    println!("{} rows", rows.len());
    Ok(())
}
