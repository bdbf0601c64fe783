//! The H.264 path against decoding alone (issue 45): a synthetic 720p jerky flight (150 frames,
//! about 100 objects a frame) encoded with libx264, then, alternately, three times each:
//! `homview --backend cpu track clip.mp4 --det det.txt` (offline and `--online`: probe,
//! decode through ffmpeg, camera stage, association, output) and `ffmpeg -threads 1` decoding
//! the same file to RGBA into nothing (the yardstick). Prints the medians and their ratio.
//! Needs `ffmpeg` with libx264 on the PATH. `cargo bench --bench video` (about a minute here).

use std::path::Path;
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
    let cfg = SynthConfig::new(Preset::Jerky, 901, 150, 1280, 720);
    let s = synth::generate(&cfg, root.path()).expect("synth");
    let clip = root.path().join("flight.mp4");
    let encoded = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-framerate", "30", "-i"])
        .arg(s.dir.join("img1/%06d.jpg"))
        .args(["-c:v", "libx264", "-preset", "veryfast", "-crf", "20"])
        .args(["-pix_fmt", "yuv420p"])
        .arg(&clip)
        .status()
        .expect("ffmpeg (with libx264) on the PATH");
    assert!(encoded.success(), "encoding the clip");
    let det = s.dir.join("det/det.txt");
    let out = root.path().join("out");
    let homview = env!("CARGO_BIN_EXE_homview");
    let track = |online: bool| {
        let mut c = Command::new(homview);
        c.args(["--backend", "cpu", "track"])
            .arg(&clip)
            .arg("--det")
            .arg(&det)
            .arg("--out-dir")
            .arg(&out)
            .arg("--force");
        if online {
            c.arg("--online");
        }
        c
    };
    let decode = || {
        let mut c = Command::new("ffmpeg");
        c.args(["-v", "error", "-nostdin", "-threads", "1", "-i"])
            .arg(Path::new(&clip))
            .args(["-f", "rawvideo", "-pix_fmt", "rgba", "-y", "/dev/null"]);
        c
    };
    println!(
        "{}: 150 frames 1280x720 as H.264 ({} KB), {:.0} detections a frame",
        clip.display(),
        std::fs::metadata(&clip)
            .map(|m| m.len() / 1024)
            .unwrap_or(0),
        s.det_rows as f64 / s.frames as f64
    );
    // Warm the file cache and the pipeline cache once, untimed.
    wall(&mut track(false));
    wall(&mut decode());
    let (mut off, mut on, mut dec) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        off.push(wall(&mut track(false)));
        dec.push(wall(&mut decode()));
        on.push(wall(&mut track(true)));
        dec.push(wall(&mut decode()));
    }
    let (off, on, dec) = (median(off), median(on), median(dec));
    println!("path                                  | wall s | against decoding alone");
    println!("ffmpeg -threads 1 to RGBA (yardstick) | {dec:>6.2} | 1.00");
    println!(
        "homview track clip.mp4 --det          | {off:>6.2} | {:.2}",
        off / dec
    );
    println!(
        "homview track clip.mp4 --det --online | {on:>6.2} | {:.2}",
        on / dec
    );
}
