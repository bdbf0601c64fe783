//! The gray + pyramid kernels against their CPU twins on fresh random images of odd sizes.

mod common;

use homview::features::pyramid::{
    downsample_cpu, gray_cpu, luma, pyramid_cpu, GpuPyramid, PyramidLayout,
};

#[test]
fn cpu_twin_matches_direct_formula() {
    let mut rng = common::TestRng::fresh();
    let (w, h) = (13, 9);
    let rgba: Vec<u32> = (0..w * h).map(|_| rng.next_u32()).collect();
    let g = gray_cpu(&rgba, w, h);
    for (i, &v) in rgba.iter().enumerate() {
        let (r, gg, b) = (
            (v & 255) as f64,
            ((v >> 8) & 255) as f64,
            ((v >> 16) & 255) as f64,
        );
        let expect = 0.299 * r + 0.587 * gg + 0.114 * b;
        assert!(
            (g.data[i] as f64 - expect).abs() <= 1.0,
            "luma {} vs {expect}",
            g.data[i]
        );
        assert_eq!(g.data[i], luma(v));
    }
    let d = downsample_cpu(&g);
    assert_eq!((d.width, d.height), (6, 4));
    let mean = (g.get(2, 4) as u32 + g.get(3, 4) as u32 + g.get(2, 5) as u32 + g.get(3, 5) as u32)
        as f64
        / 4.0;
    assert!((d.get(1, 2) as f64 - mean).abs() <= 0.5);
}

#[test]
fn layout_stops_at_small_levels() {
    let l = PyramidLayout::new(37, 23, 6);
    let dims: Vec<(usize, usize)> = l.levels.iter().map(|l| (l.width, l.height)).collect();
    assert_eq!(dims, vec![(37, 23), (18, 11)]);
    assert_eq!(l.levels[1].offset, 10 * 23);
}

#[test]
fn gpu_pyramid_matches_cpu_on_random_odd_sizes() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    for &(w, h, levels) in &[
        (37usize, 23usize, 3usize),
        (101, 67, 4),
        (317, 241, 5),
        (64, 48, 2),
        (1001, 17, 2),
    ] {
        let rgba: Vec<u32> = (0..w * h).map(|_| rng.next_u32()).collect();
        let gpu = GpuPyramid::new(&ctx, w, h, levels);
        // A sentinel in every word proves that every word (padding included) is written.
        let sentinel = vec![0xdead_beefu32; gpu.layout.total_words];
        gpu.buffer.write(&ctx, &sentinel);
        let mut words = vec![0u32; gpu.layout.total_words];
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        gpu.encode(&ctx, &mut enc, &rgba);
        let rb = homview::gpu::ReadbackBuffer::new(&ctx, "test", (words.len() * 4) as u64);
        rb.copy_from(&mut enc, &gpu.buffer.buffer, (words.len() * 4) as u64);
        ctx.submit(enc);
        rb.read_u32(&ctx, &mut words).expect("readback");
        let got = gpu.unpack(&words);
        let want = pyramid_cpu(&rgba, w, h, levels);
        assert_eq!(got.levels.len(), want.levels.len());
        for (l, (g, c)) in got.levels.iter().zip(&want.levels).enumerate() {
            assert_eq!((g.width, g.height), (c.width, c.height), "level {l} size");
            if let Some(i) = g.data.iter().zip(&c.data).position(|(a, b)| a != b) {
                panic!(
                    "{w}x{h} level {l}: pixel {i} gpu {} cpu {}",
                    g.data[i], c.data[i]
                );
            }
        }
        // Padding bytes at the end of each row must be zero (the sentinel had them set).
        for l in &gpu.layout.levels {
            for y in 0..l.height {
                let last = words[l.offset + y * l.stride + l.stride - 1];
                let valid = l.width - (l.stride - 1) * 4;
                if valid < 4 {
                    assert_eq!(last >> (8 * valid), 0, "{w}x{h}: padding bytes not zero");
                }
            }
        }
        // The convenience path (upload, dispatch, readback) gives the same pyramid.
        assert_eq!(gpu.run(&ctx, &rgba).expect("gpu pyramid"), want);
    }
}
