//! The sparse association (broad phase, candidate-pair HMF, per-component assignment) gives the
//! same tracks as the dense reference path on random scenes, and the candidate-pair HMF kernel
//! matches its CPU twin.

mod common;

use common::TestRng;
use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::hmf::{hmf_pair, hmf_pairs_cpu, GpuHmfPairs, TrackInput};
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

/// One frame of a scene: H(t-1 -> t), detections, their appearance vectors.
type Frame = (Homography, Vec<Detection>, Vec<Vec<f32>>);
/// A simulated object: left, top, width, height, velocity x, y, class, appearance.
type Object = (f64, f64, f64, f64, f64, f64, i32, Vec<f32>);

/// A random scene: `n` objects drifting on the ground, a camera translating, rotating and
/// zooming a little each frame, detections with jitter, misses, false alarms and low scores,
/// per-object appearance vectors; returns per frame (H(t-1 -> t), detections, appearance).
fn scene(rng: &mut TestRng, n: usize, frames: usize) -> Vec<Frame> {
    let mut objs: Vec<Object> = (0..n)
        .map(|_| {
            let class = [1, 4, 4, 5][(rng.next_u32() % 4) as usize];
            let app: Vec<f32> = (0..8).map(|_| rng.uniform() as f32).collect();
            (
                rng.range(0.0, 1200.0),
                rng.range(0.0, 700.0),
                rng.range(8.0, 60.0),
                rng.range(8.0, 40.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                class,
                app,
            )
        })
        .collect();
    let mut out = Vec::new();
    for t in 0..frames {
        let (a, dx, dy, s) = (
            rng.range(-0.01, 0.01),
            rng.range(-8.0, 8.0),
            rng.range(-8.0, 8.0),
            1.0 + rng.range(-0.01, 0.01),
        );
        let h = if t == 0 {
            Homography::identity()
        } else {
            Homography::from_row_major(&[
                s * a.cos(),
                -s * a.sin(),
                dx,
                s * a.sin(),
                s * a.cos(),
                dy,
                rng.range(-1e-6, 1e-6),
                rng.range(-1e-6, 1e-6),
                1.0,
            ])
        };
        let mut dets = Vec::new();
        let mut apps = Vec::new();
        for o in objs.iter_mut() {
            // Camera motion moves everything; objects also move on their own.
            if t > 0 {
                let (cx, cy) = h.apply(o.0 + o.2 / 2.0, o.1 + o.3 / 2.0).unwrap();
                o.0 = cx - o.2 / 2.0 + o.4;
                o.1 = cy - o.3 / 2.0 + o.5;
            }
            if rng.uniform() < 0.1 {
                continue; // missed
            }
            let j = |rng: &mut TestRng, v: f64| v + rng.range(-1.5, 1.5);
            dets.push(Detection {
                frame: t as u32 + 1,
                bbox: BoxLTWH {
                    left: j(rng, o.0),
                    top: j(rng, o.1),
                    width: o.2,
                    height: o.3,
                },
                score: rng.range(0.05, 1.0) as f32,
                class: o.6,
            });
            apps.push(
                o.7.iter()
                    .map(|v| v + 0.05 * rng.uniform() as f32)
                    .collect(),
            );
        }
        for _ in 0..(rng.next_u32() % 6) {
            dets.push(Detection {
                frame: t as u32 + 1,
                bbox: BoxLTWH {
                    left: rng.range(0.0, 1200.0),
                    top: rng.range(0.0, 700.0),
                    width: rng.range(5.0, 50.0),
                    height: rng.range(5.0, 50.0),
                },
                score: rng.range(0.1, 0.9) as f32,
                class: 4,
            });
            apps.push((0..8).map(|_| rng.uniform() as f32).collect());
        }
        out.push((h, dets, apps));
    }
    out
}

fn run(compute: &Compute, cfg: &TrackerConfig, frames: &[Frame]) -> Vec<Vec<(u32, [f32; 4])>> {
    let mut core = TrackerCore::new(cfg.clone());
    core.set_frame_size(1280, 720);
    let mut view = (0.0f32, 0.0f32);
    frames
        .iter()
        .enumerate()
        .map(|(t, (h, d, a))| {
            view.0 += 0.001;
            let tracks = core
                .step_with_appearance(compute, t, h, d, Some(a), view)
                .unwrap();
            let mut v: Vec<(u32, [f32; 4])> = tracks.iter().map(|tr| (tr.id, tr.bbox)).collect();
            v.sort_by_key(|x| x.0);
            v
        })
        .collect()
}

#[test]
fn sparse_association_equals_the_dense_path_on_random_scenes() {
    let mut rng = TestRng::fresh();
    let compute = Compute::Cpu;
    for (scene_no, n) in [40usize, 150, 400].into_iter().enumerate() {
        let frames = scene(&mut rng, n, 40);
        for variant in 0..6 {
            let mut cfg = TrackerConfig::default();
            match variant {
                1 => cfg.hmf = false,
                2 => {
                    cfg.class_aware = false;
                    cfg.velocity = true;
                }
                3 => {
                    // The Kalman model with its gate and motion term on.
                    cfg.kalman = true;
                    cfg.motion_gate = 9.49;
                    cfg.motion_weight = 0.3;
                }
                4 => {
                    // The motion term without the gate, and re-identification at the prediction.
                    cfg.kalman = true;
                    cfg.motion_weight = 0.3;
                    cfg.reid_at_prediction = true;
                    cfg.velocity_horizon = 1000;
                }
                5 => {
                    // Re-identification reach grown by the track's own speed alone.
                    cfg.reid_growth = 0.0;
                    cfg.reid_speed = 1.0;
                }
                _ => {}
            }
            let sparse = run(&compute, &cfg, &frames);
            cfg.dense_association = true;
            let dense = run(&compute, &cfg, &frames);
            let tracked: usize = dense.iter().map(Vec::len).sum();
            assert!(
                tracked > n * 10,
                "scene {scene_no}: the scene is tracked ({tracked})"
            );
            for (t, (a, b)) in sparse.iter().zip(&dense).enumerate() {
                assert_eq!(
                    a, b,
                    "scene {scene_no} ({n} objects), variant {variant}, frame {t}"
                );
            }
        }
    }
}

#[test]
fn pairs_kernel_matches_its_cpu_twin() {
    let Some(ctx) = common::gpu() else {
        return;
    };
    let mut rng = TestRng::fresh();
    let tracks: Vec<TrackInput> = (0..50)
        .map(|_| {
            let (x, y) = (rng.range(0.0, 600.0), rng.range(0.0, 400.0));
            let b = [
                x as f32,
                y as f32,
                (x + rng.range(5.0, 60.0)) as f32,
                (y + rng.range(5.0, 60.0)) as f32,
            ];
            let h = Homography::from_row_major(&[
                1.0 + rng.range(-0.05, 0.05),
                rng.range(-0.05, 0.05),
                rng.range(-20.0, 20.0),
                rng.range(-0.05, 0.05),
                1.0 + rng.range(-0.05, 0.05),
                rng.range(-20.0, 20.0),
                rng.range(-1e-4, 1e-4),
                rng.range(-1e-4, 1e-4),
                1.0,
            ]);
            TrackInput::new(b, &h)
        })
        .collect();
    let dets: Vec<[f32; 4]> = (0..70)
        .map(|_| {
            let (x, y) = (rng.range(0.0, 600.0) as f32, rng.range(0.0, 400.0) as f32);
            [
                x,
                y,
                x + rng.range(5.0, 60.0) as f32,
                y + rng.range(5.0, 60.0) as f32,
            ]
        })
        .collect();
    let pairs: Vec<(u32, u32)> = (0..3000)
        .map(|_| (rng.next_u32() % 50, rng.next_u32() % 70))
        .collect();
    let cpu = hmf_pairs_cpu(&tracks, &dets, &pairs);
    assert!(
        cpu.iter().filter(|v| **v > 0.0).count() > 20,
        "some pairs overlap"
    );
    let mut g = GpuHmfPairs::new(&ctx);
    for chunk in [usize::MAX, 257] {
        g.set_max_entries(chunk);
        g.poison(&ctx);
        let gpu = g.compute(&ctx, &tracks, &dets, &pairs).unwrap();
        assert_eq!(gpu.len(), pairs.len());
        for (k, (a, b)) in gpu.iter().zip(&cpu).enumerate() {
            assert!(a.is_finite(), "pair {k} not written");
            // As the matrix kernel (tests/hmf.rs): the same operations, f32 contraction may differ.
            assert!((a - b).abs() < 1e-4, "pair {k}: {a} vs {b}");
        }
    }
    // Matrix and pair list agree too.
    assert_eq!(
        hmf_pair(&tracks[3], &dets[5]).to_bits(),
        hmf_pairs_cpu(&tracks, &dets, &[(3, 5)])[0].to_bits()
    );
}

/// The pair list's fast path (each track's forward quad projected once, fixed-size clipping)
/// gives [`hmf_pair`]'s value bit for bit on every pair: neighbours that overlap, far pairs,
/// strong perspective (corners behind the horizon) and tiny boxes far from the origin.
#[test]
fn pair_list_equals_pair_by_pair_bit_for_bit() {
    let mut rng = TestRng::fresh();
    let shared =
        Homography::from_row_major(&[1.02, 0.05, -7.0, -0.04, 0.99, 11.0, 2e-4, -1e-4, 1.0]);
    let tracks: Vec<TrackInput> = (0..300)
        .map(|k| {
            let (x, y) = (rng.range(0.0, 900.0), rng.range(0.0, 600.0));
            let side = if k % 5 == 0 { 1.0..4.0 } else { 6.0..60.0 };
            let b = [
                x as f32,
                y as f32,
                (x + rng.range(side.start, side.end)) as f32,
                (y + rng.range(side.start, side.end)) as f32,
            ];
            // Every seventh with a perspective strong enough to fold some boxes; two in three
            // of the others last seen in the same frame (one homography shared, as the
            // tracker's are: hmf_pairs_cpu projects their detections once).
            let p = if k % 7 == 0 { 3e-3 } else { 1e-4 };
            if k % 7 != 0 && k % 3 != 0 {
                return TrackInput::new(b, &shared);
            }
            let h = Homography::from_row_major(&[
                1.0 + rng.range(-0.1, 0.1),
                rng.range(-0.1, 0.1),
                rng.range(-15.0, 15.0),
                rng.range(-0.1, 0.1),
                1.0 + rng.range(-0.1, 0.1),
                rng.range(-15.0, 15.0),
                rng.range(-p, p),
                rng.range(-p, p),
                1.0,
            ]);
            TrackInput::new(b, &h)
        })
        .collect();
    // Detections near the tracks' boxes (so most pairs overlap), and some anywhere.
    let dets: Vec<[f32; 4]> = (0..400)
        .map(|k| {
            let b = tracks[k % tracks.len()].bbox;
            let (dx, dy) = if k % 4 == 0 {
                (rng.range(-400.0, 400.0), rng.range(-300.0, 300.0))
            } else {
                (rng.range(-20.0, 20.0), rng.range(-20.0, 20.0))
            };
            let (dx, dy) = (dx as f32, dy as f32);
            [b[0] + dx, b[1] + dy, b[2] + dx + 1.5, b[3] + dy - 0.5]
        })
        .collect();
    let pairs: Vec<(u32, u32)> = (0..20_000)
        .map(|_| {
            let i = rng.next_u32() % 300;
            // Half the pairs with a detection made near this track's box.
            let j = if rng.next_u32().is_multiple_of(2) {
                i + 300 * (rng.next_u32() % 2)
            } else {
                rng.next_u32() % 400
            };
            (i, j.min(399))
        })
        .collect();
    let fast = hmf_pairs_cpu(&tracks, &dets, &pairs);
    assert_eq!(fast.len(), pairs.len());
    let mut overlapping = 0;
    for (k, (&(i, j), v)) in pairs.iter().zip(&fast).enumerate() {
        let want = hmf_pair(&tracks[i as usize], &dets[j as usize]);
        assert_eq!(
            v.to_bits(),
            want.to_bits(),
            "pair {k} ({i}, {j}): {v} vs {want}"
        );
        overlapping += usize::from(*v > 0.0);
    }
    assert!(overlapping > 500, "{overlapping} of the pairs overlap");
    // No pairs, no values.
    assert!(hmf_pairs_cpu(&tracks, &dets, &[]).is_empty());
}

/// A random cost-limited problem: `nr` x `nc`, each row with up to `deg` acceptable columns
/// near its own index (so pairs chain into large components), costs continuous (no ties).
fn random_problem(
    rng: &mut TestRng,
    nr: usize,
    nc: usize,
    deg: usize,
    limit: f32,
) -> (Vec<f32>, Vec<Vec<(usize, f64)>>) {
    let mut dense = vec![1.0f32; nr * nc];
    let mut lists = vec![Vec::new(); nr];
    for (r, list) in lists.iter_mut().enumerate() {
        let centre = r * nc / nr.max(1);
        let mut cols: Vec<usize> = (0..deg)
            .map(|_| (centre + (rng.next_u32() as usize % (2 * deg + 1))).saturating_sub(deg))
            .filter(|&c| c < nc)
            .collect();
        cols.sort_unstable();
        cols.dedup();
        for c in cols {
            let cost = (rng.uniform() as f32) * 1.2;
            dense[r * nc + c] = cost;
            if cost <= limit {
                list.push((c, cost as f64));
            }
        }
    }
    (dense, lists)
}

#[test]
fn the_sparse_solver_equals_the_dense_one() {
    use homview::assign::assign_sparse_with_limit;
    use homview::track::associate::assign_with_limit;
    let mut rng = TestRng::fresh();
    let mut matched = 0;
    for trial in 0..300 {
        let nr = 1 + rng.next_u32() as usize % if trial < 250 { 30 } else { 400 };
        let nc = 1 + rng.next_u32() as usize % if trial < 250 { 30 } else { 400 };
        let deg = 1 + rng.next_u32() as usize % 6;
        let limit = [0.3f32, 0.5, 0.8][trial % 3];
        let (dense, lists) = random_problem(&mut rng, nr, nc, deg, limit);
        let want = assign_with_limit(&dense, nr, nc, limit);
        let got = assign_sparse_with_limit(nr, nc, &lists, limit as f64);
        assert_eq!(
            got, want,
            "trial {trial}: {nr} x {nc}, degree {deg}, limit {limit}"
        );
        matched += want.len();
    }
    assert!(
        matched > 1000,
        "too few matches to test anything: {matched}"
    );
}

#[test]
fn the_sparse_solver_takes_a_crowd_the_dense_one_cannot() {
    // 30,000 x 30,000 with about 3 pairs a row: a dense (n + m)^2 matrix would be 28 GB.
    let mut rng = TestRng::fresh();
    let n = 30_000;
    let (_, lists) = {
        let mut lists = vec![Vec::new(); n];
        for (r, list) in lists.iter_mut().enumerate() {
            // Its own detection (cheap) and two neighbours (dearer, some acceptable).
            list.push((r, 0.05 * rng.uniform()));
            for c in [r.wrapping_sub(1), r + 1] {
                if c < n {
                    list.push((c, 0.3 + 0.6 * rng.uniform()));
                }
            }
            list.retain(|p: &(usize, f64)| p.1 <= 0.8);
            list.sort_by_key(|p| p.0);
        }
        ((), lists)
    };
    let got = homview::assign::assign_sparse_with_limit(n, n, &lists, 0.8);
    // Every row takes its own column: any swap costs more than the two own pairs.
    assert_eq!(got.len(), n);
    assert!(got.iter().all(|&(r, c)| r == c));
}
