//! End-to-end tracking speed at 1280x720 with about 100 objects per frame and h = 10: JPEG
//! decoding (prefetch thread), key-frame HE, FHE, HMF and association, on a synthetic pan
//! sequence; and, in the same run as the baseline, plain IoU association without homographies.
//! Run: `cargo bench --bench track`.

use homview::gpu::{Backend, Compute};
use homview::run::track_sequence;
use homview::synth::{self, Preset, SynthConfig};
use homview::track::TrackOptions;

fn main() {
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    println!("compute: {}", compute.name());
    let root = std::env::temp_dir().join("homview-bench-track");
    let mut cfg = SynthConfig::new(Preset::Pan, 7, 300, 1280, 720);
    cfg.density = Some(130.0);
    let s = synth::generate(&cfg, &root).expect("synth");
    let seq = homview::io::Sequence::open(&s.dir).expect("seq");
    println!(
        "{}: {} frames 1280x720, {:.0} ground-truth objects per frame, {:.0} detections per frame",
        seq.name,
        s.frames,
        s.gt_rows as f64 / s.frames as f64,
        s.det_rows as f64 / s.frames as f64
    );
    // The motion model's cost, as a ratio in the same run: the Kalman filter with its motion
    // term (the default) against the alpha-beta velocity it replaced.
    type Variant = (&'static str, fn(&mut TrackOptions));
    let variants: [Variant; 3] = [
        ("HomView (HMF, FHE h=10, Kalman motion)", |_| {}),
        ("HomView with the alpha-beta velocity instead", |o| {
            o.tracker.kalman = false;
            o.tracker.motion_weight = 0.0;
        }),
        ("plain IoU, no homographies", |o| {
            o.tracker.hmf = false;
            o.tracker.vcil = false;
        }),
    ];
    // Decoding alone, on one thread, with the tracker's own decoder: what the whole process is
    // compared with (issue 21: at most 1.0x of it is the aim).
    let mut decode_s = Vec::new();
    for _ in 0..3 {
        let t = std::time::Instant::now();
        for (i, path) in seq.frames.iter().enumerate() {
            let f = homview::io::frames::decode_frame(
                path,
                i as u32 + 1,
                Some((seq.width, seq.height)),
            )
            .expect("decode");
            std::hint::black_box(&f.rgba);
        }
        decode_s.push(t.elapsed().as_secs_f64());
    }
    decode_s.sort_by(f64::total_cmp);
    println!(
        "decoding alone, one thread: median {:.2} s ({:.1} fps; runs {:.2} / {:.2} / {:.2} s)",
        decode_s[1],
        seq.len() as f64 / decode_s[1],
        decode_s[0],
        decode_s[1],
        decode_s[2]
    );
    let mut medians = Vec::new();
    for (label, set) in variants {
        let mut fps = Vec::new();
        let mut last = None;
        for _ in 0..3 {
            let mut opts = TrackOptions::default();
            set(&mut opts);
            let (_, sum) = track_sequence(&compute, &seq, &opts, &mut |_, _| {}).expect("track");
            fps.push(sum.fps());
            last = Some(sum);
        }
        fps.sort_by(f64::total_cmp);
        let sum = last.expect("three runs");
        println!(
            "{label}: median {:.1} fps end to end (runs {:.1} / {:.1} / {:.1}); ms/frame: decode wait {:.2}, homography {:.2}, hmf {:.2}, assign {:.2}",
            fps[1], fps[0], fps[1], fps[2], sum.ms_decode, sum.ms_homography, sum.ms_hmf, sum.ms_assign
        );
        medians.push(fps[1]);
        println!(
            "  whole process / decoding alone: {:.2}x the time",
            (seq.len() as f64 / fps[1]) / decode_s[1]
        );
    }
    println!(
        "Kalman motion / alpha-beta: {:.3} of the speed",
        medians[0] / medians[1]
    );
    // The live path (Tracker::step frame by frame, online FHE), the same two motion models.
    let det_path = seq.det_path.clone().expect("det.txt");
    let mut live = Vec::new();
    for (label, set) in &variants[..2] {
        let mut fps = Vec::new();
        for _ in 0..3 {
            let mut opts = TrackOptions::default();
            set(&mut opts);
            let dets = homview::io::read_detections(&det_path, Some(seq.len() as u32))
                .expect("det.txt")
                .rows;
            let (_, sum) =
                homview::run::track_online(&compute, &seq, dets, Vec::new(), &opts, &mut |_, _| {})
                    .expect("track online");
            fps.push(sum.fps());
        }
        fps.sort_by(f64::total_cmp);
        println!(
            "online, {label}: median {:.1} fps end to end (runs {:.1} / {:.1} / {:.1})",
            fps[1], fps[0], fps[1], fps[2]
        );
        live.push(fps[1]);
    }
    println!(
        "online: Kalman motion / alpha-beta: {:.3} of the speed",
        live[0] / live[1]
    );
}
