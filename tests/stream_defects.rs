//! Issue 41, items 2-9: what a hostile-input probe found in detections streamed into a live
//! run (`--det -|FIFO|tcp://|udp://`). Each test runs the binary as a user would, with the
//! video sent over TCP by ffmpeg, and failed before its fix.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::live::*;

/// A clip of 40 frames and its detections as a detector's JSON lines, in a fresh folder
/// (removed when the returned guard drops), with the file path's results to compare with.
struct Clip {
    root: tempfile::TempDir,
    mp4: PathBuf,
    lines: Vec<String>,
    expected: String,
}

fn clip40(seed: u64) -> Clip {
    let root = tempfile::Builder::new()
        .prefix("homview-streamdefects-")
        .tempdir()
        .unwrap();
    let (mp4, det) = clip(root.path(), seed, 40);
    let expected = file_results(root.path(), &mp4, &det);
    let lines = det_lines(&det, 40, false);
    Clip {
        root,
        mp4,
        lines,
        expected,
    }
}

/// What a live run gave: exit status, stderr, the results and the profile.
struct Outcome {
    code: i32,
    err: String,
    rows: String,
    profile: serde_json::Value,
}

/// `homview track tcp://...?listen --det SPEC` with the clip sent to it by ffmpeg; `stdin`
/// (when given) is written to HomView's standard input and closed, `detector` runs beside it.
fn live(
    c: &Clip,
    spec: &str,
    extra: &[&str],
    stdin: Option<Vec<u8>>,
    detector: impl FnOnce() + Send + 'static,
) -> Outcome {
    let port = free_port();
    let out = c.root.path().join(format!("out-{port}"));
    let profile = out.join("profile.json");
    let mut hv = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(format!("tcp://127.0.0.1:{port}?listen"))
        .args(["--det", spec, "--online", "--force", "--reconnect", "1"])
        .arg("--out-dir")
        .arg(&out)
        .arg("--profile")
        .arg(&profile)
        .args(extra)
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    if let Some(bytes) = stdin {
        let mut s = hv.stdin.take().unwrap();
        std::thread::spawn(move || {
            let _ = s.write_all(&bytes);
        });
    }
    let detector = std::thread::spawn(detector);
    let mut sender = send(&c.mp4, port);
    assert!(sender.wait().unwrap().success());
    detector.join().unwrap();
    let (code, err) = wait_bounded(hv, Duration::from_secs(60));
    let rows = std::fs::read_to_string(out.join("stream1.txt")).unwrap_or_default();
    let profile = std::fs::read_to_string(&profile)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    Outcome {
        code,
        err,
        rows,
        profile,
    }
}

/// Waits for `c` at most `limit` (killed after it: a hang fails the test, not the suite).
fn wait_bounded(mut c: Child, limit: Duration) -> (i32, String) {
    let start = Instant::now();
    while c.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = c.kill();
            let (_, err) = wait_output(c);
            panic!("homview did not finish in {limit:?}: {err}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    wait_output(c)
}

/// The profile's figure `key` of stream1.
fn figure(o: &Outcome, key: &str) -> serde_json::Value {
    o.profile["live"]["stream1"][key].clone()
}

/// [`live`] with `lines` written to HomView's standard input, each frame waiting `wait` ms.
fn on_stdin(c: &Clip, lines: &[String], wait: &str) -> Outcome {
    live(c, "-", &["--det-wait", wait], Some(joined(lines)), || {})
}

/// The run ended well and tracked what the file path tracks.
fn assert_as_the_file(c: &Clip, o: &Outcome) {
    assert_eq!(o.code, 0, "{}", o.err);
    assert_eq!(o.rows, c.expected, "{}", o.err);
}

fn joined(lines: &[String]) -> Vec<u8> {
    lines
        .iter()
        .flat_map(|l| format!("{l}\n").into_bytes())
        .collect()
}

#[test]
fn item02_bytes_that_are_not_utf8_are_one_refused_line_each() {
    let c = clip40(51);
    // A line with a Latin-1 byte after frame 20's, and 100 KB of noise after frame 30's.
    let mut bytes = Vec::new();
    for (k, l) in c.lines.iter().enumerate() {
        bytes.extend_from_slice(format!("{l}\n").as_bytes());
        if k == 19 {
            bytes
                .extend_from_slice(b"{\"frame\": 20, \"note\": \"caf\xe9\", \"detections\": []}\n");
        }
        if k == 29 {
            let mut rng = 0x9e37_79b9_7f4a_7c15u64;
            for _ in 0..100_000 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                bytes.push(rng as u8);
            }
            bytes.push(b'\n');
        }
    }
    let o = live(&c, "-", &["--det-wait", "5000"], Some(bytes), || {});
    assert_as_the_file(&c, &o);
    assert!(o.err.contains("not UTF-8 text"), "{}", o.err);
    assert!(
        figure(&o, "det_bad_lines").as_u64().unwrap() >= 2,
        "{}",
        o.err
    );
}

#[test]
fn item02_a_stray_datagram_does_not_end_a_udp_stream() {
    let c = clip40(52);
    let port = free_port();
    let lines = c.lines.clone();
    let o = live(
        &c,
        &format!("udp://127.0.0.1:{port}"),
        &["--det-wait", "5000"],
        None,
        move || {
            let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
            let to = ("127.0.0.1", port);
            // HomView binds the port before it opens the video.
            std::thread::sleep(Duration::from_millis(300));
            s.send_to(b"\xff\xfe\x00garbage", to).unwrap();
            for l in lines {
                s.send_to(l.as_bytes(), to).unwrap();
                std::thread::sleep(Duration::from_millis(5));
            }
        },
    );
    assert_as_the_file(&c, &o);
    assert_eq!(figure(&o, "det_bad_lines"), 1, "{}", o.err);
}

#[test]
fn item03_a_stream_that_ends_early_is_said_once_with_its_frame() {
    let c = clip40(53);
    let o = on_stdin(&c, &c.lines[..10], "5000");
    assert_eq!(o.code, 0, "{}", o.err);
    assert_eq!(
        o.err
            .matches("the detection stream ended (end of input)")
            .count(),
        1,
        "{}",
        o.err
    );
    assert!(o.err.contains("before frame 11"), "{}", o.err);
    assert_eq!(figure(&o, "det_ended_at"), 11, "{}", o.err);
    // The frames before the end have their detections.
    assert!(valid_rows(&o.rows).contains(&10), "{}", o.err);
}

#[test]
fn item03_a_detector_that_reconnects_to_a_listening_socket_is_accepted_again() {
    let c = clip40(54);
    let port = free_port();
    let lines = c.lines.clone();
    let o = live(
        &c,
        &format!("tcp://127.0.0.1:{port}?listen"),
        &["--det-wait", "5000"],
        None,
        move || {
            let connect = || {
                let start = Instant::now();
                loop {
                    match std::net::TcpStream::connect(("127.0.0.1", port)) {
                        Ok(s) => return s,
                        Err(e) if start.elapsed() > Duration::from_secs(10) => panic!("{e}"),
                        Err(_) => std::thread::sleep(Duration::from_millis(50)),
                    }
                }
            };
            let mut s = connect();
            for l in &lines[..15] {
                writeln!(s, "{l}").unwrap();
            }
            drop(s);
            std::thread::sleep(Duration::from_millis(200));
            let mut s = connect();
            for l in &lines[15..] {
                writeln!(s, "{l}").unwrap();
            }
        },
    );
    assert_eq!(o.code, 0, "{}", o.err);
    assert!(o.err.contains("disconnected"), "{}", o.err);
    assert_eq!(o.rows, c.expected, "{}", o.err);
}

#[test]
fn item04_a_line_far_ahead_of_the_video_is_refused_and_counted() {
    let c = clip40(55);
    let mut lines = c.lines.clone();
    lines.insert(
        3,
        "{\"frame\": 1000000, \"detections\": [[1, 1, 9, 9, 0.9, 1]]}".into(),
    );
    let o = on_stdin(&c, &lines, "3000");
    assert_as_the_file(&c, &o);
    assert!(o.err.contains("frames ahead of frame"), "{}", o.err);
    assert_eq!(figure(&o, "det_ahead_lines"), 1, "{}", o.err);
}

#[test]
fn item05_a_second_line_for_a_frame_is_refused_and_counted() {
    let c = clip40(56);
    let mut lines = c.lines.clone();
    lines.insert(5, lines[4].clone());
    let o = on_stdin(&c, &lines, "5000");
    assert_as_the_file(&c, &o);
    assert!(o.err.contains("a second line for frame 5"), "{}", o.err);
    assert_eq!(figure(&o, "det_repeated_lines"), 1, "{}", o.err);
}

#[test]
fn item06_a_fifo_without_a_writer_does_not_keep_the_video_out() {
    let c = clip40(57);
    let fifo = c.root.path().join("dets.fifo");
    let st = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(st.success());
    let o = live(
        &c,
        fifo.to_str().unwrap(),
        &["--det-wait", "100"],
        None,
        || {},
    );
    assert_eq!(o.code, 0, "{}", o.err);
    assert!(o.err.contains("no detector has connected yet"), "{}", o.err);
    assert!(o.err.contains("40 frames arrived, 40 tracked"), "{}", o.err);
    assert_eq!(figure(&o, "det_late"), 40, "{}", o.err);
}

#[test]
fn item07_signals_end_the_wait_for_detections_at_once() {
    let c = clip40(58);
    let (port, det_port) = (free_port(), free_port());
    let out = c.root.path().join("out");
    let hv = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(format!("tcp://127.0.0.1:{port}?listen"))
        .arg("--det")
        .arg(format!("tcp://127.0.0.1:{det_port}?listen"))
        .args(["--det-wait", "600000", "--online", "--force", "--out-dir"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut sender = send(&c.mp4, port);
    // The first frame is waiting for its line (nobody connects to the detection socket).
    std::thread::sleep(Duration::from_millis(1500));
    let signalled = Instant::now();
    unsafe { libc::kill(hv.id() as i32, libc::SIGTERM) };
    let (code, err) = wait_bounded(hv, Duration::from_secs(20));
    let took = signalled.elapsed();
    let _ = sender.kill();
    let _ = sender.wait();
    assert_eq!(code, 128 + libc::SIGTERM, "{err}");
    assert!(
        took < Duration::from_secs(5),
        "SIGTERM took {took:?}: {err}"
    );
    assert!(out.join("stream1.txt").exists(), "{err}");
    assert!(!out.join("stream1.txt.live").exists(), "{err}");
    // A wait no clock can hold is refused before anything runs.
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", "tcp://127.0.0.1:9?listen"])
        .args(["--det", "-", "--det-wait", "18446744073709551615"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--det-wait") && err.contains("600000"),
        "{err}"
    );
}

#[test]
fn item08_a_streamed_line_follows_the_file_rule() {
    let c = clip40(59);
    let mut lines = c.lines.clone();
    // A box beyond 1e6 px (a file refuses it) and a score outside [0, 1] (a file clamps it
    // and says so), for frame 41, after the clip's last frame.
    lines.push("{\"frame\": 39, \"detections\": [[5e6, 1, 5000010, 20, 0.5, 1]]}".into());
    lines.push("{\"frame\": 41, \"detections\": [[10, 10, 20, 20, 1.7, 1]]}".into());
    let o = on_stdin(&c, &lines, "5000");
    assert_eq!(o.code, 0, "{}", o.err);
    assert!(o.err.contains("within 1e6 px"), "{}", o.err);
    assert!(
        o.err.contains("score 1.7 outside [0, 1], clamped"),
        "{}",
        o.err
    );
    assert_eq!(figure(&o, "det_clamped_scores"), 1, "{}", o.err);
}

#[test]
fn item09_a_live_source_whose_frame_size_changes_is_refused_with_the_frame() {
    let root = tempfile::Builder::new()
        .prefix("homview-streamdefects-")
        .tempdir()
        .unwrap();
    let part = |name: &str, size: &str| -> PathBuf {
        let p = root.path().join(name);
        common::ffmpeg(&[
            "-f",
            "lavfi",
            "-i",
            &format!("testsrc=size={size}:rate=30"),
            "-t",
            "1",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-f",
            "mpegts",
            p.to_str().unwrap(),
        ]);
        p
    };
    let (a, b) = (part("a.ts", "320x180"), part("b.ts", "160x90"));
    let mut ts = std::fs::read(&a).unwrap();
    ts.extend(std::fs::read(&b).unwrap());
    let det = common::write(&root.path().join("det.txt"), "");
    let out = root.path().join("out");
    let mut hv = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", "-", "--det"])
        .arg(&det)
        .arg("--out-dir")
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = hv.stdin.take().unwrap();
    std::thread::spawn(move || {
        let _ = stdin.write_all(&ts);
    });
    let (code, err) = wait_bounded(hv, Duration::from_secs(30));
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("the frame size changed from 320x180 to 160x90 at frame 31"),
        "{err}"
    );
    assert!(!Path::new(&out.join("stream1.txt")).exists(), "{err}");
}
