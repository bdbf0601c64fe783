//! Several streams' frames in one submission (`Engine::batch_streams`, what `--jobs N` and
//! several live URLs turn on): four sequences tracked on four threads on one device give the
//! same rows as with every frame submitted on its own, in fewer submissions per frame.

mod common;

use std::time::Duration;

use homview::gpu::Compute;
use homview::run::{track_detections, track_online};
use homview::track::TrackOptions;

/// Tracks every sequence on a thread of its own, all at once; online or offline.
fn track_all(
    compute: &Compute,
    seqs: &[homview::io::Sequence],
    online: bool,
) -> Vec<Vec<homview::detection::TrackRow>> {
    std::thread::scope(|s| {
        let handles: Vec<_> = seqs
            .iter()
            .map(|seq| {
                s.spawn(move || {
                    let det = homview::io::read_detections(seq.det_path.as_ref().unwrap(), None)
                        .unwrap()
                        .rows;
                    let opts = TrackOptions::default();
                    let scoped = compute.scoped();
                    let track = if online {
                        track_online
                    } else {
                        track_detections
                    };
                    track(&scoped, seq, det, Vec::new(), &opts, &mut |_, _| {})
                        .unwrap()
                        .0
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

#[test]
fn four_streams_in_shared_submissions_give_the_rows_of_one_at_a_time_in_fewer_submissions() {
    let Some(ctx) = common::gpu() else { return };
    let root = common::tmpdir("gather", "four");
    let seqs: Vec<homview::io::Sequence> = (0..4)
        .map(|k| {
            let cfg =
                homview::synth::SynthConfig::new(homview::synth::Preset::Pan, 61 + k, 24, 320, 180);
            let s = homview::synth::generate(&cfg, &root).unwrap();
            homview::io::Sequence::open(&s.dir).unwrap()
        })
        .collect();
    let frames = (4 * 24) as f64;
    for online in [false, true] {
        let engine = homview::Engine::from_compute(Compute::Gpu(ctx.clone()));
        let compute = engine.compute();
        let before = ctx.process_counters().submissions;
        let alone = track_all(compute, &seqs, online);
        let alone_subs = (ctx.process_counters().submissions - before) as f64 / frames;
        // A generous window: on this 2-core machine four threads are rarely in step.
        engine.batch_streams(4, Duration::from_millis(20));
        let before = ctx.process_counters().submissions;
        let gathered = track_all(compute, &seqs, online);
        let gathered_subs = (ctx.process_counters().submissions - before) as f64 / frames;
        engine.batch_streams(1, Duration::ZERO);
        for (k, (a, g)) in alone.iter().zip(&gathered).enumerate() {
            assert!(a.len() > 100, "sequence {k}: {} rows", a.len());
            assert_eq!(
                a, g,
                "sequence {k} (online {online}): rows differ when gathered"
            );
        }
        eprintln!(
            "online {online}: {alone_subs:.2} submissions a frame alone, {gathered_subs:.2} gathered"
        );
        assert!(
            gathered_subs < 0.9 * alone_subs,
            "online {online}: {gathered_subs:.2} submissions a frame gathered vs {alone_subs:.2} alone"
        );
    }
}
