//! Association cost against the number of objects per frame: the sparse path (broad phase,
//! candidate-pair HMF, per-component assignment) and the dense reference (N x M matrix, one
//! assignment per stage), same scenes, same run, CPU twins; then the dense static crowd (16 px
//! boxes 18 px apart, every one detected, a panning camera), where acceptable pairs of
//! neighbours chain into large components, on the sparse path. `cargo bench --bench association`.

use std::time::Instant;

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

/// Objects on a grid-like ground drifting slowly, a panning camera, 30 frames.
fn scene(n: usize, frames: usize) -> Vec<(Homography, Vec<Detection>)> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let side = ((n as f64).sqrt() * 40.0).max(400.0);
    let mut objs: Vec<[f64; 4]> = (0..n)
        .map(|_| {
            [
                rnd() * side,
                rnd() * side,
                8.0 + rnd() * 20.0,
                8.0 + rnd() * 14.0,
            ]
        })
        .collect();
    let pan = Homography::from_row_major(&[1.0, 0.0, -2.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0]);
    (0..frames)
        .map(|t| {
            let h = if t == 0 { Homography::identity() } else { pan };
            let dets = objs
                .iter_mut()
                .map(|o| {
                    if t > 0 {
                        o[0] += -2.0 + (rnd() - 0.5);
                        o[1] += -1.0 + (rnd() - 0.5);
                    }
                    Detection {
                        frame: t as u32 + 1,
                        bbox: BoxLTWH {
                            left: o[0],
                            top: o[1],
                            width: o[2],
                            height: o[3],
                        },
                        score: 0.6 + 0.4 * rnd() as f32,
                        class: 4,
                    }
                })
                .collect();
            (h, dets)
        })
        .collect()
}

/// The dense static crowd: `n` 16 x 16 px boxes on a lattice 18 px apart, detected every frame
/// with 1 px jitter, a camera panning 2 px a frame, 30 frames.
fn crowd(n: usize, frames: usize) -> Vec<(Homography, Vec<Detection>)> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let per_row = (n as f64).sqrt().ceil() as usize;
    let pan = Homography::from_row_major(&[1.0, 0.0, -2.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    (0..frames)
        .map(|t| {
            let h = if t == 0 { Homography::identity() } else { pan };
            let dets = (0..n)
                .map(|k| Detection {
                    frame: t as u32 + 1,
                    bbox: BoxLTWH {
                        left: (k % per_row) as f64 * 18.0 - 2.0 * t as f64 + rnd() - 0.5,
                        top: (k / per_row) as f64 * 18.0 + rnd() - 0.5,
                        width: 16.0,
                        height: 16.0,
                    },
                    score: 0.6 + 0.4 * rnd() as f32,
                    class: 4,
                })
                .collect();
            (h, dets)
        })
        .collect()
}

fn ms_per_frame(dense: bool, frames: &[(Homography, Vec<Detection>)]) -> f64 {
    let cfg = TrackerConfig {
        vcil: false,
        dense_association: dense,
        ..TrackerConfig::default()
    };
    let mut core = TrackerCore::new(cfg);
    let t0 = Instant::now();
    for (t, (h, d)) in frames.iter().enumerate() {
        core.step(&Compute::Cpu, t, h, d).expect("step");
    }
    t0.elapsed().as_secs_f64() * 1e3 / frames.len() as f64
}

fn main() {
    println!("objects | sparse ms/frame | dense ms/frame | dense / sparse");
    for n in [100usize, 500, 1000, 2000, 5000, 25_000] {
        let frames = scene(n, 30);
        let sparse = ms_per_frame(false, &frames);
        // The dense reference only where it fits its bounds (2^25 pairs, 6,000-side assignment).
        let dense = (n <= 2000).then(|| ms_per_frame(true, &frames));
        match dense {
            Some(d) => println!("{n:>7} | {sparse:>15.2} | {d:>14.2} | {:>6.1}x", d / sparse),
            None => println!("{n:>7} | {sparse:>15.2} | {:>14} |", "(too large)"),
        }
    }
    println!("static crowd objects | sparse ms/frame");
    for n in [500usize, 2000, 5000, 25_000] {
        let frames = crowd(n, 30);
        println!("{n:>20} | {:>15.2}", ms_per_frame(false, &frames));
    }
}
