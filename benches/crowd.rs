//! Crowds at video rate (issue 45), CPU twins, each figure beside a baseline measured in the
//! same run:
//! 1. HMF pairs per second: the pair-list twin (`hmf_pairs_cpu`, on one thread and on all)
//!    against the pair-by-pair reference (`hmf_pair`, one thread) and plain box IoU, on the
//!    candidate pairs of a moving crowd (neighbours that touch, a jerky camera).
//! 2. The moving 2,000 crowd's association alone (`TrackerCore::step`: broad phase, HMF, motion
//!    gate, appearance, assignment, lifecycle; camera homographies given), ms a frame, against
//!    the same tracker with plain IoU and no appearance (ByteTrack's association) on the same
//!    frames.
//!
//! `cargo bench --bench crowd` (about a minute here).

use std::time::Instant;

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::hmf::{hmf_pair, hmf_pairs_cpu, iou, Ltrb, TrackInput};
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

/// xorshift64: the same scene every run.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One frame: H(t-1 -> t), detections, one appearance vector per detection.
type Frame = (Homography, Vec<Detection>, Vec<Vec<f32>>);

/// A moving crowd seen by a jerky camera: `n` 16 px boxes on a lattice 20 px apart, each row
/// walking along x at its own speed (0.3 to 0.8 px a frame, rows in alternate directions), the
/// camera shaking by up to 6 px a frame and turning a little; every box detected with 1 px
/// jitter; appearance: a fixed 16-value vector per object plus noise.
fn moving_crowd(n: usize, frames: usize) -> Vec<Frame> {
    let mut rng = Rng(0x5eed_c0ff_ee00_0045);
    let per_row = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(per_row);
    let speed: Vec<f64> = (0..rows)
        .map(|r| {
            let s = 0.3 + 0.5 * rng.uniform();
            if r % 2 == 0 {
                s
            } else {
                -s
            }
        })
        .collect();
    let looks: Vec<Vec<f32>> = (0..n)
        .map(|_| (0..16).map(|_| rng.uniform() as f32).collect())
        .collect();
    // Object positions on the ground (the first frame's pixels), and the camera's map from the
    // ground to each frame.
    let mut ground: Vec<(f64, f64)> = (0..n)
        .map(|k| ((k % per_row) as f64 * 20.0, (k / per_row) as f64 * 20.0))
        .collect();
    let mut cam = Homography::identity();
    (0..frames)
        .map(|t| {
            let step = if t == 0 {
                Homography::identity()
            } else {
                let (a, dx, dy) = (
                    (rng.uniform() - 0.5) * 0.004,
                    (rng.uniform() - 0.5) * 12.0 - 1.0,
                    (rng.uniform() - 0.5) * 12.0,
                );
                Homography::from_row_major(&[
                    a.cos(),
                    -a.sin(),
                    dx,
                    a.sin(),
                    a.cos(),
                    dy,
                    0.0,
                    0.0,
                    1.0,
                ])
            };
            cam = step.after(&cam);
            let mut dets = Vec::with_capacity(n);
            let mut app = Vec::with_capacity(n);
            for (k, g) in ground.iter_mut().enumerate() {
                if t > 0 {
                    g.0 += speed[k / per_row];
                }
                let Some((x, y)) = cam.apply(g.0, g.1) else {
                    continue;
                };
                dets.push(Detection {
                    frame: t as u32 + 1,
                    bbox: BoxLTWH {
                        left: x + rng.uniform() - 0.5,
                        top: y + rng.uniform() - 0.5,
                        width: 16.0,
                        height: 16.0,
                    },
                    score: 0.6 + 0.4 * rng.uniform() as f32,
                    class: 4,
                });
                app.push(
                    looks[k]
                        .iter()
                        .map(|v| v + 0.05 * rng.uniform() as f32)
                        .collect(),
                );
            }
            (step, dets, app)
        })
        .collect()
}

/// The candidate pairs of a moving crowd's frame: every track (the boxes of the frame before,
/// carried by the camera step) against the detections whose boxes lie within 24 px of it.
fn crowd_pairs(frames: &[Frame]) -> (Vec<TrackInput>, Vec<Ltrb>, Vec<(u32, u32)>) {
    let (_, before, _) = &frames[frames.len() - 2];
    let (step, now, _) = &frames[frames.len() - 1];
    let tracks: Vec<TrackInput> = before
        .iter()
        .map(|d| TrackInput::new(d.bbox.to_ltrb(), step))
        .collect();
    let dets: Vec<Ltrb> = now.iter().map(|d| d.bbox.to_ltrb()).collect();
    let mut pairs = Vec::new();
    for (i, d) in before.iter().enumerate() {
        let c = step
            .apply(d.bbox.left + 8.0, d.bbox.top + 8.0)
            .expect("finite");
        for (j, e) in now.iter().enumerate() {
            if (e.bbox.left + 8.0 - c.0).abs() < 24.0 && (e.bbox.top + 8.0 - c.1).abs() < 24.0 {
                pairs.push((i as u32, j as u32));
            }
        }
    }
    (tracks, dets, pairs)
}

/// Pairs per second of `f` over `pairs`, the best of `runs` (the machine is shared).
fn pairs_per_s(runs: usize, pairs: usize, mut f: impl FnMut() -> f32) -> f64 {
    let mut best = f64::INFINITY;
    let mut sink = 0.0f32;
    for _ in 0..runs {
        let t0 = Instant::now();
        sink += f();
        best = best.min(t0.elapsed().as_secs_f64());
    }
    assert!(sink.is_finite());
    pairs as f64 / best
}

/// Association ms a frame over `frames` (the first 10 warm the tracker up and are not timed).
fn association_ms(cfg: TrackerConfig, frames: &[Frame]) -> f64 {
    let appearance = cfg.vcil;
    let mut core = TrackerCore::new(cfg);
    let mut timed = 0.0;
    for (t, (h, dets, app)) in frames.iter().enumerate() {
        let t0 = Instant::now();
        let a = appearance.then_some(&app[..]);
        core.step_with_appearance(&Compute::Cpu, t, h, dets, a, (0.0, 0.0))
            .expect("step");
        if t >= 10 {
            timed += t0.elapsed().as_secs_f64();
        }
    }
    timed * 1e3 / (frames.len() - 10) as f64
}

fn main() {
    let frames = moving_crowd(2000, 70);
    let (tracks, dets, pairs) = crowd_pairs(&frames);
    let overlapping = hmf_pairs_cpu(&tracks, &dets, &pairs)
        .iter()
        .filter(|v| **v > 0.0)
        .count();
    println!(
        "HMF pairs of the moving 2,000 crowd: {} tracks, {} detections, {} candidate pairs \
         ({overlapping} overlapping)",
        tracks.len(),
        dets.len(),
        pairs.len()
    );
    let reference = pairs_per_s(20, pairs.len(), || {
        pairs
            .iter()
            .map(|&(i, j)| hmf_pair(&tracks[i as usize], &dets[j as usize]))
            .sum()
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let fast_one = pairs_per_s(20, pairs.len(), || {
        one.install(|| hmf_pairs_cpu(&tracks, &dets, &pairs).iter().sum())
    });
    let fast_all = pairs_per_s(20, pairs.len(), || {
        hmf_pairs_cpu(&tracks, &dets, &pairs).iter().sum()
    });
    let plain = pairs_per_s(20, pairs.len(), || {
        pairs
            .iter()
            .map(|&(i, j)| iou(&tracks[i as usize].bbox, &dets[j as usize]))
            .sum()
    });
    println!("HMF pairs per second (best of 20) | M pairs/s | against the reference");
    println!(
        "reference, pair by pair, 1 thread  | {:>9.2} | 1.00",
        reference / 1e6
    );
    for (name, v) in [
        ("pair list, 1 thread              ", fast_one),
        ("pair list, all threads           ", fast_all),
        ("plain box IoU, 1 thread (floor)  ", plain),
    ] {
        println!("{name}  | {:>9.2} | {:.2}", v / 1e6, v / reference);
    }

    let n = frames[frames.len() - 1].1.len();
    println!("association alone, moving crowd of {n} a frame, 60 frames timed (ms a frame):");
    let homview = TrackerConfig::default();
    let plain = TrackerConfig {
        hmf: false,
        vcil: false,
        ..TrackerConfig::default()
    };
    // Alternated, three rounds, so drift in the machine's load falls on both.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        a.push(association_ms(homview.clone(), &frames));
        b.push(association_ms(plain.clone(), &frames));
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b) = (med(&mut a), med(&mut b));
    println!(
        "HomView (HMF, motion gate, VCIL)     | {a:>7.2} | {:.2}x of plain IoU",
        a / b
    );
    println!("plain IoU, no appearance (baseline)  | {b:>7.2} | 1.00");
    println!(
        "frame budget at 30 fps: 33.3 ms; HomView's association {:.0}% of it",
        100.0 * a / 33.333
    );
}
