//! Time and memory per frame of the live tracker over a long run on the endless synthetic
//! source (detections only): `cargo run --release --example endurance [FRAMES]` (default
//! 10^6). Prints, per tenth of the run, the mean ms per frame and the resident memory.

use homview::gpu::{Backend, Compute};
use homview::synth::endless::EndlessScene;
use homview::track::TrackerConfig;
use homview::Engine;

fn rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = s
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .unwrap_or(0.0);
    pages * 4096.0 / 1e6
}

fn main() {
    let frames: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000)
        .max(10);
    let engine = Engine::from_compute(Compute::open(Backend::Cpu, None).expect("CPU twins"));
    let cfg = TrackerConfig {
        hmf: false,
        vcil: false,
        ..TrackerConfig::default()
    };
    let mut tracker = engine.tracker(cfg, 640, 480);
    let mut scene = EndlessScene::new(30);
    let mut t = std::time::Instant::now();
    let mut max_id = 0;
    for frame in 1..=frames {
        let dets = scene.frame();
        for tr in tracker.step(&[], &dets).expect("valid detections") {
            max_id = max_id.max(tr.id);
        }
        if frame % (frames / 10) == 0 {
            let ms = t.elapsed().as_secs_f64() * 1e3 / (frames / 10) as f64;
            println!(
                "frames {frame:>8}: {ms:.4} ms/frame, resident {:.1} MB, ids up to {max_id}",
                rss_mb()
            );
            t = std::time::Instant::now();
        }
    }
}
