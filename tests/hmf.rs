//! HMF: the kernel against its CPU twin on random boxes and homographies, the exact IoU against
//! an independent polygon reference, degenerate projections, 2000 x 2000 matrices and chunking.

mod common;

use homview::geometry::Homography;
use homview::hmf::{hmf_matrix_cpu, hmf_pair, iou, GpuHmf, Ltrb, TrackInput};

fn random_h(rng: &mut common::TestRng, strength: f64) -> Homography {
    Homography::from_row_major(&[
        1.0 + rng.range(-0.1, 0.1) * strength,
        rng.range(-0.1, 0.1) * strength,
        rng.range(-40.0, 40.0) * strength,
        rng.range(-0.1, 0.1) * strength,
        1.0 + rng.range(-0.1, 0.1) * strength,
        rng.range(-40.0, 40.0) * strength,
        rng.range(-2e-4, 2e-4) * strength,
        rng.range(-2e-4, 2e-4) * strength,
        1.0,
    ])
}

fn random_box(rng: &mut common::TestRng) -> Ltrb {
    let (x, y) = (rng.range(0.0, 600.0), rng.range(0.0, 400.0));
    let (w, h) = (rng.range(5.0, 120.0), rng.range(5.0, 120.0));
    [x as f32, y as f32, (x + w) as f32, (y + h) as f32]
}

/// Independent reference in f64: clip the box by the quad's edges (the other way round from the
/// kernel) and take shoelace areas.
fn reference_iou(h: &Homography, src: &Ltrb, dst: &Ltrb) -> f64 {
    let corners = [
        (src[0], src[1]),
        (src[2], src[1]),
        (src[2], src[3]),
        (src[0], src[3]),
    ];
    let mut quad = Vec::new();
    for (x, y) in corners {
        match h.apply(x as f64, y as f64) {
            Some(p) => quad.push(p),
            None => return 0.0,
        }
    }
    let area = |p: &[(f64, f64)]| {
        let mut a = 0.0;
        for i in 0..p.len() {
            let (u, v) = (p[i], p[(i + 1) % p.len()]);
            a += u.0 * v.1 - v.0 * u.1;
        }
        a / 2.0
    };
    if area(&quad) <= 0.0 {
        return 0.0;
    }
    let mut poly: Vec<(f64, f64)> = vec![
        (dst[0] as f64, dst[1] as f64),
        (dst[2] as f64, dst[1] as f64),
        (dst[2] as f64, dst[3] as f64),
        (dst[0] as f64, dst[3] as f64),
    ];
    for i in 0..4 {
        let (a, b) = (quad[i], quad[(i + 1) % 4]);
        let side = |p: (f64, f64)| (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
        let mut next = Vec::new();
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                next.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                next.push((p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t));
            }
        }
        poly = next;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let inter = area(&poly).abs();
    let b = ((dst[2] - dst[0]) * (dst[3] - dst[1])) as f64;
    inter / (area(&quad) + b - inter)
}

#[test]
fn exact_iou_agrees_with_an_independent_polygon_reference() {
    let mut rng = common::TestRng::fresh();
    let mut nonzero = 0;
    for _ in 0..2000 {
        let h = random_h(&mut rng, 1.0);
        let a = random_box(&mut rng);
        // Half the time the detection is the projected box, jittered: large overlaps.
        let b = if rng.uniform() < 0.5 {
            let q = [
                h.apply(a[0] as f64, a[1] as f64).unwrap(),
                h.apply(a[2] as f64, a[3] as f64).unwrap(),
            ];
            let mut j = || rng.range(-6.0, 6.0) as f32;
            [
                q[0].0 as f32 + j(),
                q[0].1 as f32 + j(),
                q[1].0 as f32 + j(),
                q[1].1 as f32 + j(),
            ]
        } else {
            random_box(&mut rng)
        };
        if b[2] <= b[0] || b[3] <= b[1] {
            continue;
        }
        let t = TrackInput::new(a, &h);
        let inv = h.inverse().unwrap();
        let want = 0.5 * (reference_iou(&h, &a, &b) + reference_iou(&inv, &b, &a));
        let got = hmf_pair(&t, &b) as f64;
        assert!((got - want).abs() < 2e-4, "hmf {got} vs reference {want}");
        nonzero += (want > 0.05) as usize;
    }
    assert!(nonzero > 500, "too few overlapping pairs tested: {nonzero}");
    // The identity reduces to plain IoU.
    let a = [10.0, 10.0, 50.0, 40.0];
    let b = [20.0, 15.0, 70.0, 45.0];
    let t = TrackInput::new(a, &Homography::identity());
    assert!((hmf_pair(&t, &b) - iou(&a, &b)).abs() < 1e-6);
}

#[test]
fn degenerate_projections_give_zero_not_nan() {
    let b: Ltrb = [100.0, 100.0, 150.0, 140.0];
    // A corner behind the camera (w < 0 for x large).
    let behind = Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -0.009, 0.0, 1.0]);
    // Forward projection degenerate: only the backward half can contribute.
    let v = hmf_pair(&TrackInput::new([100.0, 100.0, 200.0, 140.0], &behind), &b);
    assert!(v.is_finite() && v <= 0.5, "{v}");
    // A mirror turns the quad over: not convex with the box's orientation.
    let mirror = Homography::from_row_major(&[-1.0, 0.0, 250.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let m = TrackInput::new(b, &mirror);
    assert_eq!(
        hmf_pair(&m, &b),
        0.0,
        "flipped quads in both directions score 0"
    );
    let nan = TrackInput {
        bbox: b,
        fwd: [f32::NAN; 9],
        bwd: [f32::NAN; 9],
    };
    assert_eq!(hmf_pair(&nan, &b), 0.0);
    let inf = TrackInput {
        bbox: b,
        fwd: [f32::INFINITY; 9],
        bwd: [0.0; 9],
    };
    assert_eq!(hmf_pair(&inf, &b), 0.0);
    // Zero-area boxes.
    let flat: Ltrb = [10.0, 10.0, 10.0, 30.0];
    assert_eq!(
        hmf_pair(&TrackInput::new(flat, &Homography::identity()), &flat),
        0.0
    );
}

#[test]
fn gpu_hmf_matches_cpu_twin_and_writes_every_element() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let mut gpu = GpuHmf::new(&ctx);
    for &(nt, nd) in &[(1usize, 1usize), (37, 91), (300, 17), (130, 260)] {
        let tracks: Vec<TrackInput> = (0..nt)
            .map(|_| {
                let mut t = TrackInput::new(random_box(&mut rng), &random_h(&mut rng, 1.0));
                if rng.uniform() < 0.05 {
                    t.fwd[6] = -0.01; // a corner behind the camera
                }
                t
            })
            .collect();
        let mut dets: Vec<Ltrb> = (0..nd).map(|_| random_box(&mut rng)).collect();
        // Some detections exactly where tracks project, so the matrix is not mostly zeros.
        for k in 0..nd.min(nt) / 2 {
            dets[k] = tracks[k].bbox;
        }
        gpu.poison(&ctx);
        let got = gpu.compute(&ctx, &tracks, &dets).unwrap();
        let want = hmf_matrix_cpu(&tracks, &dets);
        assert_eq!(got.len(), nt * nd);
        assert!(
            got.iter().all(|v| v.is_finite()),
            "an element was left unwritten (NaN sentinel)"
        );
        for (i, (a, b)) in got.iter().zip(&want).enumerate() {
            assert!((a - b).abs() < 1e-4, "{nt}x{nd} entry {i}: gpu {a} cpu {b}");
        }
        assert!(want.iter().filter(|&&v| v > 0.1).count() >= nd.min(nt) / 4);
    }
}

#[test]
fn gpu_hmf_handles_2000_by_2000_and_chunks() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let mut gpu = GpuHmf::new(&ctx);
    let n = 2000;
    let tracks: Vec<TrackInput> = (0..n)
        .map(|_| TrackInput::new(random_box(&mut rng), &random_h(&mut rng, 0.3)))
        .collect();
    let dets: Vec<Ltrb> = (0..n).map(|_| random_box(&mut rng)).collect();
    let full = gpu.compute(&ctx, &tracks, &dets).unwrap();
    assert_eq!(full.len(), n * n);
    assert!(full.iter().all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0));
    for _ in 0..2000 {
        let (i, j) = ((rng.next_u32() as usize) % n, (rng.next_u32() as usize) % n);
        let want = hmf_pair(&tracks[i], &dets[j]);
        assert!((full[i * n + j] - want).abs() < 1e-4);
    }
    // Forced chunks of 333 rows give the same matrix.
    gpu.set_max_entries(333 * n);
    let chunked = gpu.compute(&ctx, &tracks, &dets).unwrap();
    assert_eq!(chunked, full);
}

/// Small boxes far from the origin, as a drone's cars and people are: a track's box and a
/// detection a pixel or two away, through a homography close to a frame-to-frame one.
fn small_far_pairs(rng: &mut common::TestRng, n: usize) -> (Vec<TrackInput>, Vec<Ltrb>) {
    let mut tracks = Vec::new();
    let mut dets = Vec::new();
    for _ in 0..n {
        let (x, y) = (rng.range(300.0, 1800.0), rng.range(200.0, 1000.0));
        let (w, h) = (rng.range(5.0, 14.0), rng.range(5.0, 14.0));
        let b = [x as f32, y as f32, (x + w) as f32, (y + h) as f32];
        let (dx, dy) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
        let d = [
            b[0] + dx as f32,
            b[1] + dy as f32,
            b[2] + dx as f32,
            b[3] + dy as f32,
        ];
        tracks.push(TrackInput::new(b, &random_h(rng, 0.05)));
        dets.push(d);
    }
    (tracks, dets)
}

/// The HMF of a pair in f64 through the reference clipper, both directions as the kernel.
fn reference_hmf(t: &TrackInput, d: &Ltrb) -> f64 {
    let h = |m: &[f32; 9]| Homography::from_row_major(&m.map(|v| v as f64));
    0.5 * (reference_iou(&h(&t.fwd), &t.bbox, d) + reference_iou(&h(&t.bwd), d, &t.bbox))
}

#[test]
fn small_boxes_far_from_the_origin_keep_their_area() {
    // Shoelace sums of absolute coordinates lost a 8-pixel box's area to cancellation (errors
    // of 1.5e-3 here, and 6e-4 between kernel and twin: enough for them to order two
    // candidates differently); areas relative to the box corner leave the f32 rounding of
    // the projected corners (2e-5 here).
    let mut rng = common::TestRng::fresh();
    let (tracks, dets) = small_far_pairs(&mut rng, 4000);
    let mut worst = 0f64;
    let mut overlapping = 0;
    for (t, d) in tracks.iter().zip(&dets) {
        let want = reference_hmf(t, d);
        overlapping += (want > 0.1) as usize;
        worst = worst.max((hmf_pair(t, d) as f64 - want).abs());
    }
    assert!(overlapping > 1500, "{overlapping} overlapping pairs");
    assert!(
        worst < 1e-4,
        "largest error against the f64 reference: {worst:e}"
    );
}

#[test]
fn gpu_hmf_agrees_with_its_twin_on_small_boxes_far_from_the_origin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let (tracks, dets) = small_far_pairs(&mut rng, 300);
    let mut gpu = GpuHmf::new(&ctx);
    gpu.poison(&ctx);
    let got = gpu.compute(&ctx, &tracks, &dets).unwrap();
    let want = hmf_matrix_cpu(&tracks, &dets);
    assert_eq!(got.len(), want.len());
    assert!(
        got.iter().all(|v| v.is_finite()),
        "an element was left unwritten"
    );
    let worst = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    assert!(want.iter().filter(|&&v| v > 0.1).count() >= 150);
    assert!(worst < 1e-5, "kernel against twin: {worst:e}");
}
