//! Reprojection error of key-frame HE on the graffiti pair against the published H1to3p, over a
//! 20x16 grid of graf1. Run: `cargo run --release --example graf_error`.
//! Knobs for experiments: HV_THRESHOLD (FAST), HV_LEVELS, HV_CELL, HV_MAX, HV_RATIO, HV_RANSAC_PX.

use homview::features::pyramid::pack_rgba;
use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::geometry::Homography;
use homview::gpu::{Backend, Compute};

/// The published graf1 -> graf3 homography (assets/H1to3p.xml).
pub const H1TO3P: [f64; 9] = [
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

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn main() {
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    let load = |p: &str| {
        let img = image::open(p).expect("image").to_rgba8();
        let (w, h) = img.dimensions();
        (pack_rgba(img.as_raw()), w as usize, h as usize)
    };
    let (a, w, h) = load("assets/graf1.png");
    let (b, _, _) = load("assets/graf3.png");
    let mut cfg = HeConfig::default();
    cfg.features.threshold = env("HV_THRESHOLD", cfg.features.threshold);
    cfg.features.levels = env("HV_LEVELS", cfg.features.levels);
    cfg.features.cell = env("HV_CELL", cfg.features.cell);
    cfg.features.max_features = env("HV_MAX", cfg.features.max_features);
    cfg.ratio = env("HV_RATIO", cfg.ratio);
    cfg.threshold_px_720p = env("HV_RANSAC_PX", cfg.threshold_px_720p);
    let mut he = KeyframeEstimator::new(&compute, cfg);
    let t = std::time::Instant::now();
    let fa = he.features(&a, w, h).expect("features");
    let fb = he.features(&b, w, h).expect("features");
    let e = he.estimate(&fa, &fb, &[], &[], w, h).expect("estimate");
    let dt = t.elapsed();
    let truth = Homography::from_row_major(&H1TO3P);
    let mut errs = Vec::new();
    for i in 0..20 {
        for j in 0..16 {
            let (x, y) = (
                (i as f64 + 0.5) * w as f64 / 20.0,
                (j as f64 + 0.5) * h as f64 / 16.0,
            );
            let p = e.h.apply(x, y).expect("in front");
            let q = truth.apply(x, y).expect("in front");
            errs.push(((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt());
        }
    }
    if std::env::var("HV_DEBUG").is_ok() {
        for thr in [1.0, 2.0, 4.0] {
            let good: Vec<_> = e
                .correspondences
                .iter()
                .filter(|(p, q)| {
                    let m = truth.apply(p.0, p.1).unwrap();
                    ((m.0 - q.0).powi(2) + (m.1 - q.1).powi(2)).sqrt() < thr
                })
                .collect();
            println!("true inliers within {thr} px: {}", good.len());
        }
        let both = e
            .correspondences
            .iter()
            .zip(&e.inlier_mask)
            .filter(|((p, q), &m)| {
                let t = truth.apply(p.0, p.1).unwrap();
                m && ((t.0 - q.0).powi(2) + (t.1 - q.1).powi(2)).sqrt() < 2.0
            })
            .count();
        println!(
            "ransac inliers that are true (2 px): {both} of {}",
            e.inliers
        );
        let t2 = homview::geometry::ransac::RansacConfig::for_size(w, h, he.cfg.threshold_px_720p)
            .threshold
            .powi(2);
        let msac = |hh: &Homography| -> (f64, usize) {
            let mut c = 0.0;
            let mut n = 0;
            for (p, q) in &e.correspondences {
                let x = homview::geometry::ransac::transfer_error2(hh, *p, *q);
                if x < t2 {
                    c += x;
                    n += 1;
                } else {
                    c += t2;
                }
            }
            (c, n)
        };
        println!("msac truth {:?} found {:?}", msac(&truth), msac(&e.h));
    }
    errs.sort_by(f64::total_cmp);
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    println!(
        "graf1->graf3: ok {} matches {} inliers {}; grid error mean {:.3} median {:.3} max {:.3} px; {:.1} ms",
        e.ok(),
        e.matches,
        e.inliers,
        mean,
        errs[errs.len() / 2],
        errs[errs.len() - 1],
        dt.as_secs_f64() * 1e3
    );
}
