//! The tracker's ablation table, measured: HOTA, IDF1, MOTA and IDSW per synthetic preset (over
//! several seeds, combined with TrackEval's rules) for full HomView, online (Tracker::step, with
//! and without coasting), --no-hmf --no-vcil (plain IoU), --no-vcil, --no-fhe, the
//! velocity model, and h in 1, 5, 10, 20. Run:
//! `cargo run --release --example track_table -- [FRAMES] [WxH] [seeds e.g. 1,2] ['HomView (h=10)|--no-vcil']`
//! (defaults: 150 frames, 1280x720, seeds 1,2).

use homview::eval::{evaluate_sequence, Protocol, Stats};
use homview::gpu::{Backend, Compute};
use homview::run::track_sequence;
use homview::synth::{self, Preset, SynthConfig};
use homview::track::TrackOptions;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(150);
    let (w, h) = args
        .get(2)
        .and_then(|s| s.split_once('x'))
        .map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap()))
        .unwrap_or((1280u32, 720u32));
    let seeds: Vec<u64> = args
        .get(3)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1, 2]);
    // Optional 4th argument: the variants to run, by name, separated by '|'.
    let only: Option<Vec<String>> = args
        .get(4)
        .map(|s| s.split('|').map(str::to_string).collect());
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    let root = std::env::temp_dir().join("homview-track-table");
    type Variant = (&'static str, Box<dyn Fn(&mut TrackOptions)>);
    let variants: Vec<Variant> = vec![
        ("HomView (h=10)", Box::new(|_o: &mut TrackOptions| {})),
        (
            "--no-hmf --no-vcil",
            Box::new(|o: &mut TrackOptions| {
                o.tracker.hmf = false;
                o.tracker.vcil = false;
            }),
        ),
        (
            "--no-vcil",
            Box::new(|o: &mut TrackOptions| o.tracker.vcil = false),
        ),
        (
            "--no-fhe",
            Box::new(|o: &mut TrackOptions| o.use_fhe = false),
        ),
        (
            "velocity off",
            Box::new(|o: &mut TrackOptions| o.tracker.velocity = false),
        ),
        (
            "online",
            Box::new(|o: &mut TrackOptions| o.fhe.mode = homview::fhe::Mode::Online),
        ),
        (
            "online, coast off",
            Box::new(|o: &mut TrackOptions| {
                o.fhe.mode = homview::fhe::Mode::Online;
                o.tracker.coast_frames = 0;
            }),
        ),
        ("h=1", Box::new(|o: &mut TrackOptions| o.fhe.h = 1)),
        ("h=5", Box::new(|o: &mut TrackOptions| o.fhe.h = 5)),
        ("h=20", Box::new(|o: &mut TrackOptions| o.fhe.h = 20)),
    ];
    let variants: Vec<_> = variants
        .into_iter()
        .filter(|(n, _)| only.as_ref().is_none_or(|o| o.iter().any(|x| x == n)))
        .collect();
    println!(
        "{} frames {}x{}, seeds {:?}, {}",
        frames,
        w,
        h,
        seeds,
        compute.name()
    );
    println!("| preset | variant | HOTA | IDF1 | MOTA | IDSW | fps |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let mut overall: Vec<(Stats, f64, usize)> = variants
        .iter()
        .map(|_| (Stats::default(), 0.0, 0))
        .collect();
    for preset in Preset::ALL {
        let seqs: Vec<_> = seeds
            .iter()
            .map(|&s| {
                synth::generate(&SynthConfig::new(preset, s, frames, w, h), &root).expect("synth")
            })
            .collect();
        for (vi, (name, apply)) in variants.iter().enumerate() {
            let mut stats = Stats::default();
            let (mut secs, mut nframes) = (0.0, 0);
            for s in &seqs {
                let seq = homview::io::Sequence::open(&s.dir).expect("seq");
                let mut opts = TrackOptions::default();
                apply(&mut opts);
                // "online" variants run the live Tracker::step path (no look-ahead, no gap filling).
                let (rows, sum) = if opts.fhe.mode == homview::fhe::Mode::Online {
                    let dets = homview::io::read_detections(&s.dir.join("det/det.txt"), None)
                        .expect("det")
                        .rows;
                    homview::run::track_online(
                        &compute,
                        &seq,
                        dets,
                        Vec::new(),
                        &opts,
                        &mut |_, _| {},
                    )
                    .expect("track")
                } else {
                    track_sequence(&compute, &seq, &opts, &mut |_, _| {}).expect("track")
                };
                let gt = homview::io::read_gt(&s.dir.join("gt/gt.txt"), None)
                    .expect("gt")
                    .rows;
                let r = evaluate_sequence(&seq.name, &gt, &rows, frames, Protocol::Default)
                    .expect("eval");
                stats.add(&r.stats);
                secs += sum.seconds;
                nframes += sum.frames;
            }
            let m = stats.summary();
            println!(
                "| {} | {} | {:.1} | {:.1} | {:.1} | {} | {:.0} |",
                preset.name(),
                name,
                100.0 * m.hota,
                100.0 * m.idf1,
                100.0 * m.mota,
                m.idsw,
                nframes as f64 / secs
            );
            overall[vi].0.add(&stats);
            overall[vi].1 += secs;
            overall[vi].2 += nframes;
        }
    }
    for ((name, _), (stats, secs, n)) in variants.iter().zip(&overall) {
        let m = stats.summary();
        println!(
            "| ALL | {} | {:.1} | {:.1} | {:.1} | {} | {:.0} |",
            name,
            100.0 * m.hota,
            100.0 * m.idf1,
            100.0 * m.mota,
            m.idsw,
            *n as f64 / secs
        );
    }
}
