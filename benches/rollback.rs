//! What the live tracker's all-or-nothing update costs: before every step the live path
//! snapshots the tracker's state ([`TrackerCore::snapshot`]) so a failed step can be put back.
//! Measured in one run, as a ratio: association alone (`TrackerCore` with the sequence's exact
//! homographies, no appearance: the part the snapshot is largest against) with and without the
//! snapshot, alternating, three times each; then the whole live frame (`track_online`) for
//! scale. 1280x720 pan, about 100 objects per frame. Run: `cargo bench --bench rollback`.

use std::time::Instant;

use homview::gpu::{Backend, Compute};
use homview::synth::{self, Preset, SynthConfig};
use homview::track::{TrackOptions, TrackerConfig, TrackerCore};
use homview::Detection;

fn main() {
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    println!("compute: {}", compute.name());
    let root = std::env::temp_dir().join("homview-bench-rollback");
    let mut cfg = SynthConfig::new(Preset::Pan, 7, 300, 1280, 720);
    cfg.density = Some(130.0);
    let s = synth::generate(&cfg, &root).expect("synth");
    let seq = homview::io::Sequence::open(&s.dir).expect("seq");
    let det_path = seq.det_path.clone().expect("det.txt");
    let dets = homview::io::read_detections(&det_path, Some(seq.len() as u32))
        .expect("det.txt")
        .rows;
    let hs = homview::io::read_homography_txt(&s.dir.join("homography.txt")).expect("H");
    let mut frames: Vec<Vec<Detection>> = vec![Vec::new(); seq.len()];
    for d in &dets {
        frames[d.frame as usize - 1].push(*d);
    }
    println!(
        "{}: {} frames, {:.0} detections per frame",
        seq.name,
        seq.len(),
        dets.len() as f64 / seq.len() as f64
    );
    let run = |snapshot: bool| {
        let mut core = TrackerCore::new(TrackerConfig::default());
        core.set_frame_size(1280, 720);
        let (t0, mut in_snapshot) = (Instant::now(), 0.0);
        for (t, d) in frames.iter().enumerate() {
            let ts = Instant::now();
            let saved = snapshot.then(|| core.snapshot());
            in_snapshot += ts.elapsed().as_secs_f64();
            core.step(&compute, t, &hs[t], d).expect("step");
            let ts = Instant::now();
            drop(saved);
            in_snapshot += ts.elapsed().as_secs_f64();
        }
        (t0.elapsed().as_secs_f64(), in_snapshot)
    };
    let (mut plain, mut with, mut snap) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        plain.push(run(false).0);
        let (total, in_snapshot) = run(true);
        with.push(total);
        snap.push(in_snapshot);
    }
    for v in [&mut plain, &mut with, &mut snap] {
        v.sort_by(f64::total_cmp);
    }
    let n = seq.len() as f64;
    println!(
        "association alone: median {:.3} ms/frame without the snapshot, {:.3} with; ratio {:.3}; \
         the snapshot's own time (clone + drop) {:.4} ms/frame",
        plain[1] * 1e3 / n,
        with[1] * 1e3 / n,
        with[1] / plain[1],
        snap[1] * 1e3 / n
    );
    let (_, sum) = homview::run::track_online(
        &compute,
        &seq,
        dets.clone(),
        Vec::new(),
        &TrackOptions::default(),
        &mut |_, _| {},
    )
    .expect("online");
    let whole = sum.seconds * 1e3 / n;
    println!(
        "whole live frame (track_online, snapshot included): {whole:.2} ms/frame; the snapshot's \
         own time is {:.3}% of it",
        100.0 * snap[1] * 1e3 / n / whole
    );
}
