//! The camera path's tests.

use super::*;
use crate::geometry::BoxLTWH;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn shift(x: f64, y: f64) -> Homography {
    Homography::from_rows([[1.0, 0.0, x], [0.0, 1.0, y], [0.0, 0.0, 1.0]])
}

/// Mean distance between where two motions take the centre of a 960 x 540 frame.
fn centre_error(a: &Homography, b: &Homography) -> f64 {
    let (p, q) = (
        a.apply(480.0, 270.0).unwrap(),
        b.apply(480.0, 270.0).unwrap(),
    );
    ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
}

/// The frame size of these tests' sequences.
const FRAME: (f64, f64) = (960.0, 540.0);

/// `n` frames' sources as the image gives them: the first, then derived frames.
fn measured(n: usize) -> Vec<Option<Source>> {
    let mut sources = vec![Some(Source::Derived); n];
    sources[0] = Some(Source::First);
    sources
}

/// `n` frames' motions: the identity for the first, `step(t)` for frame `t` after it.
fn path(n: usize, mut step: impl FnMut(usize) -> Homography) -> Vec<Homography> {
    (0..n)
        .map(|t| match t {
            0 => Homography::identity(),
            t => step(t),
        })
        .collect()
}

fn mean_error(est: &[Homography], truth: &[Homography]) -> f64 {
    let e: f64 = est.iter().zip(truth).map(|(a, b)| centre_error(a, b)).sum();
    e / est.len() as f64
}

#[test]
fn smoothing_takes_one_frames_noise_out_of_a_pan_and_keeps_its_kick() {
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    // A pan of 2 px a frame that kicks to 12 px at frame 40, each frame's estimate off by
    // about half a pixel.
    let truth = path(80, |t| match t {
        t if t < 40 => shift(2.0, 0.5),
        _ => shift(12.0, -3.0),
    });
    let mut est: Vec<Homography> = truth
        .iter()
        .enumerate()
        .map(|(t, h)| {
            let noise = (rng.random_range(-0.8..0.8), rng.random_range(-0.8..0.8));
            let m = h.0;
            match t {
                0 => *h,
                _ => shift(m[(0, 2)] + noise.0, m[(1, 2)] + noise.1),
            }
        })
        .collect();
    let before = mean_error(&est, &truth);
    let boxes = vec![true; est.len()];
    let changed = smooth_box_motion(&mut est, &boxes, &[], 960.0, 540.0);
    assert_eq!(changed, 79, "every frame after the first is smoothed");
    assert!(est[0] == Homography::identity(), "the first frame stays");
    let after = mean_error(&est, &truth);
    assert!(after < 0.6 * before, "error {before} -> {after}");
    // Either side of the kick, each frame keeps its own side's motion.
    for t in [38, 39, 40, 41] {
        let e = centre_error(&est[t], &truth[t]);
        assert!(e < 0.8, "frame {t} off by {e} px: smoothed across the kick");
    }
}

#[test]
fn a_precise_motion_that_changes_every_frame_is_not_smoothed_away() {
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    // A shaking camera seen through many boxes: each frame's motion differs by about a
    // pixel from the last and is known to a few hundredths.
    let truth = path(60, |_| {
        shift(rng.random_range(0.0..2.0), rng.random_range(-1.0..1.0))
    });
    let mut est = truth.clone();
    let boxes = vec![true; 60];
    let noise = vec![Some(0.02); 60];
    smooth_box_motion(&mut est, &boxes, &noise, 960.0, 540.0);
    let after = mean_error(&est, &truth);
    assert!(
        after < 0.05,
        "{after} px: the camera's own shake smoothed away"
    );
    // The same path called noisy (0.5 px a frame) is smoothed.
    let mut noisy = truth.clone();
    smooth_box_motion(&mut noisy, &boxes, &vec![Some(0.5); 60], 960.0, 540.0);
    assert!(mean_error(&noisy, &truth) > 0.2);
}

#[test]
fn smoothing_leaves_measured_frames_alone() {
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    let mut est: Vec<Homography> = (0..40)
        .map(|_| shift(rng.random_range(1.0..3.0), rng.random_range(-1.0..1.0)))
        .collect();
    let copy = est.clone();
    assert_eq!(
        smooth_box_motion(&mut est, &[false; 40], &[], 960.0, 540.0),
        0
    );
    assert_eq!(est, copy);
    // Boxes on every other run of five: the others stay bit for bit.
    let boxes: Vec<bool> = (0..40).map(|t| (t / 5) % 2 == 1).collect();
    smooth_box_motion(&mut est, &boxes, &[], 960.0, 540.0);
    for t in (0..40).filter(|&t| !boxes[t]) {
        assert_eq!(est[t], copy[t], "frame {t}");
    }
}

/// Ten objects walking in straight lines under a still camera, seen exactly in every frame.
fn walkers(frames: u32) -> (Vec<TrackRow>, Vec<bool>) {
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    let mut rows = Vec::new();
    for id in 1..=10 {
        let (x, y) = (rng.random_range(50.0..800.0), rng.random_range(50.0..400.0));
        let (vx, vy) = (rng.random_range(-2.0..2.0), rng.random_range(-1.0..1.0));
        for f in 1..=frames {
            let t = f as f64;
            rows.push(TrackRow {
                frame: f,
                id,
                bbox: BoxLTWH {
                    left: x + vx * t,
                    top: y + vy * t,
                    width: 30.0,
                    height: 20.0,
                },
                score: 0.9,
                class: 1,
            });
        }
    }
    let detected = vec![true; rows.len()];
    (rows, detected)
}

#[test]
fn refit_puts_a_frames_wrong_motion_right_from_the_tracks() {
    let (rows, detected) = walkers(40);
    let mut to_prev = vec![Homography::identity(); 40];
    // Frame 21 (index 20) said to have moved by (3, -2), frame 22 said to have moved back.
    to_prev[20] = shift(3.0, -2.0);
    to_prev[21] = shift(-3.0, 2.0);
    let refit = vec![true; 40];
    let mut noise = vec![None; 40];
    let corrected = refit_from_tracks(&rows, &detected, &mut to_prev, &refit, &mut noise);
    assert!(corrected > 0);
    // Exact detections: each frame's own noise said to be (nearly) none.
    assert!(noise[20].is_some_and(|n| n < 0.05), "{:?}", noise[20]);
    for (t, h) in to_prev.iter().enumerate() {
        let e = centre_error(h, &Homography::identity());
        assert!(e < 0.1, "frame {t}: {e} px from the still camera");
    }
}

#[test]
fn a_sequence_the_image_measured_is_left_exactly_as_it_was() {
    let (rows, detected) = walkers(30);
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    let mut to_prev: Vec<Homography> = (0..30)
        .map(|_| shift(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)))
        .collect();
    let copy = to_prev.clone();
    let mut sources = measured(30);
    sources[10] = Some(Source::Key);
    let changes = place_camera(&rows, &detected, &mut to_prev, &sources, FRAME, false);
    assert_eq!(changes, CameraPathChanges::default());
    assert_eq!(to_prev, copy);
}

#[test]
fn an_image_motion_judged_worse_than_the_boxes_is_refit_on_every_frame() {
    let (rows, detected) = walkers(30);
    let mut rng = ChaCha8Rng::seed_from_u64(rand::random());
    // The camera is still; the image's motion is off by up to a pixel a frame.
    let mut to_prev = path(30, |_| {
        shift(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
    });
    let copy = to_prev.clone();
    let changes = place_camera(&rows, &detected, &mut to_prev, &measured(30), FRAME, true);
    assert!(changes.every_frame && changes.refit == 29, "{changes:?}");
    let still = vec![Homography::identity(); 30];
    let (before, after) = (mean_error(&copy, &still), mean_error(&to_prev, &still));
    assert!(
        after < 0.6 * before,
        "{before} px off the still camera, {after} after"
    );
}

#[test]
fn the_image_failed_often_from_one_frame_in_ten_from_the_boxes() {
    // 90 frames, `boxes` of them from the boxes, the rest measured or derived in the image.
    let sources = |boxes: usize| -> Vec<Option<Source>> {
        (0..90)
            .map(|t| match t {
                0 => Some(Source::First),
                t if t <= boxes => Some(Source::Boxes),
                t if t % 10 == 0 => Some(Source::Key),
                _ => Some(Source::Derived),
            })
            .collect()
    };
    assert!(!image_often_failed(&sources(0)));
    // The most any textured dev scene had, and one frame short of a tenth.
    assert!(!image_often_failed(&sources(3)));
    assert!(!image_often_failed(&sources(8)));
    assert!(image_often_failed(&sources(9)));
    assert!(image_often_failed(&sources(80)));
    // Fallbacks are not the boxes' motion; no frames at all is no failure.
    let mut fallbacks = sources(0);
    fallbacks[1..30].fill(Some(Source::FallbackIdentity));
    assert!(!image_often_failed(&fallbacks));
    assert!(!image_often_failed(&[]));
    // Without frames every motion is the boxes' or a stand-in: no image failed.
    let mut frameless = vec![Some(Source::Boxes); 90];
    frameless[0] = Some(Source::First);
    frameless[40] = Some(Source::FallbackIdentity);
    assert!(!image_often_failed(&frameless));
    frameless[41] = Some(Source::Derived);
    assert!(image_often_failed(&frameless));
}
