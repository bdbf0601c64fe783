//! Detections without frames (issue 46): the same detections of a synthetic 720p pan (UAVDT's
//! case: a log of boxes re-tracked offline) tracked, alternately, three times each:
//! `homview track --det det.txt --size 1280x720` (frameless: the camera from the boxes, no
//! decoding), the same detections on blank grey JPEG frames (what a user without pixels had to
//! do before: the camera stage runs on them and fails), and `--no-hmf` (plain IoU, no camera
//! at all: the association alone). Prints the medians and the ratios to the blank-frame run.
//! `cargo bench --bench frameless` (about half a minute here).

use std::process::{Command, Stdio};
use std::time::Instant;

use homview::synth::{self, Preset, SynthConfig};

/// Wall seconds of one run of `cmd`, which must succeed.
fn wall(cmd: &mut Command) -> f64 {
    let t0 = Instant::now();
    let out = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .expect("start");
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    t0.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let root = tempfile::tempdir().expect("temp dir");
    let cfg = SynthConfig::new(Preset::Pan, 4610, 300, 1280, 720);
    let s = synth::generate(&cfg, root.path()).expect("synth");
    // The blank copy: every frame one grey image.
    let grey = image::RgbImage::from_pixel(1280, 720, image::Rgb([128, 128, 128]));
    for e in std::fs::read_dir(s.dir.join("img1")).expect("img1") {
        grey.save(e.expect("entry").path()).expect("grey frame");
    }
    let det = s.dir.join("det/det.txt");
    let out = root.path().join("out");
    let homview = env!("CARGO_BIN_EXE_homview");
    let track = |args: &[&str]| {
        let mut c = Command::new(homview);
        c.args(["--backend", "cpu", "track"])
            .args(args)
            .arg("--out-dir")
            .arg(&out)
            .arg("--force");
        c
    };
    let det = det.to_str().expect("utf-8 path");
    let seq = s.dir.to_str().expect("utf-8 path");
    let frameless = || track(&["--det", det, "--size", "1280x720"]);
    let blank = || track(&[seq]);
    let nohmf = || track(&["--det", det, "--size", "1280x720", "--no-hmf"]);
    println!(
        "{}: 300 frames 1280x720, {:.0} detections a frame",
        s.dir.display(),
        s.det_rows as f64 / s.frames as f64
    );
    // Warm the file cache once, untimed.
    wall(&mut blank());
    let (mut f, mut b, mut n) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        f.push(wall(&mut frameless()));
        b.push(wall(&mut blank()));
        n.push(wall(&mut nohmf()));
    }
    let (f, b, n) = (median(f), median(b), median(n));
    println!("path                                         | wall s | of the blank frames");
    println!("the detections on blank frames (yardstick)   | {b:>6.2} | 1.00");
    println!(
        "--det det.txt --size 1280x720 (frameless)    | {f:>6.2} | {:.3}",
        f / b
    );
    println!(
        "--det det.txt --size 1280x720 --no-hmf       | {n:>6.2} | {:.3}",
        n / b
    );
}
