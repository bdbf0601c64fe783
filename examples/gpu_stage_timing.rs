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
    for levels in [3usize, 4] {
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
        for (lv, r) in [(1usize, 8), (2, 2), (1, 4)] {
            let mut best = f64::INFINITY;
            for _ in 0..7 {
                let t = Instant::now();
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                g.encode(&ctx, &mut enc, &pts, lv, r);
                ctx.submit(enc);
                let _ = g.read(&ctx, pts.len());
                best = best.min(ms(t));
            }
            println!("guided level {lv} radius {r}: {best:.2} ms (best of 7)");
        }
    }
}
