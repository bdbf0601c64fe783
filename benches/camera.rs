//! The camera stage on the CPU twins (what `auto` picks where no GPU exists), on frames decoded
//! beforehand: ms per frame for key and derived frames, offline and online, beside the time
//! the same JPEGs take to decode (the baseline, same run, as a ratio), and the mean grid error
//! of H(t-1 -> t) against the exact `homography.txt`.
//! Run: `cargo bench --bench camera [-- FRAMES WxH preset,preset,..]`
//! (defaults: 120 frames, 1280x720, jerky and pan, seed 901).

use std::time::Instant;

use homview::features::pyramid::pack_rgba;
use homview::fhe::{FheConfig, FheEngine, Mode};
use homview::gpu::Compute;
use homview::synth::{self, Preset, SynthConfig};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let frames: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(120);
    let (w, h) = args
        .get(1)
        .and_then(|s| s.split_once('x'))
        .map(|(a, b)| (a.parse().expect("width"), b.parse().expect("height")))
        .unwrap_or((1280u32, 720u32));
    let presets: Vec<Preset> = args
        .get(2)
        .map(|s| {
            s.split(',')
                .map(|x| <Preset as clap::ValueEnum>::from_str(x, true).expect("preset"))
                .collect()
        })
        .unwrap_or(vec![Preset::Jerky, Preset::Pan]);
    let root = std::env::temp_dir().join("homview-bench-camera");
    println!("camera stage, CPU twins, {frames} frames {w}x{h}, medians of 3 passes");
    for preset in presets {
        let cfg = SynthConfig::new(preset, 901, frames, w, h);
        let dir = root.join(cfg.name());
        if !dir.join("homography.txt").exists() {
            synth::generate(&cfg, &root).expect("synth");
        }
        let seq = homview::io::Sequence::open(&dir).expect("sequence");
        let exact = homview::io::read_homography_txt(&dir.join("homography.txt"))
            .expect("exact homographies");
        // Decoding, the baseline: every JPEG of the sequence, one thread.
        let mut decode = Vec::new();
        let mut rgba = Vec::new();
        for pass in 0..3 {
            let t = Instant::now();
            for i in 0..frames {
                let f = homview::io::frames::decode_image(&seq.frames[i], None).expect("frame");
                if pass == 0 {
                    rgba.push(pack_rgba(&f.rgba));
                }
            }
            decode.push(t.elapsed().as_secs_f64() * 1e3 / frames as f64);
        }
        let decode = median(decode);
        for mode in [Mode::Offline, Mode::Online] {
            let cfg = FheConfig {
                mode,
                ..FheConfig::default()
            };
            let (mut whole, mut key, mut derived, mut err) = (vec![], vec![], vec![], 0.0);
            for _ in 0..3 {
                let mut engine = FheEngine::new(&Compute::Cpu, cfg.clone(), w as usize, h as usize);
                let mut out = Vec::new();
                // Copies made before the clock starts: the engine takes its frames by value.
                let pass: Vec<Vec<u32>> = rgba.clone();
                let t = Instant::now();
                for (i, f) in pass.into_iter().enumerate() {
                    out.extend(engine.push(i, f, Vec::new()).expect("push"));
                }
                out.extend(engine.finish().expect("finish"));
                whole.push(t.elapsed().as_secs_f64() * 1e3 / frames as f64);
                let ms = |keep: fn(&homview::fhe::Source) -> bool| {
                    let v: Vec<f64> = out
                        .iter()
                        .filter(|e| keep(&e.diag.source))
                        .map(|e| e.diag.ms)
                        .collect();
                    v.iter().sum::<f64>() / v.len().max(1) as f64
                };
                key.push(ms(|s| s.is_key()));
                derived.push(ms(|s| s.is_derived()));
                err = out
                    .iter()
                    .skip(1)
                    .map(|e| e.to_prev.grid_error(&exact[e.index], w as f64, h as f64))
                    .sum::<f64>()
                    / (out.len() - 1) as f64;
            }
            let whole = median(whole);
            println!(
                "  {preset:?} {mode:?}: {whole:.2} ms/frame (key {:.1}, derived {:.2}); decoding \
                 {decode:.2} ms/frame; camera/decode {:.2}; grid error {err:.4} px",
                median(key),
                median(derived),
                whole / decode,
            );
        }
    }
}
