//! The engine's own counters: every WGSL entry point compiled at most once per device however
//! many sequences and wrappers use it, growing a buffer compiles nothing, a frame's descriptors
//! and HMF come back in one round trip, and submissions and readbacks per frame stay within the
//! issue-20 budget (3 each) on two sequences tracked in one process.

mod common;

use homview::gpu::{Compute, GpuContext, KernelId, KERNELS};
use homview::hmf::{hmf_matrix_cpu, GpuHmf, TrackInput};
use homview::run::track_sequence;
use homview::track::TrackOptions;

/// Every `@compute` entry point of every shader, as (file, entry).
fn entry_points() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut out = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let mut lines = src.lines();
        while let Some(l) = lines.next() {
            if l.trim_start().starts_with("@compute") {
                let f = lines.next().unwrap();
                let name = f.split("fn ").nth(1).unwrap().split('(').next().unwrap();
                let file = path.file_name().unwrap().to_string_lossy().to_string();
                out.push((file, name.trim().to_string()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_registry_names_every_entry_point_once() {
    let mut registered: Vec<(String, String)> = KERNELS
        .iter()
        .map(|k| (k.shader.to_string(), k.entry.to_string()))
        .collect();
    registered.sort();
    assert_eq!(registered, entry_points());
    for k in KERNELS {
        assert!(
            !k.wrapper.is_empty() && !k.cpu_twin.is_empty(),
            "{}",
            k.name
        );
    }
}

fn sequences(root: &std::path::Path) -> Vec<homview::io::Sequence> {
    [
        (homview::synth::Preset::Jerky, 7),
        (homview::synth::Preset::Pan, 8),
    ]
    .into_iter()
    .map(|(p, seed)| {
        let cfg = homview::synth::SynthConfig::new(p, seed, 24, 320, 240);
        let s = homview::synth::generate(&cfg, root).unwrap();
        homview::io::Sequence::open(&s.dir).unwrap()
    })
    .collect()
}

#[test]
fn kernels_compile_once_per_device_and_frames_stay_within_three_round_trips() {
    let Some(ctx) = common::gpu() else { return };
    let root = common::tmpdir("engine", "two-sequences");
    let compute = Compute::Gpu(ctx);
    let mut per_sequence = Vec::new();
    for seq in sequences(&root) {
        let scoped = compute.scoped();
        let (rows, _) =
            track_sequence(&scoped, &seq, &TrackOptions::default(), &mut |_, _| {}).unwrap();
        assert!(!rows.is_empty());
        let c = scoped.gpu().unwrap().counters();
        per_sequence.push((seq.len(), c));
    }
    let process = compute.gpu().unwrap().process_counters();
    // At most one compilation per entry point for the whole process; the second sequence
    // compiles nothing.
    assert!(process.pipelines_compiled >= 1);
    assert!(process.pipelines_compiled as usize <= KERNELS.len());
    assert_eq!(per_sequence[1].1.pipelines_compiled, 0);
    for (frames, c) in &per_sequence {
        assert!(c.submissions > 0 && c.readbacks > 0 && c.bytes_uploaded > 0);
        assert!(
            c.submissions as f64 / *frames as f64 <= 3.0,
            "submissions per frame: {c:?} over {frames} frames"
        );
        assert!(
            c.readbacks as f64 / *frames as f64 <= 3.0,
            "readbacks per frame: {c:?} over {frames} frames"
        );
    }
    // The process counts what the sequences counted.
    let sum = |f: fn(&homview::gpu::GpuCounts) -> u64| {
        per_sequence.iter().map(|(_, c)| f(c)).sum::<u64>()
    };
    assert_eq!(process.submissions, sum(|c| c.submissions));
    assert_eq!(process.readbacks, sum(|c| c.readbacks));
}

/// GPU and CPU HMF agree to f32 rounding (the kernel may fuse multiply-adds), as in tests/hmf.rs;
/// a NaN (an unwritten entry) fails.
fn close(gpu: &[f32], cpu: &[f32]) {
    assert_eq!(gpu.len(), cpu.len());
    assert!(
        cpu.iter().any(|&v| v > 0.0),
        "no overlapping pair in the test"
    );
    for (i, (a, b)) in gpu.iter().zip(cpu).enumerate() {
        assert!((a - b).abs() < 1e-4, "entry {i}: gpu {a} cpu {b}");
    }
}

#[test]
fn a_growing_buffer_compiles_nothing_and_one_matrix_is_one_round_trip() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let make = |rng: &mut common::TestRng, n: usize| -> Vec<[f32; 4]> {
        (0..n)
            .map(|_| {
                let x = rng.next_u32() as f32 / u32::MAX as f32 * 600.0;
                let y = rng.next_u32() as f32 / u32::MAX as f32 * 400.0;
                [x, y, x + 30.0, y + 50.0]
            })
            .collect()
    };
    let mut hmf = GpuHmf::new(&ctx);
    // Registry lookups after the first compile nothing.
    let _ = ctx.kernel(KernelId::Hmf);
    let compiled = ctx.counters().pipelines_compiled;
    for n in [10usize, 300, 700] {
        let dets = make(&mut rng, n);
        let boxes = make(&mut rng, n + 3);
        let h = homview::geometry::Homography::identity();
        let tracks: Vec<TrackInput> = boxes.iter().map(|b| TrackInput::new(*b, &h)).collect();
        let before = ctx.counters();
        let gpu = hmf.compute(&ctx, &tracks, &dets).unwrap();
        let after = ctx.counters().since(&before);
        close(&gpu, &hmf_matrix_cpu(&tracks, &dets));
        assert_eq!((after.submissions, after.readbacks), (1, 1), "{n} boxes");
        assert_eq!(
            after.bytes_read_back,
            (4 * tracks.len() * dets.len()) as u64
        );
        assert_eq!(after.pipelines_compiled, 0);
    }
    // Several chunks (a small binding limit) still make one submission and one readback.
    hmf.set_max_entries(1000);
    let dets = make(&mut rng, 100);
    let boxes = make(&mut rng, 90);
    let tracks: Vec<TrackInput> = boxes
        .iter()
        .map(|b| TrackInput::new(*b, &homview::geometry::Homography::identity()))
        .collect();
    let before = ctx.counters();
    let gpu = hmf.compute(&ctx, &tracks, &dets).unwrap();
    let after = ctx.counters().since(&before);
    close(&gpu, &hmf_matrix_cpu(&tracks, &dets));
    assert_eq!((after.submissions, after.readbacks), (1, 1));
    // Past one readback's limit (here 3,000 words: three chunks of 10 rows x 100 per readback),
    // a round trip per group of chunks, the same matrix.
    hmf.set_max_read_words(3000);
    let before = ctx.counters();
    let split = hmf.compute(&ctx, &tracks, &dets).unwrap();
    let after = ctx.counters().since(&before);
    assert_eq!(split, gpu);
    assert_eq!((after.submissions, after.readbacks), (3, 3), "{after:?}");
    assert_eq!(ctx.counters().pipelines_compiled, compiled);
}

#[test]
fn handles_share_the_device_and_count_on_their_own() {
    let Some(ctx) = common::gpu() else { return };
    let a = ctx.scoped();
    let b: GpuContext = ctx.scoped();
    let mut hmf = GpuHmf::new(&a);
    let d = [[1.0f32, 2.0, 30.0, 40.0]];
    let t = [TrackInput::new(
        [0.0, 0.0, 30.0, 40.0],
        &homview::geometry::Homography::identity(),
    )];
    let before = ctx.process_counters();
    hmf.compute(&a, &t, &d).unwrap();
    assert_eq!(a.counters().submissions, 1);
    assert_eq!(b.counters().submissions, 0);
    assert_eq!(ctx.process_counters().since(&before).submissions, 1);
}

#[test]
fn descriptors_and_hmf_share_one_round_trip() {
    use homview::appearance::{describe_cpu, Describer};
    use homview::gpu::{Batch, Pending};
    let Some(ctx) = common::gpu() else { return };
    let mut rng = common::TestRng::fresh();
    let (w, h) = (320usize, 240usize);
    let frame: Vec<u32> = (0..w * h).map(|_| rng.next_u32() | 0xff00_0000).collect();
    let boxes: Vec<[f32; 4]> = (0..40)
        .map(|_| {
            let x = (rng.next_u32() % 260) as f32;
            let y = (rng.next_u32() % 190) as f32;
            [x, y, x + 20.0 + (rng.next_u32() % 30) as f32, y + 30.0]
        })
        .collect();
    let id = homview::geometry::Homography::identity();
    let tracks: Vec<TrackInput> = boxes
        .iter()
        .map(|b| TrackInput::new([b[0] + 3.0, b[1] - 2.0, b[2] + 3.0, b[3] - 2.0], &id))
        .collect();
    let compute = Compute::Gpu(ctx.scoped());
    let gpu = compute.gpu().unwrap();
    let mut describer = Describer::new(&compute);
    let mut hmf = homview::hmf::Hmf::new(&compute);
    // Warm up: buffers and pipelines made outside the counted round trip.
    let mut warm = Batch::new(&compute, "warm");
    let a = describer
        .begin(&mut warm, &frame, w, h, &boxes, 0.0)
        .unwrap();
    let m = hmf.matrix(&mut warm, &tracks, &boxes).unwrap();
    Describer::finish(&mut warm, a).unwrap();
    homview::hmf::finish(&mut warm, m).unwrap();
    let before = gpu.counters();
    let mut batch = Batch::new(&compute, "frame");
    let a = describer
        .begin(&mut batch, &frame, w, h, &boxes, 0.0)
        .unwrap();
    let m = hmf.matrix(&mut batch, &tracks, &boxes).unwrap();
    assert!(matches!(a, Pending::Gpu(..)) && matches!(m, Pending::Gpu(..)));
    let matrix = homview::hmf::finish(&mut batch, m).unwrap();
    let descriptors = Describer::finish(&mut batch, a).unwrap();
    let used = gpu.counters().since(&before);
    assert_eq!((used.submissions, used.readbacks), (1, 1), "{used:?}");
    assert_eq!(used.pipelines_compiled, 0);
    close(&matrix, &hmf_matrix_cpu(&tracks, &boxes));
    // Integer corners and no rotation put samples on exact .5 positions and no fused
    // multiply-add can move them: every descriptor equals the twin's (the kernel rounds half
    // away from zero, as Rust does; WGSL's round() would not).
    let mut exact = 0;
    for (d, b) in descriptors.iter().zip(&boxes) {
        let want = describe_cpu(&frame, w, h, b, 0.0);
        let dot: f32 = d.iter().zip(want.iter()).map(|(x, y)| x * y).sum();
        assert!(dot > 0.995, "cosine {dot}");
        exact += d.iter().zip(want.iter()).all(|(x, y)| (x - y).abs() < 1e-5) as usize;
    }
    assert_eq!(exact, boxes.len(), "descriptors identical to the twin's");
}
