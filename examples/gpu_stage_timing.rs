//! Wall time of each GPU stage of a derived frame at 960x540 on the default adapter (submit and
//! wait included): `cargo run --release --example gpu_stage_timing`.

use std::time::Instant;

use homview::features::pyramid::GpuPyramid;
use homview::fhe::guided::{GpuGuided, GuidedPoint};
use homview::gpu::GpuContext;

fn main() {
    let ctx = GpuContext::new(None).expect("an adapter");
    let (w, h) = (960usize, 540usize);
    let rgba: Vec<u32> = (0..w * h)
        .map(|i| (i as u32).wrapping_mul(2654435761))
        .collect();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let best_of = |f: &mut dyn FnMut()| {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t = Instant::now();
            f();
            best = best.min(t.elapsed().as_secs_f64() * 1e3);
        }
        best
    };
    let fc = homview::features::FeatureConfig::default();
    let ex = homview::features::GpuFeatures::new(&ctx, w, h, &fc);
    let mut feats = Default::default();
    let t = best_of(&mut || feats = ex.extract(&ctx, &rgba).expect("extract"));
    println!("key-frame features: {t:.2} ms (best of 5)");
    if let Some(prof) = homview::gpu::Profiler::new(&ctx, 64) {
        for _ in 0..3 {
            let t = Instant::now();
            let f = ex.extract_profiled(&ctx, &rgba, &prof).expect("extract");
            let wall = t.elapsed().as_secs_f64() * 1e3;
            let per = prof.read(&ctx).expect("timestamps");
            println!(
                "  {} features, wall {wall:.2} ms, GPU: {per:?}",
                f.keypoints.len()
            );
        }
    }
    let m = homview::features::matcher::GpuMatcher::new(&ctx, fc.max_features);
    let f: &homview::features::Features = &feats;
    let t = best_of(&mut || {
        m.run(&ctx, &f.descriptors, &f.descriptors).expect("match");
    });
    println!(
        "matching {} x {}: {t:.2} ms (best of 5)",
        f.descriptors.len(),
        f.descriptors.len()
    );
    for levels in [5usize] {
        let p = GpuPyramid::new(&ctx, w, h, levels);
        for _ in 0..3 {
            let t = Instant::now();
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            p.encode(&ctx, &mut enc, &rgba);
            ctx.submit(enc);
            let _ = ctx.device.poll(wgpu::PollType::wait_indefinitely());
            println!("pyramid {levels} levels: {:.2} ms", ms(t));
        }
        let g = GpuGuided::new(&ctx, &p.layout, &p.buffer.buffer, 300);
        let pts: Vec<GuidedPoint> = (0..300)
            .map(|i| GuidedPoint {
                key: (20 + (i * 7) % 200, 20 + (i * 13) % 100),
                predicted: (21 + (i * 7) % 200, 19 + (i * 13) % 100),
            })
            .collect();
        for (lv, r) in [(2usize, 4), (1, 2), (1, 4)] {
            let mut best = f64::INFINITY;
            for _ in 0..7 {
                let t = Instant::now();
                let _ = g.run(&ctx, &pts, lv, r).expect("guided");
                best = best.min(ms(t));
            }
            println!("guided level {lv} radius {r}: {best:.2} ms (best of 7)");
        }
    }
}
