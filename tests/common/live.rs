//! Helpers of the live-source tests (`tests/live.rs`, `tests/live_detections.rs`): a clip to
//! send, the file path's results to compare with, a listening HomView, an ffmpeg sender, and
//! detections in the forms a detector sends them.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A clip of `frames` frames at 30 fps (H.264 in MP4) with its detections.
pub fn clip(root: &Path, seed: u64, frames: usize) -> (PathBuf, PathBuf) {
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Pan, seed, frames, 320, 180);
    let s = homview::synth::generate(&cfg, root).unwrap();
    let mp4 = root.join(format!("clip{seed}.mp4"));
    let pattern = s.dir.join("img1/%06d.jpg");
    super::ffmpeg(&[
        "-framerate",
        "30",
        "-i",
        pattern.to_str().unwrap(),
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-g",
        "10",
        "-pix_fmt",
        "yuv420p",
        mp4.to_str().unwrap(),
    ]);
    (mp4, s.dir.join("det/det.txt"))
}

/// The results of tracking the file itself with --online.
pub fn file_results(root: &Path, mp4: &Path, det: &Path) -> String {
    file_results_with(root, mp4, det, &[])
}

/// The same with `extra` arguments.
pub fn file_results_with(root: &Path, mp4: &Path, det: &Path, extra: &[&str]) -> String {
    let out = root.join(format!(
        "file-{}",
        mp4.file_stem().unwrap().to_string_lossy()
    ));
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(mp4)
        .arg("--det")
        .arg(det)
        .args(["--online", "--force", "--out-dir"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = mp4.file_stem().unwrap().to_string_lossy().to_string();
    std::fs::read_to_string(out.join(format!("{name}.txt"))).unwrap()
}

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// `homview track` listening on each port, results into `out`.
pub fn listen(ports: &[u16], det: &Path, out: &Path, extra: &[&str]) -> Child {
    listen_reconnecting(ports, det, out, "1", extra)
}

/// [`listen`] keeping a dropped source open for `reconnect` seconds.
pub fn listen_reconnecting(
    ports: &[u16],
    det: &Path,
    out: &Path,
    reconnect: &str,
    extra: &[&str],
) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
    c.args(["--backend", "cpu", "track"]);
    for p in ports {
        c.arg(format!("tcp://127.0.0.1:{p}?listen"));
    }
    c.arg("--det")
        .arg(det)
        .args(["--online", "--force", "--reconnect", reconnect, "--out-dir"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// ffmpeg sending `mp4` at its frame rate to the port (retrying until the listener is up).
pub fn send(mp4: &Path, port: u16) -> Child {
    std::thread::sleep(Duration::from_millis(700));
    Command::new("ffmpeg")
        .args(["-v", "error", "-re", "-i"])
        .arg(mp4)
        .args(["-c", "copy", "-f", "mpegts"])
        .arg(format!("tcp://127.0.0.1:{port}"))
        .stdin(Stdio::null())
        .spawn()
        .unwrap()
}

pub fn wait_output(c: Child) -> (i32, String) {
    let o = c.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    (o.status.code().unwrap_or(-1), err)
}

/// Every line a valid MOT result row; returns the frames seen.
pub fn valid_rows(text: &str) -> Vec<u32> {
    let mut frames: Vec<u32> = text
        .lines()
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            assert_eq!(v.len(), 10, "bad row {l:?}");
            for x in &v[2..7] {
                assert!(x.parse::<f64>().unwrap().is_finite(), "bad row {l:?}");
            }
            v[0].parse().unwrap()
        })
        .collect();
    frames.dedup();
    frames
}

/// Each frame's detections of a MOTChallenge det.txt as the JSON line a detector would send,
/// keyed by frame number, or with `by_time` by presentation time (a 30 fps clip).
pub fn det_lines(det: &Path, frames: u32, by_time: bool) -> Vec<String> {
    let text = std::fs::read_to_string(det).unwrap();
    let mut by_frame: Vec<Vec<String>> = vec![Vec::new(); frames as usize + 1];
    for l in text.lines() {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (x, y, w, h) = (v[2], v[3], v[4], v[5]);
        by_frame[v[0] as usize].push(format!(
            "[{x}, {y}, {}, {}, {}, {}]",
            x + w,
            y + h,
            v[6],
            v[7] as i64
        ));
    }
    (1..=frames as usize)
        .map(|f| {
            let key = if by_time {
                format!("\"pts\": {}", (f - 1) as f64 / 30.0)
            } else {
                format!("\"frame\": {f}")
            };
            format!("{{{key}, \"detections\": [{}]}}", by_frame[f].join(", "))
        })
        .collect()
}

/// Sends `mp4` to the port while `detector` sends its detections, waits for both and for
/// HomView (`hv`), and checks its results in `out` equal `expected`; returns its stderr.
pub fn sent_and_equal(
    mp4: &Path,
    port: u16,
    detector: std::thread::JoinHandle<()>,
    hv: Child,
    out: &Path,
    expected: &str,
) -> String {
    let mut sender = send(mp4, port);
    assert!(sender.wait().unwrap().success());
    detector.join().unwrap();
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    assert_eq!(got, expected, "{err}");
    err
}

/// The detections of a MOTChallenge det.txt as a folder of YOLO labels for a 320x180 clip
/// (`000001.txt`: `class cx cy w h conf`, normalised to the image).
pub fn yolo_labels(det: &Path, dir: &Path, frames: u32) {
    std::fs::create_dir_all(dir).unwrap();
    let mut by_frame: Vec<String> = vec![String::new(); frames as usize + 1];
    for l in std::fs::read_to_string(det).unwrap().lines() {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (x, y, w, h) = (v[2].max(0.0), v[3].max(0.0), v[4], v[5]);
        let (w, h) = ((x + w).min(320.0) - x, (y + h).min(180.0) - y);
        by_frame[v[0] as usize] += &format!(
            "{} {} {} {} {} {}\n",
            v[7] as i64,
            (x + w / 2.0) / 320.0,
            (y + h / 2.0) / 180.0,
            w / 320.0,
            h / 180.0,
            v[6]
        );
    }
    for f in 1..=frames as usize {
        std::fs::write(dir.join(format!("{f:06}.txt")), &by_frame[f]).unwrap();
    }
}

/// Embeddings for every detection of det.txt: `frame,left,top,width,height,v1..v8`, vectors
/// made from the box (any vectors do: both paths read the same file).
pub fn embeddings_file(det: &Path, out: &Path) {
    let mut text = String::new();
    for l in std::fs::read_to_string(det).unwrap().lines() {
        let v: Vec<&str> = l.split(',').collect();
        let (x, y): (f64, f64) = (v[2].parse().unwrap(), v[3].parse().unwrap());
        let vec: Vec<String> = (0..8)
            .map(|k| format!("{:.4}", ((x * 0.05 + y * 0.03) * (k + 1) as f64).sin()))
            .collect();
        text += &format!(
            "{},{},{},{},{},{}\n",
            v[0],
            v[2],
            v[3],
            v[4],
            v[5],
            vec.join(",")
        );
    }
    std::fs::write(out, text).unwrap();
}
