//! Days without a restart: a synthetic endless source (objects that appear, cross the view and
//! leave, forever) stepped through the live tracker for 200,000 frames
//! (`HOMVIEW_ENDURANCE_FRAMES=1000000` for the million of the issue, about 2 minutes here). Memory stays flat (lost
//! tracks are pruned, nothing grows per frame), live tracks stay bounded, and ids only grow.
//! (Time per frame over the same run is measured by `cargo run --release --example endurance`,
//! not here: timings do not belong in tests.)

use homview::gpu::{Backend, Compute};
use homview::synth::endless::EndlessScene;
use homview::track::TrackerConfig;
use homview::Engine;

/// Resident memory of this process, bytes (Linux `/proc/self/statm`).
fn rss() -> u64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: u64 = s.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

#[test]
fn an_endless_source_keeps_memory_flat_and_ids_growing() {
    let frames: u32 = std::env::var("HOMVIEW_ENDURANCE_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000)
        .max(20_000);
    let engine = Engine::from_compute(Compute::open(Backend::Cpu, None).unwrap());
    // Detections only: no pixels (HMF and VCIL off), so many frames take little time.
    let cfg = TrackerConfig {
        hmf: false,
        vcil: false,
        ..TrackerConfig::default()
    };
    let mut tracker = engine.tracker(cfg, 640, 480);
    let mut scene = EndlessScene::new(30);
    let (mut max_id, mut max_live) = (0u32, 0usize);
    let mut memory = Vec::new();
    for frame in 1..=frames {
        let dets = scene.frame();
        let tracks = tracker.step(&[], &dets).unwrap();
        for t in tracks {
            assert!(t.id >= 1 && t.bbox.iter().all(|v| v.is_finite()));
            max_id = max_id.max(t.id);
        }
        max_live = max_live.max(tracks.len());
        if frame % (frames / 10) == 0 {
            memory.push(rss());
        }
    }
    // Every object got tracks over the run (ids keep growing: about one object every 4
    // frames), and no frame reports more tracks than there can be objects and coasting ones.
    eprintln!("{frames} frames: ids up to {max_id}, at most {max_live} tracks a frame, resident memory every tenth: {memory:?}");
    assert!(max_id > frames / 10, "ids reached {max_id}");
    assert!(max_live <= 60, "{max_live} tracks in one frame");
    // Memory after the first tenth stays within 10 MB.
    let (first, last) = (memory[0], *memory.iter().max().unwrap());
    assert!(
        last < first + 10 * 1024 * 1024,
        "memory grew from {first} to {last} bytes: {memory:?}"
    );
}
