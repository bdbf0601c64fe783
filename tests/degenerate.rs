//! Degenerate scenes: black, uniform, noise, heavily blurred and all-moving frames, and a real
//! sequence with a 10-frame blackout. Tracking must finish with no NaN or infinity anywhere,
//! and every homography fallback must be counted in the summary.

mod common;

use std::path::{Path, PathBuf};

use homview::gpu::Compute;
use homview::run::track_sequence;
use homview::track::TrackOptions;

const W: u32 = 160;
const H: u32 = 120;

/// Writes a sequence of `frames` made by `pixel(frame, x, y)` with `dets` per frame.
fn write_sequence(
    dir: &Path,
    frames: u32,
    pixel: impl Fn(u32, u32, u32) -> [u8; 3],
    dets: impl Fn(u32) -> Vec<[f64; 4]>,
) -> PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir.join("img1")).unwrap();
    std::fs::create_dir_all(dir.join("det")).unwrap();
    std::fs::write(
        dir.join("seqinfo.ini"),
        format!("[Sequence]\nname=s\nimDir=img1\nframeRate=30\nseqLength={frames}\nimWidth={W}\nimHeight={H}\nimExt=.png\n"),
    )
    .unwrap();
    let mut det = String::new();
    for f in 1..=frames {
        image::RgbImage::from_fn(W, H, |x, y| image::Rgb(pixel(f, x, y)))
            .save(dir.join(format!("img1/{f:06}.png")))
            .unwrap();
        for b in dets(f) {
            det.push_str(&format!(
                "{f},-1,{},{},{},{},0.9,1,-1,-1\n",
                b[0], b[1], b[2], b[3]
            ));
        }
    }
    std::fs::write(dir.join("det/det.txt"), det).unwrap();
    dir.to_path_buf()
}

/// Tracks `dir` offline on the CPU twins; checks every number is finite and the summary counts
/// exactly the fallbacks FHE reports for the same frames (with the camera from the boxes off; on,
/// the default, each such frame is either still a fallback or from the boxes). Returns the
/// fallback count.
fn track_and_check(dir: &Path) -> usize {
    let compute = Compute::Cpu;
    let seq = homview::io::Sequence::open(dir).unwrap();
    let (_, with_boxes) =
        track_sequence(&compute, &seq, &TrackOptions::default(), &mut |_, _| {}).unwrap();
    let mut opts = TrackOptions::default();
    opts.tracker.box_motion = false;
    let (rows, summary) = track_sequence(&compute, &seq, &opts, &mut |_, _| {}).unwrap();
    for r in &rows {
        let b = r.bbox;
        assert!(
            [b.left, b.top, b.width, b.height, r.score as f64]
                .iter()
                .all(|v| v.is_finite()),
            "{}: non-finite row {r:?}",
            dir.display()
        );
    }
    let fhe = homview::fhe::run_sequence(&compute, &seq, &opts.fhe, &mut |_, _| {}).unwrap();
    assert!(fhe.to_prev.iter().all(|h| h.is_finite()));
    assert_eq!(summary.fallbacks, fhe.fallbacks(), "{}", dir.display());
    assert_eq!(with_boxes.homographies.len(), summary.homographies.len());
    assert!(with_boxes.homographies.iter().all(|h| h.is_finite()));
    assert!(with_boxes.fallbacks <= fhe.fallbacks(), "{}", dir.display());
    assert!(
        with_boxes.fallbacks + with_boxes.from_boxes >= fhe.fallbacks(),
        "{}: {} fallbacks and {} from boxes of {} the camera stage gave",
        dir.display(),
        with_boxes.fallbacks,
        with_boxes.from_boxes,
        fhe.fallbacks()
    );
    summary.fallbacks
}

fn root(name: &str) -> common::TestDir {
    common::tmpdir("degenerate", name)
}

fn walkers(f: u32) -> Vec<[f64; 4]> {
    vec![
        [10.0 + f as f64, 20.0, 12.0, 18.0],
        [100.0 - f as f64, 60.0, 14.0, 14.0],
    ]
}

#[test]
fn black_uniform_and_noise_frames() {
    let dirs = [root("black"), root("grey"), root("noise")];
    let black = write_sequence(&dirs[0], 24, |_, _, _| [0, 0, 0], walkers);
    assert!(
        track_and_check(&black) > 0,
        "black frames cannot be estimated"
    );
    let grey = write_sequence(&dirs[1], 24, |_, _, _| [128, 128, 128], walkers);
    assert!(track_and_check(&grey) > 0);
    let mut rng = common::TestRng::fresh();
    let noise: Vec<u8> = (0..24 * W * H)
        .map(|_| (rng.next_u32() & 0xff) as u8)
        .collect();
    let noisy = write_sequence(
        &dirs[2],
        24,
        |f, x, y| {
            let v = noise[((f - 1) * W * H + y * W + x) as usize];
            [v, v, v]
        },
        walkers,
    );
    assert!(
        track_and_check(&noisy) > 0,
        "independent noise frames do not match"
    );
}

#[test]
fn blurred_and_all_moving_frames() {
    let dirs = [root("blur"), root("covered")];
    // A smooth blob pattern with almost no corners, drifting.
    let blurred = write_sequence(
        &dirs[0],
        24,
        |f, x, y| {
            let v = 128.0 + 60.0 * ((x as f64 + f as f64) / 40.0).sin() * (y as f64 / 35.0).cos();
            [v as u8; 3]
        },
        walkers,
    );
    track_and_check(&blurred);
    // Detections cover the whole frame: every feature is masked out.
    let covered = write_sequence(
        &dirs[1],
        24,
        |f, x, y| [((x * 7 + y * 3 + f) % 256) as u8, (x ^ y) as u8, 90],
        |_| {
            vec![
                [0.0, 0.0, W as f64 / 2.0, H as f64],
                [W as f64 / 2.0, 0.0, W as f64 / 2.0, H as f64],
            ]
        },
    );
    track_and_check(&covered);
}

#[test]
fn a_ten_frame_blackout_in_a_real_sequence() {
    let dir = root("blackout");
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Pan, 4, 40, 320, 240);
    let s = homview::synth::generate(&cfg, &dir).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let clean = track_and_check(&s.dir);
    let black = image::RgbImage::new(320, 240);
    for f in 15..25 {
        black.save(&seq.frames[f]).unwrap();
    }
    let out = track_and_check(&s.dir);
    assert!(
        out > clean,
        "the blackout shows as fallbacks ({clean} -> {out})"
    );
}
