//! Key-frame HE accuracy on synthetic sequences: pairs 10 frames apart on every preset, with the
//! detections masked, against the exact homographies. Run:
//! `cargo run --release --example synth_he [-- WxH FRAMES SEED]`.
//! Knobs: HV_THRESHOLD, HV_LEVELS, HV_CELL, HV_MAX, HV_RATIO, HV_RANSAC_PX (see graf_error).

use homview::features::pyramid::pack_rgba;
use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::geometry::Homography;
use homview::gpu::{Backend, Compute};
use homview::synth::{self, Preset, SynthConfig};

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (w, h) = args
        .get(1)
        .and_then(|s| s.split_once('x'))
        .map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap()))
        .unwrap_or((1280u32, 720u32));
    let frames: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(41);
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    let mut cfg = HeConfig::default();
    cfg.features.threshold = env("HV_THRESHOLD", cfg.features.threshold);
    cfg.features.levels = env("HV_LEVELS", cfg.features.levels);
    cfg.features.cell = env("HV_CELL", cfg.features.cell);
    cfg.features.max_features = env("HV_MAX", cfg.features.max_features);
    cfg.ratio = env("HV_RATIO", cfg.ratio);
    cfg.threshold_px_720p = env("HV_RANSAC_PX", cfg.threshold_px_720p);
    let root = std::env::temp_dir().join("homview-synth-he");
    let mut all = Vec::new();
    for preset in Preset::ALL {
        let s =
            synth::generate(&SynthConfig::new(preset, seed, frames, w, h), &root).expect("synth");
        let homs =
            homview::io::read_homography_txt(&s.dir.join("homography.txt")).expect("homographies");
        let dets = homview::io::read_detections(&s.dir.join("det/det.txt"), None)
            .expect("det")
            .rows;
        let mut he = KeyframeEstimator::new(&compute, cfg.clone());
        let mut errs = Vec::new();
        let mut fails = 0;
        let mut ms = 0.0;
        for a in (0..frames - 10).step_by(5) {
            let b = a + 10;
            let load = |i: usize| {
                let img = image::open(s.dir.join(format!("img1/{:06}.jpg", i + 1)))
                    .unwrap()
                    .to_rgba8();
                pack_rgba(img.as_raw())
            };
            let boxes = |i: usize| -> Vec<_> {
                dets.iter()
                    .filter(|d| d.frame as usize == i + 1)
                    .map(|d| d.bbox)
                    .collect()
            };
            let (ia, ib) = (load(a), load(b));
            let t = std::time::Instant::now();
            let fa = he.features(&ia, w as usize, h as usize).unwrap();
            let fb = he.features(&ib, w as usize, h as usize).unwrap();
            let e = he
                .estimate(&fa, &fb, &boxes(a), &boxes(b), w as usize, h as usize)
                .unwrap();
            ms += t.elapsed().as_secs_f64() * 1e3;
            let mut truth = Homography::identity();
            for k in a + 1..=b {
                truth = homs[k].after(&truth);
            }
            if !e.ok() {
                fails += 1;
                println!("  {} {a}->{b}: FAILED {:?}", preset.name(), e.rejection);
                continue;
            }
            let mut sum = 0.0;
            for i in 0..20 {
                for j in 0..16 {
                    let (x, y) = (
                        (i as f64 + 0.5) * w as f64 / 20.0,
                        (j as f64 + 0.5) * h as f64 / 16.0,
                    );
                    let p = e.h.apply(x, y).unwrap();
                    let q = truth.apply(x, y).unwrap();
                    sum += ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
                }
            }
            errs.push(sum / 320.0);
            println!(
                "  {} {a}->{b}: matches {} inliers {} error {:.3}",
                preset.name(),
                e.matches,
                e.inliers,
                sum / 320.0
            );
        }
        errs.sort_by(f64::total_cmp);
        let n = errs.len();
        println!(
            "{:<6} pairs {} failed {} | grid error median {:.3} p95 {:.3} max {:.3} px | {:.1} ms per pair",
            preset.name(),
            n + fails,
            fails,
            errs.get(n / 2).copied().unwrap_or(f64::NAN),
            errs.get(((n as f64 * 0.95).ceil() as usize).saturating_sub(1)).copied().unwrap_or(f64::NAN),
            errs.last().copied().unwrap_or(f64::NAN),
            ms / (n + fails).max(1) as f64
        );
        all.extend(errs);
    }
    all.sort_by(f64::total_cmp);
    let n = all.len();
    println!(
        "ALL    pairs {} | median {:.3} p95 {:.3} px",
        n,
        all[n / 2],
        all[((n as f64 * 0.95).ceil() as usize).saturating_sub(1)]
    );
}
