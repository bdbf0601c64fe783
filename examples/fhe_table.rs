//! The ablation on h, measured: per-frame grid error of H(t-1 -> t) against the exact
//! `homography.txt`, and time per frame, for every preset, interpolation and h.
//! Run: `cargo run --release --example fhe_table -- [FRAMES] [WxH] [h,h,..] [interp,..] [preset,..]`
//! (defaults: 90 frames, 1280x720, h = 1,2,5,10,20,30, all interpolations, all presets).

use homview::fhe::{run_sequence, FheConfig, Interp, Mode};
use homview::gpu::{Backend, Compute};
use homview::synth::{self, Preset, SynthConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(90);
    let (w, h) = args
        .get(2)
        .and_then(|s| s.split_once('x'))
        .map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap()))
        .unwrap_or((1280u32, 720u32));
    let hs: Vec<usize> = args
        .get(3)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1, 2, 5, 10, 20, 30]);
    let interps: Vec<Interp> = args
        .get(4)
        .map(|s| {
            s.split(',')
                .map(|x| <Interp as clap::ValueEnum>::from_str(x, true).unwrap())
                .collect()
        })
        .unwrap_or(vec![
            Interp::Time,
            Interp::Geodesic,
            Interp::Alpha,
            Interp::Fit,
        ]);
    let presets: Vec<Preset> = args
        .get(5)
        .map(|s| {
            s.split(',')
                .map(|x| <Preset as clap::ValueEnum>::from_str(x, true).unwrap())
                .collect()
        })
        .unwrap_or(Preset::ALL.to_vec());
    let mode = if std::env::var("HV_ONLINE").is_ok() {
        Mode::Online
    } else {
        Mode::Offline
    };
    let compute = Compute::open(Backend::Auto, None).expect("compute");
    let root = std::env::temp_dir().join("homview-fhe-table");
    println!(
        "{} frames {}x{}, mode {:?}, {}",
        frames,
        w,
        h,
        mode,
        compute.name()
    );
    println!("| preset | interp | h | mean px | p95 px | ms/frame | fallbacks |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for preset in &presets {
        let s = synth::generate(&SynthConfig::new(*preset, 1, frames, w, h), &root).expect("synth");
        let truth = homview::io::read_homography_txt(&s.dir.join("homography.txt")).expect("truth");
        let seq = homview::io::Sequence::open(&s.dir).expect("seq");
        for &hh in &hs {
            for &interp in &interps {
                if hh == 1 && interp != Interp::Time {
                    continue; // h = 1 is plain per-frame HE: no interpolation happens.
                }
                let cfg = FheConfig {
                    h: hh,
                    interp,
                    mode,
                    ..FheConfig::default()
                };
                let t = std::time::Instant::now();
                let r = run_sequence(&compute, &seq, &cfg, &mut |_, _| {}).expect("fhe");
                let secs = t.elapsed().as_secs_f64();
                let mut errs: Vec<f64> = (1..frames)
                    .map(|i| r.to_prev[i].grid_error(&truth[i], w as f64, h as f64))
                    .collect();
                let mean = errs.iter().sum::<f64>() / errs.len() as f64;
                errs.sort_by(f64::total_cmp);
                let p95 = errs[((errs.len() as f64 * 0.95).ceil() as usize).saturating_sub(1)];
                let ms = r.diags.iter().map(|d| d.ms).sum::<f64>() / frames as f64;
                println!(
                    "| {} | {:?} | {} | {:.3} | {:.3} | {:.1} | {} |",
                    preset.name(),
                    interp,
                    hh,
                    mean,
                    p95,
                    ms,
                    r.fallbacks()
                );
                let _ = secs;
            }
        }
    }
}
