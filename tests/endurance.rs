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

/// A car moving 12 px a frame, detected in frames 1-12, then 5 frames dropped by the source:
/// told of the gap (`skip`), the motion model predicts it 6 steps on and keeps its id; stepped
/// as if the next frame came at once, the prediction lags 60 px behind and a new track starts.
#[test]
fn a_skipped_gap_is_a_longer_step_for_the_motion_model() {
    use homview::geometry::BoxLTWH;
    use homview::Detection;
    let engine = Engine::from_compute(Compute::open(Backend::Cpu, None).unwrap());
    let cfg = TrackerConfig {
        hmf: false,
        vcil: false,
        ..TrackerConfig::default()
    };
    let car = |frame: u32| Detection {
        frame,
        bbox: BoxLTWH {
            left: 20.0 + 12.0 * frame as f64,
            top: 200.0,
            width: 36.0,
            height: 18.0,
        },
        score: 0.9,
        class: 4,
    };
    let mut ids = Vec::new();
    for told in [true, false] {
        let mut tracker = engine.tracker(cfg.clone(), 640, 480);
        let mut first = 0;
        for f in 1..=12 {
            let t = tracker.step(&[], &[car(f)]).unwrap();
            if f == 12 {
                first = t[0].id;
            }
        }
        if told {
            tracker.skip(5).unwrap();
        }
        let after = tracker.step(&[], &[car(18)]).unwrap();
        let id = after.iter().find(|t| t.detection == Some(0)).map(|t| t.id);
        ids.push((first, id));
    }
    let (told, untold) = (ids[0], ids[1]);
    assert_eq!(told.1, Some(told.0), "told of the gap: {ids:?}");
    assert_ne!(untold.1, Some(untold.0), "not told: {ids:?}");
    // With a latency, skipping is refused (a late decision needs every frame).
    let mut late = engine.tracker(cfg, 640, 480).with_latency(3);
    assert!(late.skip(1).is_err());
}
