//! VCIL descriptor cost per frame. First on the CPU: 2,000 boxes of a 1280x720 frame (a crowd's)
//! described a row of samples at a time (`describe_cpu_by_rows`, AVX2) against one sample at a
//! time (`describe_cpu`, the code before), alternating, medians of 9, equal to the bit. Then 100
//! detections in one GPU dispatch, frame upload and readback included, against the CPU twin in
//! the same run. Run: `cargo bench --bench appearance`.

use homview::appearance::{describe_cpu, describe_cpu_by_rows, GpuAppearance};
use homview::gpu::GpuContext;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Rows side by side against one sample at a time, over a crowd's boxes.
fn rows_against_samples(frame: &[u32], w: usize, h: usize, rnd: &mut impl FnMut() -> u64) {
    let boxes: Vec<[f32; 4]> = (0..2000)
        .map(|_| {
            let x = (rnd() % 1260) as f32;
            let y = (rnd() % 690) as f32;
            [
                x,
                y,
                x + 8.0 + (rnd() % 20) as f32,
                y + 10.0 + (rnd() % 30) as f32,
            ]
        })
        .collect();
    let (mut rows, mut samples) = (Vec::new(), Vec::new());
    for _ in 0..9 {
        let t = std::time::Instant::now();
        let a: Vec<_> = boxes
            .iter()
            .map(|b| describe_cpu_by_rows(frame, w, h, b, 0.3))
            .collect();
        rows.push(t.elapsed().as_secs_f64() * 1e3);
        let t = std::time::Instant::now();
        let b: Vec<_> = boxes
            .iter()
            .map(|b| describe_cpu(frame, w, h, b, 0.3))
            .collect();
        samples.push(t.elapsed().as_secs_f64() * 1e3);
        assert!(
            a.iter()
                .flatten()
                .zip(b.iter().flatten())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "the two descriptors disagree"
        );
    }
    let (r, s) = (median(rows), median(samples));
    println!(
        "2000 descriptors at 1280x720 on one core: {r:.2} ms by rows against {s:.2} ms by samples, ratio {:.3}",
        r / s
    );
}

fn main() {
    let (w, h) = (1280usize, 720usize);
    let mut state = 0x1234_5678u64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let frame: Vec<u32> = (0..w * h).map(|_| rnd() as u32 | 0xff00_0000).collect();
    rows_against_samples(&frame, w, h, &mut rnd);
    let ctx = GpuContext::new(None).expect("a GPU adapter (lavapipe will do)");
    println!("adapter: {}", ctx.info.name);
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
