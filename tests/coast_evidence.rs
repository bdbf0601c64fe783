//! Coasting by evidence (`track.coast_evidence`), frame by frame on hand-made detections (CPU
//! twins, no appearance): objects seen for four frames and missed for four. Where they keep
//! moving while unseen, coasting's box is where they are found again and coasting goes on;
//! where they stop while unseen, coasting's box misses them by a box or more, and once twenty
//! of them were found again so, no lost track is coasted any more. Without the evidence both
//! coast alike.

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

/// Objects on a row, 100 px apart, 20 px boxes.
const OBJECTS: usize = 10;
/// Frames seen, then frames missed, in each cycle.
const SEEN: usize = 4;
const MISSED: usize = 4;
const CYCLES: usize = 10;
/// Pixels an object moves per frame when it moves.
const SPEED: f64 = 4.0;

/// The x of object 0's box in frame `t`: it moves while seen; while unseen it moves on
/// (`moves_unseen`) or waits.
fn left(t: usize, moves_unseen: bool) -> f64 {
    let cycle = SEEN + MISSED;
    let (done, phase) = (t / cycle, t % cycle);
    let moving_frames = if moves_unseen {
        t
    } else {
        // Each finished cycle moved SEEN - 1 steps between its first and last seen frame, and
        // the object waited from there; this cycle has moved as far as its phase allows.
        done * (SEEN - 1) + phase.min(SEEN - 1)
    };
    50.0 + SPEED * moving_frames as f64
}

/// Coasted rows (reported with score 0 and no detection) in the second half of the frames.
fn coasted_rows(moves_unseen: bool, evidence: bool) -> usize {
    let cfg = TrackerConfig {
        vcil: false,
        coast_evidence: evidence,
        // Found again wherever it waited: only coasting's own box is judged here.
        reappear_gate: 0.0,
        reid_radius: 3.0,
        ..TrackerConfig::default()
    };
    let mut core = TrackerCore::new(cfg);
    core.set_frame_size(1200, 1200);
    let frames = CYCLES * (SEEN + MISSED);
    let mut coasted = 0;
    for t in 0..frames {
        let seen = t % (SEEN + MISSED) < SEEN;
        let dets: Vec<Detection> = (0..OBJECTS)
            .filter(|_| seen)
            .map(|k| Detection {
                frame: t as u32 + 1,
                bbox: BoxLTWH {
                    left: left(t, moves_unseen),
                    top: 50.0 + 100.0 * k as f64,
                    width: 20.0,
                    height: 20.0,
                },
                score: 0.9,
                class: 1,
            })
            .collect();
        let out = core
            .step(&Compute::Cpu, t, &Homography::identity(), &dets)
            .expect("step");
        if t >= frames / 2 {
            coasted += out
                .iter()
                .filter(|tr| tr.detection.is_none() && tr.score == 0.0)
                .count();
        }
    }
    coasted
}

#[test]
fn lost_tracks_coast_only_while_coasting_is_measured_to_hit() {
    let full = (CYCLES / 2) * OBJECTS * MISSED;
    // Without the evidence every object coasts through every gap, moving or waiting.
    assert_eq!(coasted_rows(true, false), full);
    assert_eq!(coasted_rows(false, false), full);
    // With it: the moving objects are where coasting puts them, so they still coast ...
    assert_eq!(coasted_rows(true, true), full);
    // ... the waiting ones are not, and once that is measured they coast no more.
    assert_eq!(coasted_rows(false, true), 0);
}
