//! Key-frame HE speed: GPU time per stage (timestamp queries) and wall time of the whole estimate
//! (both frames' features, matching, RANSAC) at 1280x720 and 1920x1080, on synthetic frames
//! (jerky preset, frames 1 and 11). Run: `cargo bench --bench homography`.
//! HOMVIEW_BENCH_DUMP=DIR also writes the frame pairs as DIR/<W>x<H>_{a,b}.png so the same images
//! can be timed with OpenCV (scripts/opencv_orb_bench.py).

use homview::features::matcher::{filter_matches, GpuMatcher};
use homview::features::pyramid::pack_rgba;
use homview::features::GpuFeatures;
use homview::fhe::{HeConfig, KeyframeEstimator};
use homview::geometry::ransac::{ransac, RansacConfig};
use homview::gpu::{Compute, GpuContext, Profiler};
use homview::synth::{self, Preset, SynthConfig};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let ctx = GpuContext::new(None).expect("a GPU adapter (lavapipe will do)");
    println!("adapter: {} ({:?})", ctx.info.name, ctx.info.backend);
    let root = std::env::temp_dir().join("homview-bench-he");
    let dump = std::env::var("HOMVIEW_BENCH_DUMP").ok();
    let compute = Compute::Gpu(ctx);
    let Compute::Gpu(ctx) = &compute else {
        unreachable!()
    };
    for (w, h) in [(1280u32, 720u32), (1920, 1080)] {
        let s =
            synth::generate(&SynthConfig::new(Preset::Jerky, 1, 11, w, h), &root).expect("synth");
        let load = |i: usize| {
            let p = s.dir.join(format!("img1/{i:06}.jpg"));
            image::open(p).expect("frame").to_rgba8()
        };
        let (ia, ib) = (load(1), load(11));
        if let Some(d) = &dump {
            std::fs::create_dir_all(d).expect("dump dir");
            ia.save(format!("{d}/{w}x{h}_a.png")).expect("png");
            ib.save(format!("{d}/{w}x{h}_b.png")).expect("png");
        }
        let (a, b) = (pack_rgba(ia.as_raw()), pack_rgba(ib.as_raw()));
        let cfg = HeConfig::default();
        let feats = GpuFeatures::new(ctx, w as usize, h as usize, &cfg.features);
        let matcher = GpuMatcher::new(ctx, cfg.features.max_features);
        let prof = Profiler::new(ctx, 64).expect("timestamp queries");
        let mut stages: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
        let mut ransac_ms = Vec::new();
        for iter in 0..12 {
            let mut frame: std::collections::BTreeMap<&str, f64> = Default::default();
            let fa = feats.extract_profiled(ctx, &a, &prof).expect("features");
            for (l, ms) in prof.read(ctx).expect("timestamps") {
                *frame.entry(l).or_default() += ms;
            }
            let fb = feats.extract_profiled(ctx, &b, &prof).expect("features");
            for (l, ms) in prof.read(ctx).expect("timestamps") {
                *frame.entry(l).or_default() += ms;
            }
            let fwd = matcher
                .run_timed(ctx, &fa.descriptors, &fb.descriptors, Some(&prof))
                .expect("match");
            for (l, ms) in prof.read(ctx).expect("timestamps") {
                *frame.entry(l).or_default() += ms;
            }
            let t = std::time::Instant::now();
            let pairs = filter_matches(
                &fwd,
                &fa.descriptors,
                &fb.descriptors,
                cfg.ratio,
                cfg.max_distance,
            );
            let src: Vec<_> = pairs
                .iter()
                .map(|&(i, _)| (fa.keypoints[i].x as f64, fa.keypoints[i].y as f64))
                .collect();
            let dst: Vec<_> = pairs
                .iter()
                .map(|&(_, j)| (fb.keypoints[j].x as f64, fb.keypoints[j].y as f64))
                .collect();
            let r = ransac(
                &src,
                &dst,
                &RansacConfig::for_size(w as usize, h as usize, cfg.threshold_px_720p),
            );
            if iter >= 2 {
                ransac_ms.push(t.elapsed().as_secs_f64() * 1e3);
                for (l, ms) in frame {
                    stages.entry(l).or_default().push(ms);
                }
            }
            assert!(r.is_some());
        }
        println!("{w}x{h}: GPU time per stage for one pair (both frames), median of 10:");
        for (l, v) in stages {
            println!("  {l:<26} {:>7.2} ms", median(v));
        }
        println!(
            "  {:<26} {:>7.2} ms (host)",
            "ratio+mutual+ransac",
            median(ransac_ms)
        );
        // The whole estimate as a user calls it, wall clock: through the GPU, then through the
        // CPU twins (data-parallel with rayon) in the same run.
        for (label, backend) in [("GPU", &compute), ("CPU twins", &Compute::Cpu)] {
            let mut he = KeyframeEstimator::new(backend, cfg.clone());
            let mut whole = Vec::new();
            for iter in 0..12 {
                let t = std::time::Instant::now();
                let fa = he.features(&a, w as usize, h as usize).expect("features");
                let fb = he.features(&b, w as usize, h as usize).expect("features");
                let e = he
                    .estimate(&fa, &fb, &[], &[], w as usize, h as usize)
                    .expect("estimate");
                if iter >= 2 {
                    whole.push(t.elapsed().as_secs_f64() * 1e3);
                }
                assert!(e.ok());
            }
            println!(
                "  whole key-frame estimate, {label} (wall): median {:.1} ms",
                median(whole)
            );
        }
    }
}
