//! The appearance threshold fitted to how alike the objects look
//! (`track.appearance_threshold_auto`), frame by frame on hand-made detections and descriptors
//! (CPU twins): pairs of overlapping boxes, so that each track is paired with its neighbour's
//! detection too. Where every object has the same descriptor the threshold rises (to its cap);
//! where each has its own it stays at `appearance_threshold`, as it does with the setting off.

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

/// The threshold in use after 30 frames of 60 pairs, with every descriptor the same
/// (`alike`) or each object's its own.
fn threshold_after(alike: bool, auto: bool) -> f32 {
    let cfg = TrackerConfig {
        appearance_threshold_auto: auto,
        ..TrackerConfig::default()
    };
    let mut core = TrackerCore::new(cfg);
    core.set_frame_size(2000, 2000);
    let mut dets = Vec::new();
    let mut app = Vec::new();
    for k in 0..120usize {
        let (pair, second) = (k / 2, k % 2);
        dets.push(Detection {
            frame: 1,
            bbox: BoxLTWH {
                // The second of a pair 10 px right of the first: IoU 1/3.
                left: 40.0 + 60.0 * (pair % 20) as f64 + 10.0 * second as f64,
                top: 40.0 + 60.0 * (pair / 20) as f64,
                width: 20.0,
                height: 20.0,
            },
            score: 0.9,
            class: 1,
        });
        // Alike: one descriptor for all; else a basis vector of a 128-dimensional space each.
        let mut d = vec![0.05f32; 128];
        d[if alike { 0 } else { k }] = 1.0;
        app.push(d);
    }
    for t in 0..30 {
        core.step_with_appearance(
            &Compute::Cpu,
            t,
            &Homography::identity(),
            &dets,
            Some(&app),
            (0.0, 0.0),
        )
        .expect("step");
    }
    core.appearance_threshold()
}

#[test]
fn the_threshold_rises_where_the_objects_look_alike_and_only_there() {
    let configured = TrackerConfig::default().appearance_threshold;
    assert_eq!(threshold_after(true, false), configured);
    assert_eq!(threshold_after(false, true), configured);
    let raised = threshold_after(true, true);
    assert!(raised > configured + 0.1, "{raised}");
}
