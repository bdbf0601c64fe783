//! VCIL: the descriptor kernel against its CPU twin, view slots, external embeddings.

mod common;

use homview::appearance::embeddings::Embeddings;
use homview::appearance::slots::{cosine, SlotConfig, ViewSlots};
use homview::appearance::{describe_cpu, GpuAppearance, DIM};

fn random_frame(rng: &mut common::TestRng, w: usize, h: usize) -> Vec<u32> {
    // Random colour blocks with noise, so histograms and gradients are not trivial.
    let blocks: Vec<u32> = (0..(w / 8 + 1) * (h / 8 + 1))
        .map(|_| rng.next_u32())
        .collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            blocks[(y / 8) * (w / 8 + 1) + x / 8] ^ (rng.next_u32() & 0x000f_0f0f) | 0xff00_0000
        })
        .collect()
}

#[test]
fn descriptor_kernel_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let (w, h) = (333usize, 211usize);
    let frame = random_frame(&mut rng, w, h);
    let boxes: Vec<[f32; 4]> = (0..150)
        .map(|_| {
            let (x, y) = (
                rng.range(-10.0, 320.0) as f32,
                rng.range(-10.0, 200.0) as f32,
            );
            [
                x,
                y,
                x + rng.range(4.0, 80.0) as f32,
                y + rng.range(4.0, 80.0) as f32,
            ]
        })
        .collect();
    let theta = rng.range(-3.0, 3.0) as f32;
    let mut gpu = GpuAppearance::new(&ctx, w, h, 256);
    gpu.poison(&ctx);
    let got = gpu.describe(&ctx, &frame, w, h, &boxes, theta).unwrap();
    assert_eq!(got.len(), boxes.len());
    let mut exact = 0;
    for (g, b) in got.iter().zip(&boxes) {
        assert!(
            g.iter().all(|v| v.is_finite()),
            "unwritten element (NaN sentinel)"
        );
        let c = describe_cpu(&frame, w, h, b, theta);
        let norm: f32 = c.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4);
        // Sample positions are f32 sums; a fused multiply-add on the GPU can move a sample
        // across a pixel boundary, so allow a little.
        let cs = cosine(g, &c);
        assert!(cs > 0.995, "cosine {cs}");
        exact += (g.iter().zip(&c).all(|(a, b)| (a - b).abs() < 1e-5)) as usize;
    }
    assert!(
        exact * 10 >= boxes.len() * 9,
        "only {exact} of {} identical",
        boxes.len()
    );
    // Rectification: a frame rotated by 90 degrees, described with the rotation undone,
    // gives (almost) the same descriptor as the original.
    let (sw, sh) = (120usize, 120usize);
    let base = random_frame(&mut rng, sw, sh);
    let rot: Vec<u32> = (0..sw * sh)
        .map(|i| {
            let (x, y) = (i % sw, i / sw);
            // Content rotated by +90 degrees (counter-clockwise in image coordinates).
            base[(sh - 1 - x) * sw + y]
        })
        .collect();
    let b = [30.0, 30.0, 90.0, 90.0];
    let d0 = describe_cpu(&base, sw, sh, &b, 0.0);
    let d_wrong = describe_cpu(&rot, sw, sh, &b, 0.0);
    let d_undone = describe_cpu(&rot, sw, sh, &b, -std::f32::consts::FRAC_PI_2);
    assert!(
        cosine(&d0, &d_undone) > cosine(&d0, &d_wrong),
        "rectification does not help"
    );
    assert!(cosine(&d0, &d_undone) > 0.97);
    assert_eq!(d0.len(), DIM);
}

#[test]
fn view_slots_attend_update_and_replace() {
    let cfg = SlotConfig::default();
    let mut s = ViewSlots::default();
    assert!(s.similarity(&[1.0, 0.0], &cfg).is_none());
    s.update(&[1.0, 0.0, 0.0], (0.0, 0.0), &cfg);
    assert_eq!(s.slots.len(), 1);
    // The same view and a similar descriptor: moving average in the same slot.
    s.update(&[0.9, 0.1, 0.0], (0.1, 0.0), &cfg);
    assert_eq!(s.slots.len(), 1);
    assert_eq!(s.slots[0].uses, 2);
    assert!(s.slots[0].descriptor[1] > 0.0);
    // A new view takes a new slot.
    s.update(&[0.0, 1.0, 0.0], (1.5, 0.0), &cfg);
    assert_eq!(s.slots.len(), 2);
    // Attention: a query like the second view scores near 1, unlike a plain mean of slots.
    let q = [0.0, 1.0, 0.0];
    let sim = s.similarity(&q, &cfg).unwrap();
    assert!(sim > 0.95, "{sim}");
    let mean = s
        .slots
        .iter()
        .map(|sl| cosine(&sl.descriptor, &q))
        .sum::<f32>()
        / 2.0;
    assert!(sim > mean + 0.3);
    // Full: the least used slot is replaced.
    s.update(&[0.0, 0.0, 1.0], (3.0, 0.0), &cfg);
    s.update(&[1.0, 1.0, 0.0], (0.0, 1.0), &cfg);
    assert_eq!(s.slots.len(), 4);
    s.update(&[1.0, 0.0, 1.0], (-2.0, -1.0), &cfg);
    assert_eq!(s.slots.len(), 4);
    assert!(s.slots.iter().any(|sl| sl.view == (-2.0, -1.0)));
    assert!(
        s.slots.iter().any(|sl| sl.uses == 2),
        "the most used slot survives"
    );
}

#[test]
fn external_embeddings_file() {
    let dir = common::tmpdir("emb", "");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("emb.txt");
    std::fs::write(
        &p,
        "# frame,l,t,w,h,vector\n1,10,20,30,40,0.1,0.2,0.3\n2,5.5,6,7,8,1,0,0\n",
    )
    .unwrap();
    let e = Embeddings::read(&p).unwrap();
    assert_eq!(e.dim, 3);
    let b = homview::geometry::BoxLTWH {
        left: 5.5,
        top: 6.0,
        width: 7.0,
        height: 8.0,
    };
    assert_eq!(e.get(2, &b), Some(&[1.0f32, 0.0, 0.0][..]));
    assert!(e.get(1, &b).is_none());
    std::fs::write(&p, "1,10,20,30,40,0.1,0.2\n1,10,20,30,41,0.1\n").unwrap();
    let msg = Embeddings::read(&p).unwrap_err().to_string();
    assert!(msg.contains("emb.txt:2") && msg.contains("vector"), "{msg}");
    std::fs::write(&p, "x,10,20,30,40,0.1\n").unwrap();
    assert!(Embeddings::read(&p)
        .unwrap_err()
        .to_string()
        .contains("frame"));
}
