//! Per-frame time of the live `Tracker::step` on a sequence, frames decoded beforehand (the
//! Rust side of the Python binding's overhead measurement, python/examples/overhead.py):
//! `cargo run --release --example step_timing -- SEQ_DIR [cpu|gpu]`.

use homview::gpu::{Backend, Compute};
use homview::run::Tracker;
use homview::track::TrackerConfig;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 2, "usage: step_timing SEQ_DIR [cpu|gpu]");
    let backend = if args.get(2).map(String::as_str) == Some("gpu") {
        Backend::Gpu
    } else {
        Backend::Cpu
    };
    let compute = Compute::open(backend, None)?;
    let seq = homview::io::Sequence::open(std::path::Path::new(&args[1]))?;
    let det = seq
        .det_path
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("no det/det.txt"))?;
    let mut dets = vec![Vec::new(); seq.len()];
    for d in homview::io::read_detections(det, Some(seq.len() as u32))?.rows {
        dets[d.frame as usize - 1].push(d);
    }
    let frames: Vec<Vec<u8>> = seq
        .prefetch(4)
        .map(|f| f.map(|f| f.rgba.into_bytes()))
        .collect::<Result<_, _>>()?;
    let mut best = f64::MAX;
    for _ in 0..3 {
        let mut tracker = Tracker::new(
            &compute,
            TrackerConfig::default(),
            seq.width as usize,
            seq.height as usize,
        );
        let t0 = std::time::Instant::now();
        for (f, d) in frames.iter().zip(&dets) {
            tracker.step(f, d)?;
        }
        best = best.min(t0.elapsed().as_secs_f64() * 1e3 / frames.len() as f64);
    }
    let mean = dets.iter().map(Vec::len).sum::<usize>() as f64 / dets.len() as f64;
    println!("rust Tracker::step: {best:.3} ms/frame (best of 3), {mean:.0} detections per frame");
    Ok(())
}
