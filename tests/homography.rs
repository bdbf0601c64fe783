//! Key-frame homography estimation: geometry on random homographies, accuracy on the graffiti
//! pair against its published homography and on synthetic sequences against the exact ones, and
//! failures that must be reported as failures.

mod common;

use homview::features::pyramid::pack_rgba;
use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::geometry::dlt::{dlt, four_point};
use homview::geometry::ransac::{ransac, RansacConfig};
use homview::geometry::validity::Gates;
use homview::geometry::Homography;
use homview::gpu::Compute;

const H1TO3P: [f64; 9] = [
    7.6285898e-01,
    -2.9922929e-01,
    2.2567123e+02,
    3.3443473e-01,
    1.0143901e+00,
    -7.6999973e+01,
    3.4663091e-04,
    -1.4364524e-05,
    1.0,
];

fn random_h(rng: &mut common::TestRng) -> Homography {
    Homography::from_row_major(&[
        rng.range(0.8, 1.2),
        rng.range(-0.2, 0.2),
        rng.range(-50.0, 50.0),
        rng.range(-0.2, 0.2),
        rng.range(0.8, 1.2),
        rng.range(-50.0, 50.0),
        rng.range(-2e-4, 2e-4),
        rng.range(-2e-4, 2e-4),
        1.0,
    ])
}

fn grid_error(a: &Homography, b: &Homography, w: f64, h: f64) -> (f64, f64) {
    let mut e = Vec::new();
    for i in 0..20 {
        for j in 0..16 {
            let (x, y) = ((i as f64 + 0.5) * w / 20.0, (j as f64 + 0.5) * h / 16.0);
            let p = a.apply(x, y).unwrap();
            let q = b.apply(x, y).unwrap();
            e.push(((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt());
        }
    }
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    (mean, e.iter().cloned().fold(0.0, f64::max))
}

#[test]
fn dlt_and_ransac_recover_random_homographies() {
    let mut rng = common::TestRng::fresh();
    for _ in 0..20 {
        let h = random_h(&mut rng);
        let src: Vec<(f64, f64)> = (0..200)
            .map(|_| (rng.range(0.0, 1280.0), rng.range(0.0, 720.0)))
            .collect();
        let mut dst: Vec<(f64, f64)> = src.iter().map(|p| h.apply(p.0, p.1).unwrap()).collect();
        let exact = dlt(&src, &dst).unwrap();
        assert!(grid_error(&exact, &h, 1280.0, 720.0).1 < 1e-6);
        let four = four_point(
            &[src[0], src[1], src[2], src[3]],
            &[dst[0], dst[1], dst[2], dst[3]],
        )
        .unwrap();
        assert!(grid_error(&four, &h, 1280.0, 720.0).1 < 1e-4);
        // 40% outliers and 0.5 px noise on the rest.
        for (i, d) in dst.iter_mut().enumerate() {
            if i % 5 < 2 {
                *d = (rng.range(0.0, 1280.0), rng.range(0.0, 720.0));
            } else {
                d.0 += rng.range(-0.5, 0.5);
                d.1 += rng.range(-0.5, 0.5);
            }
        }
        let r = ransac(&src, &dst, &RansacConfig::default()).unwrap();
        assert!(r.count >= 115, "inliers {}", r.count);
        let (mean, max) = grid_error(&r.h, &h, 1280.0, 720.0);
        assert!(mean < 0.15 && max < 0.6, "mean {mean} max {max}");
    }
    // Collinear points give no homography, not NaN.
    let line: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 2.0 * i as f64)).collect();
    assert!(four_point(
        &[line[0], line[1], line[2], line[3]],
        &[line[0], line[1], line[2], line[3]]
    )
    .is_none());
    assert!(dlt(&[(1.0, 1.0); 5], &[(1.0, 1.0); 5]).is_none());
}

#[test]
fn gates_reject_implausible_homographies() {
    let g = Gates::default();
    let ok = Homography::from_row_major(&[1.0, 0.01, 5.0, -0.01, 1.0, 3.0, 1e-5, 0.0, 1.0]);
    assert!(g.check(&ok, 1280.0, 720.0, 100, 200).is_ok());
    let mirror = Homography::from_row_major(&[-1.0, 0.0, 1280.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(g.check(&mirror, 1280.0, 720.0, 100, 200).is_err());
    let squash = Homography::from_row_major(&[0.05, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0]);
    assert!(g.check(&squash, 1280.0, 720.0, 100, 200).is_err());
    let shear = Homography::from_row_major(&[1.0, 3.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(g.check(&shear, 1280.0, 720.0, 100, 200).is_err());
    let persp = Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 2e-3, 0.0, 1.0]);
    assert!(g.check(&persp, 1280.0, 720.0, 100, 200).is_err());
    let nan = Homography::from_row_major(&[f64::NAN, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(g.check(&nan, 1280.0, 720.0, 100, 200).is_err());
    assert!(
        g.check(&ok, 1280.0, 720.0, 5, 200).is_err(),
        "too few inliers"
    );
    assert!(
        g.check(&ok, 1280.0, 720.0, 20, 200).is_err(),
        "low inlier ratio"
    );
}

fn compute() -> Compute {
    match common::gpu() {
        Some(ctx) => Compute::Gpu(ctx),
        None => Compute::Cpu,
    }
}

fn load(path: &str) -> (Vec<u32>, usize, usize) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let img = image::open(&p).unwrap().to_rgba8();
    let (w, h) = img.dimensions();
    (pack_rgba(img.as_raw()), w as usize, h as usize)
}

#[test]
fn graffiti_pair_within_one_pixel_of_the_published_homography() {
    let compute = compute();
    let (a, w, h) = load("assets/graf1.png");
    let (b, _, _) = load("assets/graf3.png");
    let mut he = KeyframeEstimator::new(&compute, HeConfig::default());
    let fa = he.features(&a, w, h).unwrap();
    let fb = he.features(&b, w, h).unwrap();
    let e = he.estimate(&fa, &fb, &[], &[], w, h).unwrap();
    assert!(e.ok(), "{:?}", e.rejection);
    let (mean, max) = grid_error(
        &e.h,
        &Homography::from_row_major(&H1TO3P),
        w as f64,
        h as f64,
    );
    eprintln!(
        "graf1->graf3: {} inliers of {} matches, mean {mean:.3} px, max {max:.3} px",
        e.inliers, e.matches
    );
    assert!(mean <= 1.0, "mean reprojection error {mean} px");
    // The CPU twins give the same estimate as the GPU.
    if matches!(compute, Compute::Gpu(_)) {
        let cpu = Compute::Cpu;
        let mut he_cpu = KeyframeEstimator::new(&cpu, HeConfig::default());
        let ca = he_cpu.features(&a, w, h).unwrap();
        assert_eq!(ca, fa, "CPU twin features differ from the GPU's");
        let cb = he_cpu.features(&b, w, h).unwrap();
        let ce = he_cpu.estimate(&ca, &cb, &[], &[], w, h).unwrap();
        assert_eq!(ce.h, e.h);
    }
}

#[test]
fn featureless_noisy_and_unrelated_pairs_fail() {
    let compute = compute();
    let mut he = KeyframeEstimator::new(&compute, HeConfig::default());
    let (w, h) = (320, 240);
    let flat = vec![0xff80_8080u32; w * h];
    let f = he.features(&flat, w, h).unwrap();
    assert!(f.keypoints.is_empty());
    let e = he.estimate(&f, &f, &[], &[], w, h).unwrap();
    assert!(!e.ok() && e.h == Homography::identity());

    let mut rng = common::TestRng::fresh();
    let mut noise = || -> Vec<u32> { (0..w * h).map(|_| rng.next_u32() | 0xff00_0000).collect() };
    let (n1, n2) = (noise(), noise());
    let (f1, f2) = (
        he.features(&n1, w, h).unwrap(),
        he.features(&n2, w, h).unwrap(),
    );
    let e = he.estimate(&f1, &f2, &[], &[], w, h).unwrap();
    assert!(!e.ok(), "two noise images matched: {e:?}");

    let (a, wa, ha) = load("assets/graf1.png");
    let (b, wb, hb) = load("assets/aero1.jpg");
    let (fa, fb) = (
        he.features(&a, wa, ha).unwrap(),
        he.features(&b, wb, hb).unwrap(),
    );
    let e = he.estimate(&fa, &fb, &[], &[], wa, ha).unwrap();
    assert!(!e.ok(), "unrelated photographs matched: {e:?}");
}

#[test]
fn synthetic_pairs_ten_frames_apart_on_every_preset() {
    use homview::synth::{self, Preset, SynthConfig};
    let compute = compute();
    let root = common::tmpdir("he", "");
    let (w, h, frames) = (1280u32, 720u32, 21usize);
    let mut all = Vec::new();
    for preset in Preset::ALL {
        let s = synth::generate(&SynthConfig::new(preset, 11, frames, w, h), &root).unwrap();
        let homs = homview::io::read_homography_txt(&s.dir.join("homography.txt")).unwrap();
        let dets = homview::io::read_detections(&s.dir.join("det/det.txt"), None)
            .unwrap()
            .rows;
        let mut he = KeyframeEstimator::new(&compute, HeConfig::default());
        for a in [0usize, 5, 10] {
            let b = a + 10;
            let img = |i: usize| {
                let im = image::open(s.dir.join(format!("img1/{:06}.jpg", i + 1)))
                    .unwrap()
                    .to_rgba8();
                pack_rgba(im.as_raw())
            };
            let boxes = |i: usize| -> Vec<_> {
                dets.iter()
                    .filter(|d| d.frame as usize == i + 1)
                    .map(|d| d.bbox)
                    .collect()
            };
            let fa = he.features(&img(a), w as usize, h as usize).unwrap();
            let fb = he.features(&img(b), w as usize, h as usize).unwrap();
            let e = he
                .estimate(&fa, &fb, &boxes(a), &boxes(b), w as usize, h as usize)
                .unwrap();
            assert!(e.ok(), "{preset:?} {a}->{b}: {:?}", e.rejection);
            let mut truth = Homography::identity();
            for k in a + 1..=b {
                truth = homs[k].after(&truth);
            }
            let (mean, _) = grid_error(&e.h, &truth, w as f64, h as f64);
            eprintln!(
                "{preset:?} {a}->{b}: {} inliers, grid error {mean:.3} px",
                e.inliers
            );
            all.push(mean);
        }
    }
    all.sort_by(f64::total_cmp);
    let median = all[all.len() / 2];
    let p95 = all[((all.len() as f64 * 0.95).ceil() as usize) - 1];
    eprintln!(
        "synthetic HE: median {median:.3} px, p95 {p95:.3} px over {} pairs",
        all.len()
    );
    assert!(median <= 0.3, "median grid error {median}");
    assert!(p95 <= 0.8, "95th percentile grid error {p95}");
    let _ = std::fs::remove_dir_all(&root);
}
