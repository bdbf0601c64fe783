//! FHE: composition rules, the guided-matching kernel against its CPU twin, interpolation maths,
//! and the derivation against the exact homographies of a short synthetic sequence.

mod common;

use homview::features::pyramid::{pyramid_cpu, GpuPyramid};
use homview::fhe::guided::{guided_cpu, GpuGuided, GuidedPoint};
use homview::fhe::interp::{expm, geodesic, logm, scale_rows};
use homview::fhe::{run_sequence, FheConfig, HomographyChain, Interp, Mode};
use homview::geometry::Homography;
use homview::gpu::Compute;

fn random_h(rng: &mut common::TestRng) -> Homography {
    Homography::from_row_major(&[
        rng.range(0.95, 1.05),
        rng.range(-0.05, 0.05),
        rng.range(-20.0, 20.0),
        rng.range(-0.05, 0.05),
        rng.range(0.95, 1.05),
        rng.range(-20.0, 20.0),
        rng.range(-5e-5, 5e-5),
        rng.range(-5e-5, 5e-5),
        1.0,
    ])
}

/// The GPU (lavapipe in CI) when an adapter exists, else the CPU twins.
fn compute() -> Compute {
    match common::gpu() {
        Some(c) => Compute::Gpu(c),
        None => Compute::Cpu,
    }
}

/// Mean over frames 1.. of the mean error (px) of `to_prev` against the exact `truth` on a 20x16
/// grid of a 640x360 frame.
fn grid_error_640x360(to_prev: &[Homography], truth: &[Homography]) -> f64 {
    let frames = 1..to_prev.len().min(truth.len());
    let n = frames.len().max(1) as f64;
    let mut total = 0.0;
    for i in frames {
        let mut s = 0.0;
        for gx in 0..20 {
            for gy in 0..16 {
                let (x, y) = ((gx as f64 + 0.5) * 32.0, (gy as f64 + 0.5) * 22.5);
                let p = to_prev[i].apply(x, y).unwrap();
                let q = truth[i].apply(x, y).unwrap();
                s += ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
            }
        }
        total += s / 320.0;
    }
    total / n
}

fn max_diff(a: &Homography, b: &Homography) -> f64 {
    let mut m = 0.0f64;
    for (x, y) in [
        (0.0, 0.0),
        (1280.0, 0.0),
        (0.0, 720.0),
        (1280.0, 720.0),
        (640.0, 360.0),
    ] {
        let p = a.apply(x, y).unwrap();
        let q = b.apply(x, y).unwrap();
        m = m.max(((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt());
    }
    m
}

#[test]
fn chain_composition_identity_and_inverse_rules() {
    let mut rng = common::TestRng::fresh();
    let steps: Vec<Homography> = (0..60).map(|_| random_h(&mut rng)).collect();
    let mut chain = HomographyChain::new(31);
    for (i, h) in steps.iter().enumerate() {
        chain.push(i, h);
    }
    assert_eq!(chain.last(), Some(59));
    assert!(chain.between(10, 20).is_none(), "frame 10 left the window");
    for _ in 0..50 {
        let a = 29 + (rng.next_u32() % 31) as usize;
        let b = 29 + (rng.next_u32() % 31) as usize;
        let c = 29 + (rng.next_u32() % 31) as usize;
        let hab = chain.between(a, b).unwrap();
        let hbc = chain.between(b, c).unwrap();
        let hac = chain.between(a, c).unwrap();
        assert!(
            max_diff(&hbc.after(&hab), &hac) < 1e-6,
            "H(a,c) = H(b,c) H(a,b)"
        );
        assert!(max_diff(&chain.between(a, a).unwrap(), &Homography::identity()) < 1e-12);
        let hba = chain.between(b, a).unwrap();
        assert!(
            max_diff(&hba, &hab.inverse().unwrap()) < 1e-6,
            "H(b,a) = H(a,b)^-1"
        );
        assert!(
            hab.is_finite() && (hab.0[(2, 2)] - 1.0).abs() < 1e-12,
            "normalized"
        );
    }
    // A product of consecutive steps equals the chain's answer.
    let mut direct = Homography::identity();
    for h in &steps[41..=50] {
        direct = h.after(&direct);
    }
    assert!(max_diff(&direct, &chain.between(40, 50).unwrap()) < 1e-6);
}

#[test]
fn matrix_log_exp_and_interpolations() {
    let mut rng = common::TestRng::fresh();
    for _ in 0..20 {
        let h = random_h(&mut rng);
        let m = h.0 / h.0.determinant().cbrt();
        let back = expm(&logm(&m).unwrap());
        assert!((back - m).abs().max() < 1e-9);
        let g1 = geodesic(&h, 1.0).unwrap();
        assert!(max_diff(&g1, &h) < 1e-6);
        let g0 = geodesic(&h, 0.0).unwrap();
        assert!(max_diff(&g0, &Homography::identity()) < 1e-9);
        // Two half steps make the whole.
        let half = geodesic(&h, 0.5).unwrap();
        assert!(max_diff(&half.after(&half), &h) < 1e-6);
        assert!(max_diff(&scale_rows(&h, 1.0, 1.0), &h) < 1e-9);
        assert!(max_diff(&scale_rows(&h, 0.0, 0.0), &Homography::identity()) < 1e-9);
    }
}

#[test]
fn guided_kernel_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let (w, h) = (197usize, 131usize);
    // Two frames: the second is the first shifted by (3, -2) plus noise.
    let base: Vec<u32> = (0..(w + 20) * (h + 20))
        .map(|_| rng.next_u32() | 0xff00_0000)
        .collect();
    let crop = |dx: usize, dy: usize, noise: bool, rng: &mut common::TestRng| -> Vec<u32> {
        (0..w * h)
            .map(|i| {
                let v = base[(i / w + dy) * (w + 20) + i % w + dx];
                if noise {
                    v ^ (rng.next_u32() & 0x0003_0303)
                } else {
                    v
                }
            })
            .collect()
    };
    let a = crop(10, 10, false, &mut rng);
    let b = crop(7, 12, true, &mut rng);
    let pa = pyramid_cpu(&a, w, h, 1);
    let pb = pyramid_cpu(&b, w, h, 1);
    let gp = GpuPyramid::new(&ctx, w, h, 1);
    let guided = GpuGuided::new(&ctx, &gp.layout, &gp.buffer.buffer, 300);
    let pts: Vec<GuidedPoint> = (0..300)
        .map(|_| {
            let kx = (rng.next_u32() % w as u32) as i32;
            let ky = (rng.next_u32() % h as u32) as i32;
            let e = (rng.next_u32() % 5) as i32 - 2;
            GuidedPoint {
                key: (kx, ky),
                predicted: (kx + 3 + e, ky - 2 - e),
            }
        })
        .collect();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    gp.encode(&ctx, &mut enc, &a);
    guided.store_key(&mut enc, &gp.buffer.buffer);
    ctx.submit(enc);
    guided.poison(&ctx);
    let mut batch = homview::gpu::Batch::on(&ctx, "test");
    gp.encode(&ctx, batch.encoder(), &b);
    let ticket = guided.encode(&ctx, &mut batch, &pts, 0, 4);
    let got = GpuGuided::unpack(&batch.take(ticket).unwrap());
    let want = guided_cpu(&pa.levels[0], &pb.levels[0], &pts, 4);
    assert_eq!(got, want);
    let found = want.iter().zip(&pts).filter(|(r, p)| {
        r.valid && p.predicted.0 + r.dx == p.key.0 + 3 && p.predicted.1 + r.dy == p.key.1 - 2
    });
    assert!(
        found.count() > 150,
        "the true shift is found for most interior points"
    );
    assert!(
        want.iter().any(|r| !r.valid),
        "points near the border are invalid"
    );
}

#[test]
fn derivation_follows_exact_homographies_on_a_short_sequence() {
    use homview::synth::{self, Preset, SynthConfig};
    let compute = compute();
    let root = common::tmpdir("fhe", "");
    let s = synth::generate(&SynthConfig::new(Preset::Jerky, 4, 23, 640, 360), &root).unwrap();
    let truth = homview::io::read_homography_txt(&s.dir.join("homography.txt")).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let err = |r: &homview::fhe::SequenceFhe| grid_error_640x360(&r.to_prev, &truth);
    for mode in [Mode::Offline, Mode::Online] {
        let cfg = FheConfig {
            h: 5,
            mode,
            ..FheConfig::default()
        };
        let r = run_sequence(&compute, &seq, &cfg, &mut |_, _| {}).unwrap();
        assert_eq!(r.to_prev.len(), 23);
        assert_eq!(r.to_prev[0], Homography::identity());
        assert!(r.to_prev.iter().all(|h| h.is_finite()));
        let e = err(&r);
        eprintln!(
            "{mode:?}: mean grid error {e:.3} px, fallbacks {}",
            r.fallbacks()
        );
        assert!(e < 0.6, "{mode:?}: derived homographies off by {e} px");
    }
    let time = run_sequence(
        &compute,
        &seq,
        &FheConfig {
            h: 5,
            interp: Interp::Time,
            ..FheConfig::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    let fit = run_sequence(
        &compute,
        &seq,
        &FheConfig {
            h: 5,
            ..FheConfig::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    assert!(
        err(&fit) < err(&time),
        "measured displacement beats free time interpolation on jerky"
    );
    // The text output is what homview fhe writes: it parses back to the same matrices.
    let p = root.join("fhe.txt");
    std::fs::write(&p, fit.to_text()).unwrap();
    let back = homview::io::read_homography_txt(&p).unwrap();
    assert!(max_diff(&back[7], &fit.to_prev[7]) < 1e-6);
    let _ = std::fs::remove_dir_all(&root);
}

/// Frames cut from a real aerial photograph, the window moving 3 px right and 1 px down per
/// frame (so H(t-1 -> t) is a translation by (-3, -1)); the frames in `blank` are uniform grey,
/// where no key estimate can succeed.
fn aerial_frames(n: usize, blank: &[usize]) -> Vec<Vec<u32>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/aero1.jpg");
    let img = image::open(&path).expect("assets/aero1.jpg").to_rgba8();
    let (w, h) = (320u32, 240u32);
    (0..n)
        .map(|i| {
            if blank.contains(&i) {
                return vec![0xff80_8080u32; (w * h) as usize];
            }
            let crop = image::imageops::crop_imm(&img, 20 + 3 * i as u32, 20 + i as u32, w, h);
            homview::features::pyramid::pack_rgba(&crop.to_image().into_raw())
        })
        .collect()
}

/// Pushes every frame through an FHE engine and returns (source, H(t-1 -> t)) per frame.
fn run_engine(mode: Mode, frames: Vec<Vec<u32>>) -> Vec<(homview::fhe::Source, Homography)> {
    use homview::fhe::FheEngine;
    let cfg = FheConfig {
        h: 5,
        mode,
        ..FheConfig::default()
    };
    let compute = Compute::Cpu;
    let mut engine = FheEngine::new(&compute, cfg, 320, 240);
    let mut out = vec![None; frames.len()];
    let n = frames.len();
    for (i, f) in frames.into_iter().enumerate() {
        for e in engine.push(i, f, Vec::new()).expect("push") {
            out[e.index] = Some((e.diag.source, e.to_prev));
        }
    }
    for e in engine.finish().expect("finish") {
        out[e.index] = Some((e.diag.source, e.to_prev));
    }
    let out: Vec<_> = out
        .into_iter()
        .map(|o| o.expect("every frame comes out"))
        .collect();
    assert_eq!(out.len(), n);
    out
}

/// Largest error (px) tolerated on a measured frame: online extrapolation is looser.
fn tolerance(mode: Mode) -> f64 {
    match mode {
        Mode::Offline => 0.5,
        Mode::Online => 1.5,
    }
}

/// Grid error (px) of `h` against the true translation by (-3, -1).
fn translation_error(h: &Homography) -> f64 {
    let truth = Homography::from_row_major(&[1.0, 0.0, -3.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0]);
    let mut worst = 0f64;
    for &(x, y) in &[
        (40.0, 40.0),
        (280.0, 40.0),
        (160.0, 120.0),
        (40.0, 200.0),
        (280.0, 200.0),
    ] {
        let a = h.apply(x, y).expect("finite");
        let b = truth.apply(x, y).expect("finite");
        worst = worst.max(((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt());
    }
    worst
}

#[test]
fn a_failed_key_frame_is_re_keyed_one_frame_later() {
    use homview::fhe::Source;
    for mode in [Mode::Offline, Mode::Online] {
        // Clean run first: key frames at 5 and 10, every frame near the truth.
        let clean = run_engine(mode, aerial_frames(12, &[]));
        assert_eq!(clean[0].0, Source::First);
        assert_eq!(
            (clean[5].0, clean[10].0),
            (Source::Key, Source::Key),
            "{mode:?}"
        );
        for (t, (s, h)) in clean.iter().enumerate().skip(1) {
            assert!(!s.is_fallback(), "{mode:?} frame {t}: {s:?}");
            assert!(
                translation_error(h) < tolerance(mode),
                "{mode:?} frame {t}: {h:?}"
            );
        }
        // Frame 5 blank: its key estimate fails. Online, frame 6 is estimated instead;
        // offline, the interval is halved first: frame 2 (the middle of 1-4) becomes the key,
        // and the next interval runs from it (key at 7).
        let r = run_engine(mode, aerial_frames(12, &[5]));
        assert_ne!(
            r[5].0,
            Source::Key,
            "{mode:?}: a blank frame cannot be a key"
        );
        match mode {
            Mode::Online => assert_eq!(r[6].0, Source::Rekey),
            Mode::Offline => {
                assert_eq!(r[2].0, Source::Rekey, "offline: the earlier key");
                // The interval that held (2 frames) is kept for the rest of the sequence.
                for t in [6, 8, 10] {
                    assert_eq!(r[t].0, Source::Key, "offline frame {t}");
                }
            }
        }
        // The re-keyed frame and the frames after it follow the camera again (offline within
        // 1 px: frame 7 is derived from the key at 6, itself measured across the blank frame;
        // 0.58 px measured).
        let tol = match mode {
            Mode::Online => tolerance(mode),
            Mode::Offline => 1.0,
        };
        for t in [7, 8, 9] {
            assert!(!r[t].0.is_fallback(), "{mode:?} frame {t}: {:?}", r[t].0);
            assert!(
                translation_error(&r[t].1) < tol,
                "{mode:?} frame {t}: {} px",
                translation_error(&r[t].1)
            );
        }
        for (t, (_, h)) in r.iter().enumerate() {
            assert!(h.is_finite(), "{mode:?} frame {t}");
        }
    }
}

#[test]
fn two_failed_key_frames_take_a_visible_fallback() {
    use homview::fhe::Source;
    for mode in [Mode::Offline, Mode::Online] {
        // Offline, a failed key is first tried nearer (the interval halved): so that no frame
        // can hold, every frame after the first key is blank up to the late key.
        let blank: &[usize] = match mode {
            Mode::Online => &[5, 6],
            Mode::Offline => &[1, 2, 3, 4, 5, 6],
        };
        let r = run_engine(mode, aerial_frames(20, blank));
        // Both planned and late key fail: the identity stands in (no matches to fit a
        // similarity to), and says so.
        assert_eq!(r[6].0, Source::FallbackIdentity, "{mode:?}");
        if mode == Mode::Offline {
            // Offline, the frames of the failed interval are marked as fallbacks too.
            for t in 1..=5 {
                assert!(r[t].0.is_fallback(), "offline frame {t}: {:?}", r[t].0);
            }
        }
        // The next interval is anchored on the blank frame 6, so its keys fail too (the
        // interval halved at each fallback); anchored on a frame with texture, the keys hold
        // again, now at the shorter interval: at least every other frame from 13 on.
        let keys = (13..20).filter(|&t| r[t].0 == Source::Key).count();
        assert!(keys >= 3, "{mode:?}: {keys} keys in frames 13-19");
        for t in [18, 19] {
            assert!(!r[t].0.is_fallback(), "{mode:?} frame {t}: {:?}", r[t].0);
            assert!(
                translation_error(&r[t].1) < tolerance(mode),
                "{mode:?} frame {t}"
            );
        }
        for (t, (_, h)) in r.iter().enumerate() {
            assert!(h.is_finite(), "{mode:?} frame {t}: {h:?}");
        }
    }
}

/// A planar scene: every key homography explains the background around the detections'
/// footprints, so the ground-plane re-estimate never fires and FHE's output is bit for bit the
/// dominant plane's.
#[test]
fn a_planar_scene_keeps_its_homographies_bit_for_bit_and_is_judged_explained() {
    use homview::synth::{self, Preset, SynthConfig};
    let compute = compute();
    let root = common::tmpdir("planar", "");
    let s = synth::generate(&SynthConfig::new(Preset::Pan, 5, 31, 640, 360), &root).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let run = |ground_plane: bool| {
        let cfg = FheConfig {
            ground_plane,
            ..FheConfig::default()
        };
        run_sequence(&compute, &seq, &cfg, &mut |_, _| {}).unwrap()
    };
    let (with, without) = (run(true), run(false));
    assert_eq!(with.to_prev, without.to_prev);
    let judged: Vec<_> = with
        .diags
        .iter()
        .filter_map(|d| d.footprint?.inlier_ratio())
        .collect();
    assert!(judged.len() >= 2, "key frames judged: {judged:?}");
    assert!(
        judged.iter().all(|&r| r > 0.6),
        "the one plane explains the footprints: {judged:?}"
    );
    assert!(with
        .diags
        .iter()
        .all(|d| d.footprint.is_none_or(|f| !f.ground_plane)));
    let _ = std::fs::remove_dir_all(&root);
}

/// When the camera barely moves, the error of a derived frame is the search's quantization: the
/// quick search on the pyramid's finest level places the points to a fraction of a full-
/// resolution pixel, where the tracking level (half resolution) cannot.
#[test]
fn the_quick_search_on_the_finest_level_halves_the_error_of_a_hovering_camera() {
    use homview::synth::{self, Preset, SynthConfig};
    let compute = compute();
    let root = common::tmpdir("hover", "");
    let s = synth::generate(&SynthConfig::new(Preset::Hover, 21, 31, 640, 360), &root).unwrap();
    let truth = homview::io::read_homography_txt(&s.dir.join("homography.txt")).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let error = |quick_search_level0: bool| {
        let cfg = FheConfig {
            quick_search_level0,
            ..FheConfig::default()
        };
        let r = run_sequence(&compute, &seq, &cfg, &mut |_, _| {}).unwrap();
        grid_error_640x360(&r.to_prev, &truth)
    };
    let (fine, tracking_level) = (error(true), error(false));
    eprintln!("hover: mean error {fine:.3} px finest level, {tracking_level:.3} px tracking level");
    assert!(
        fine < 0.7 * tracking_level,
        "finest level {fine:.3} px against the tracking level's {tracking_level:.3} px"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// A crowd walking under a jerky camera (rows in alternate directions, about 1,500 objects on
/// 960x540): over a whole key interval the objects' own motion outvotes the ground and the key
/// estimate fails; offline, the interval is halved until a nearer frame holds and that interval
/// is kept, so no frame falls back and the homographies follow the camera (before this rule, 22
/// of 24 frames fell back to the identity).
#[test]
fn a_walking_crowd_is_keyed_nearer_instead_of_falling_back() {
    use homview::synth::{self, Preset, SynthConfig};
    let compute = compute();
    let root = common::tmpdir("fhe-crowd", "");
    let mut cfg = SynthConfig::new(Preset::Jerky, 2001, 24, 960, 540);
    cfg.crowd = true;
    cfg.crowd_moving = true;
    cfg.density = Some(1500.0);
    let s = synth::generate(&cfg, &root).unwrap();
    let truth = homview::io::read_homography_txt(&s.dir.join("homography.txt")).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let r = run_sequence(&compute, &seq, &FheConfig::default(), &mut |_, _| {}).unwrap();
    assert_eq!(r.fallbacks(), 0, "{:?}", r.diags);
    use homview::fhe::Source;
    let count = |s: Source| r.diags.iter().filter(|d| d.source == s).count();
    let (rekeys, keys) = (count(Source::Rekey), count(Source::Key));
    assert!(rekeys >= 1, "a key nearer than the interval");
    // The interval that held is kept: more keys than h = 10 gives (2 in 24 frames).
    assert!(rekeys + keys >= 4, "{rekeys} re-keys and {keys} keys");
    // Every frame's camera motion against the truth, in pixels at the frame's corners.
    // Every frame's camera motion against the truth, beside the identity's (what a fallback
    // gives): the mean grid error (px) over the frames.
    let (mut sum, mut identity) = (0.0f64, 0.0f64);
    for (t, (h, want)) in r.to_prev.iter().zip(&truth).enumerate().skip(1) {
        let e = h.grid_error(want, 960.0, 540.0);
        assert!(e.is_finite(), "frame {}", t + 1);
        sum += e;
        identity += Homography::identity().grid_error(want, 960.0, 540.0);
    }
    let (mean, identity) = (sum / 23.0, identity / 23.0);
    eprintln!("mean grid error {mean:.2} px (the identity's {identity:.2})");
    assert!(mean < 1.5, "mean grid error {mean} px");
    assert!(
        mean < identity / 5.0,
        "{mean} px against the identity's {identity}"
    );
}

#[test]
fn the_last_frames_come_out_when_the_closing_key_is_found_earlier() {
    use homview::fhe::Source;
    // Key frames at 0 and 5 (h = 5); frames 6-8 are still held when the sequence ends, and the
    // last is blank: its closing estimate fails, the interval is halved and frame 6 becomes the
    // key. Frames 7 and 8 were then left held, and never came out (no rows for a sequence's
    // last frames); now they are closed again, 7 as a late key and 8, blank, as a fallback.
    let r = run_engine(Mode::Offline, aerial_frames(9, &[8]));
    assert_eq!(r[5].0, Source::Key);
    assert_eq!(r[6].0, Source::Rekey, "the earlier closing key");
    assert_eq!(r[7].0, Source::Rekey, "closed again after the earlier key");
    assert!(r[8].0.is_fallback(), "the blank last frame: {:?}", r[8].0);
    for t in [6, 7] {
        assert!(
            translation_error(&r[t].1) < 1.0,
            "frame {t}: {} px",
            translation_error(&r[t].1)
        );
    }
    for (t, (_, h)) in r.iter().enumerate() {
        assert!(h.is_finite(), "frame {t}: {h:?}");
    }
}
