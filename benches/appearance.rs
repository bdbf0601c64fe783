//! VCIL descriptor cost per frame: 100 detections at 1280x720 in one dispatch, frame upload and
//! readback included, against the CPU twin in the same run. Run: `cargo bench --bench appearance`.

use homview::appearance::{describe_cpu, GpuAppearance};
use homview::gpu::GpuContext;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let ctx = GpuContext::new(None).expect("a GPU adapter (lavapipe will do)");
    println!("adapter: {}", ctx.info.name);
    let (w, h) = (1280usize, 720usize);
    let mut state = 0x1234_5678u64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let frame: Vec<u32> = (0..w * h).map(|_| rnd() as u32 | 0xff00_0000).collect();
    let boxes: Vec<[f32; 4]> = (0..100)
        .map(|_| {
            let x = (rnd() % 1200) as f32;
            let y = (rnd() % 660) as f32;
            [
                x,
                y,
                x + 10.0 + (rnd() % 60) as f32,
                y + 10.0 + (rnd() % 50) as f32,
            ]
        })
        .collect();
    let mut gpu = GpuAppearance::new(&ctx, w, h, 128);
    let mut g = Vec::new();
    let mut c = Vec::new();
    for i in 0..22 {
        let t = std::time::Instant::now();
        let d = gpu
            .describe(&ctx, &frame, w, h, &boxes, 0.3)
            .expect("describe");
        if i >= 2 {
            g.push(t.elapsed().as_secs_f64() * 1e3);
        }
        assert_eq!(d.len(), 100);
        let t = std::time::Instant::now();
        let d: Vec<_> = boxes
            .iter()
            .map(|b| describe_cpu(&frame, w, h, b, 0.3))
            .collect();
        if i >= 2 {
            c.push(t.elapsed().as_secs_f64() * 1e3);
        }
        assert_eq!(d.len(), 100);
    }
    println!(
        "100 descriptors at 1280x720: GPU {:.2} ms median (upload + dispatch + readback), CPU twin {:.2} ms; ratio {:.2}",
        median(g.clone()),
        median(c.clone()),
        median(g) / median(c)
    );
}
