//! FAST + selection, smoothing, orientation + BRIEF and Hamming matching: GPU kernels against
//! their CPU twins on fresh random images, with sentinels proving every output is written.

mod common;

use homview::features::brief::{smooth_cpu, Descriptor};
use homview::features::extractor::raw_slots_cpu;
use homview::features::fast::{fast_score, fast_scores_cpu, select_cpu};
use homview::features::matcher::{hamming, match_cpu};
use homview::features::{extract_cpu, FeatureConfig, GpuFeatures, GrayImage};
use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::gpu::Compute;

/// A random image with structure: coarse random blobs plus fine noise, so FAST finds corners.
fn random_rgba(rng: &mut common::TestRng, w: usize, h: usize) -> Vec<u32> {
    let (gw, gh) = (w / 6 + 2, h / 6 + 2);
    let coarse: Vec<f64> = (0..gw * gh).map(|_| rng.range(0.0, 255.0)).collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let c = coarse[(y / 6) * gw + x / 6];
            let v = (c + rng.range(-20.0, 20.0)).clamp(0.0, 255.0) as u32;
            let r = (v + (rng.next_u32() & 15)).min(255);
            v << 8 | r | ((255 - v) / 3) << 16 | 255 << 24
        })
        .collect()
}

#[test]
fn fast_twin_agrees_with_a_plain_segment_test() {
    let mut rng = common::TestRng::fresh();
    let (w, h) = (40, 30);
    let mut img = GrayImage::new(w, h);
    for v in img.data.iter_mut() {
        *v = (rng.next_u32() % 256) as u8;
    }
    let t = 20;
    let scores = fast_scores_cpu(&img, t);
    let mut corners = 0;
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            // Plain definition: 9 contiguous circle pixels all brighter than c+t or darker than c-t.
            let c = img.get(x, y) as i32;
            let vals: Vec<i32> = homview::features::fast::CIRCLE
                .iter()
                .map(|(dx, dy)| img.get((x as i32 + dx) as usize, (y as i32 + dy) as usize) as i32)
                .collect();
            let run = |pred: &dyn Fn(i32) -> bool| {
                (0..16).any(|s| (0..9).all(|k| pred(vals[(s + k) % 16])))
            };
            let is_corner = run(&|v| v > c + t as i32) || run(&|v| v < c - t as i32);
            assert_eq!(scores[y * w + x] > 0, is_corner, "({x},{y})");
            assert_eq!(scores[y * w + x], fast_score(&img, x, y, t));
            corners += is_corner as usize;
        }
    }
    assert!(corners > 0, "random image without corners");
    // Selection keeps local maxima only, at most 4 per cell.
    let sel = select_cpu(&scores, w, h, 16, 4);
    for c in sel.iter().filter(|c| c.score > 0) {
        let (x, y) = (c.x as usize, c.y as usize);
        for dy in -1i32..=1 {
            for dx in -1i32..=1 {
                let n = scores[(y as i32 + dy) as usize * w + (x as i32 + dx) as usize];
                assert!(n <= c.score, "not a local maximum");
            }
        }
    }
    let smooth = smooth_cpu(&img);
    let mean_abs_lap = |g: &GrayImage| {
        let mut s = 0i64;
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                s += (4 * g.get(x, y) as i64
                    - g.get(x - 1, y) as i64
                    - g.get(x + 1, y) as i64
                    - g.get(x, y - 1) as i64
                    - g.get(x, y + 1) as i64)
                    .abs();
            }
        }
        s
    };
    assert!(
        mean_abs_lap(&smooth) * 3 < mean_abs_lap(&img),
        "smoothing does not smooth"
    );
}

#[test]
fn gpu_features_match_cpu_twins_on_random_images() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    for &(w, h, first) in &[(203usize, 151usize, 0usize), (331, 197, 1), (160, 120, 0)] {
        let rgba = random_rgba(&mut rng, w, h);
        let cfg = FeatureConfig {
            levels: 2,
            first_level: Some(first),
            ..FeatureConfig::default()
        };
        let gpu = GpuFeatures::new(&ctx, w, h, &cfg);
        gpu.poison(&ctx);
        let got = gpu.raw_slots(&ctx, &rgba).expect("gpu features");
        let want = raw_slots_cpu(&rgba, w, h, &cfg);
        assert_eq!(got.len(), want.len());
        let mut live = 0;
        for ((lg, cg, dg), (lc, cc, dc)) in got.iter().zip(&want) {
            assert_eq!(lg, lc);
            assert_eq!(cg.len(), cc.len());
            for (i, (a, b)) in cg.iter().zip(cc).enumerate() {
                assert_eq!(a, b, "{w}x{h} level {lg} slot {i}: candidate");
            }
            for (i, (a, b)) in dg.iter().zip(dc).enumerate() {
                assert_eq!(a, b, "{w}x{h} level {lg} slot {i}: descriptor/bin");
            }
            live += cc.iter().filter(|c| c.score > 0).count();
        }
        assert!(
            live > 20,
            "{w}x{h}: only {live} corners; the test image is too flat"
        );
    }
}

/// `random_rgba` with its contrast cut to a fifth, from grey level `floor` up.
fn faint_from(rgba: &[u32], floor: u32) -> Vec<u32> {
    rgba.iter()
        .map(|&p| {
            let ch = |s: u32| floor + ((p >> s) & 255) / 5;
            ch(0) | ch(8) << 8 | ch(16) << 16 | 255 << 24
        })
        .collect()
}

/// `random_rgba` with its contrast cut to a fifth around mid-grey (a flat picture).
fn faint(rgba: &[u32]) -> Vec<u32> {
    faint_from(rgba, 100)
}

#[test]
fn a_frame_with_few_features_is_extracted_again_at_the_faint_threshold_on_gpu_and_cpu() {
    let mut rng = common::TestRng::fresh();
    let (w, h) = (331usize, 197usize);
    let textured = random_rgba(&mut rng, w, h);
    let dark = faint(&textured);
    let base = FeatureConfig {
        levels: 2,
        first_level: Some(0),
        faint_threshold: 0,
        ..FeatureConfig::default()
    };
    let n = |rgba: &[u32], cfg: &FeatureConfig| extract_cpu(rgba, w, h, cfg).keypoints.len();
    let (n_textured, n_dark) = (n(&textured, &base), n(&dark, &base));
    assert!(n_dark < n_textured, "{n_dark} {n_textured}");
    // The bar between the two frames: the dark one is extracted again, the textured one not.
    // (Any frame short of features, however bright: `faint_darker_than` 256.)
    let cfg = FeatureConfig {
        faint_threshold: 12,
        faint_below: (n_dark + n_textured) / 2,
        faint_darker_than: 256,
        ..base.clone()
    };
    assert!(cfg.faint(n_textured, &textured, w, h).is_none());
    assert!(
        base.faint(n_dark, &dark, w, h).is_none(),
        "off at faint_threshold 0"
    );
    let again = cfg.faint(n_dark, &dark, w, h).expect("a faint frame");
    assert_eq!(again.threshold, cfg.faint_threshold);
    assert!(n(&dark, &again) > n_dark, "a lower threshold finds more");
    applied_on_both_backends((w, h), &cfg, &again, &dark, &textured);
}

/// The rule as the estimator's CPU twins and the GPU kernels apply it: `extracted_again` with
/// `again`, `as_it_is` with `cfg`; on the GPU the threshold put back afterwards.
fn applied_on_both_backends(
    (w, h): (usize, usize),
    cfg: &FeatureConfig,
    again: &FeatureConfig,
    extracted_again: &[u32],
    as_it_is: &[u32],
) {
    let mut he_cpu = KeyframeEstimator::new(
        &Compute::Cpu,
        HeConfig {
            features: cfg.clone(),
            ..HeConfig::default()
        },
    );
    assert_eq!(
        he_cpu.features(extracted_again, w, h).unwrap(),
        extract_cpu(extracted_again, w, h, again)
    );
    assert_eq!(
        he_cpu.features(as_it_is, w, h).unwrap(),
        extract_cpu(as_it_is, w, h, cfg)
    );
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuFeatures::new(&ctx, w, h, cfg);
    gpu.poison(&ctx);
    assert_eq!(
        gpu.extract_faint_aware(&ctx, extracted_again).unwrap(),
        extract_cpu(extracted_again, w, h, again)
    );
    assert_eq!(
        gpu.extract(&ctx, extracted_again).unwrap(),
        extract_cpu(extracted_again, w, h, cfg)
    );
    assert_eq!(
        gpu.extract_faint_aware(&ctx, as_it_is).unwrap(),
        extract_cpu(as_it_is, w, h, cfg)
    );
}

/// With `faint_darker_than`, of two frames equally short of features only the dark one (night:
/// mean grey about 35) is extracted again, not the bright flat one (about 125), on both backends.
#[test]
fn only_a_dark_frame_is_extracted_again_below_faint_darker_than() {
    let mut rng = common::TestRng::fresh();
    let (w, h) = (331usize, 197usize);
    let textured = random_rgba(&mut rng, w, h);
    let (night, flat) = (faint_from(&textured, 10), faint(&textured));
    let lum = |f: &[u32]| homview::appearance::contrast::luminance_stats(f, w, h).0;
    assert!(
        lum(&night) < 45.0 && lum(&flat) > 100.0,
        "{} {}",
        lum(&night),
        lum(&flat)
    );
    let base = FeatureConfig {
        levels: 2,
        first_level: Some(0),
        ..FeatureConfig::default()
    };
    let n = |rgba: &[u32], cfg: &FeatureConfig| extract_cpu(rgba, w, h, cfg).keypoints.len();
    let (n_night, n_flat, n_textured) = (n(&night, &base), n(&flat, &base), n(&textured, &base));
    assert!(
        n_night.max(n_flat) < n_textured,
        "{n_night} {n_flat} {n_textured}"
    );
    let cfg = FeatureConfig {
        faint_threshold: 12,
        faint_below: n_textured,
        faint_darker_than: 45,
        ..base.clone()
    };
    let again = cfg
        .faint(n_night, &night, w, h)
        .expect("the dark frame again");
    assert!(
        cfg.faint(n_flat, &flat, w, h).is_none(),
        "the bright flat frame as it is"
    );
    applied_on_both_backends((w, h), &cfg, &again, &night, &flat);
}

#[test]
fn gpu_hamming_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let matcher = homview::features::matcher::GpuMatcher::new(&ctx, 600);
    for &(nq, nt) in &[(1usize, 1usize), (100, 257), (600, 64), (333, 599)] {
        let mut rand_desc = |n: usize| -> Vec<Descriptor> {
            (0..n)
                .map(|_| std::array::from_fn(|_| rng.next_u32()))
                .collect()
        };
        let q = rand_desc(nq);
        let mut t = rand_desc(nt);
        // Near-copies so that best distances are small and ranks matter.
        let half = nt.min(nq) / 2;
        t[..half].copy_from_slice(&q[..half]);
        for (i, d) in t[..half].iter_mut().enumerate() {
            d[i % 8] ^= 1 << (i % 32);
        }
        let got = matcher.run(&ctx, &q, &t).expect("gpu matching");
        let want = match_cpu(&q, &t);
        assert_eq!(got, want, "{nq}x{nt}");
        for (i, n) in want.iter().enumerate().take(nt.min(nq) / 2) {
            assert_eq!(n.best_dist, hamming(&q[i], &t[n.best as usize]));
            assert!(n.best_dist <= 1);
        }
    }
}
