//! What feeds a live stream besides the video: detections streamed in by a detector (keyed by
//! frame number or presentation time, over TCP or on standard input, one connection for
//! several streams), every detection file format, and external embeddings — each equal to the
//! file path's results.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::live::*;

#[test]
fn detections_streamed_in_by_a_detector_equal_the_file() {
    streamed_in_by_a_detector(false);
}

#[test]
fn detections_keyed_by_presentation_time_equal_the_file() {
    streamed_in_by_a_detector(true);
}

/// A detector sending each frame's boxes over TCP (keyed by frame number, or `by_time` by
/// presentation time) feeds a live run whose results equal the file path's.
fn streamed_in_by_a_detector(by_time: bool) {
    let root = common::tmpdir("live", if by_time { "detpts" } else { "detstream" });
    let (mp4, det) = clip(&root, 41, 60);
    let expected = file_results(&root, &mp4, &det);
    let (port, det_port) = (free_port(), free_port());
    let out = root.join("out");
    let hv = listen_with_detector(&[port], det_port, &out);
    // The detector: connects, sends a line it got wrong, then each frame's boxes as it would
    // after detecting them, paced like the video.
    let lines = det_lines(&det, 60, by_time);
    let detector = std::thread::spawn(move || {
        use std::io::Write;
        let mut s = connect(det_port);
        writeln!(s, "{{\"frame\": \"one\"}}").unwrap();
        for l in lines {
            writeln!(s, "{l}").unwrap();
            std::thread::sleep(Duration::from_millis(30));
        }
    });
    let err = sent_and_equal(&mp4, port, detector, hv, &out, &expected);
    assert!(!err.contains("in time"), "{err}");
    assert!(
        err.contains("1 detection lines refused (1 malformed"),
        "{err}"
    );
}

#[test]
fn detections_piped_on_standard_input_equal_the_file() {
    let root = common::tmpdir("live", "detstdin");
    let (mp4, det) = clip(&root, 43, 40);
    let expected = file_results(&root, &mp4, &det);
    let port = free_port();
    let out = root.join("out");
    let mut hv = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(format!("tcp://127.0.0.1:{port}?listen"))
        .args(["--det", "-", "--det-wait", "5000", "--online", "--force"])
        .args(["--reconnect", "1", "--out-dir"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A detector writing to HomView's standard input (a pipe), a line per frame as it goes.
    let mut stdin = hv.stdin.take().unwrap();
    let lines = det_lines(&det, 40, false);
    let detector = std::thread::spawn(move || {
        use std::io::Write;
        for l in lines {
            writeln!(stdin, "{l}").unwrap();
            stdin.flush().unwrap();
            std::thread::sleep(Duration::from_millis(20));
        }
    });
    let err = sent_and_equal(&mp4, port, detector, hv, &out, &expected);
    assert!(
        !err.contains("in time") && !err.contains("lines refused"),
        "{err}"
    );
}

#[test]
fn a_live_run_reads_every_detection_format_and_takes_embeddings_as_the_file_path_does() {
    let root = common::tmpdir("live", "formats");
    let (mp4, det) = clip(&root, 49, 45);
    let yolo = root.join("yolo");
    yolo_labels(&det, &yolo, 45);
    let emb = root.join("emb.txt");
    embeddings_file(&det, &emb);
    let cases: [(&str, Vec<&str>); 2] = [
        ("yolo", vec!["--det-format", "yolo"]),
        ("embeddings", vec!["--embeddings", emb.to_str().unwrap()]),
    ];
    for (what, extra) in cases {
        let det_arg = if what == "yolo" { &yolo } else { &det };
        let expected = file_results_with(&root, &mp4, det_arg, &extra);
        let out = root.join(format!("out-{what}"));
        let port = free_port();
        let hv = listen(&[port], det_arg, &out, &extra);
        let mut sender = send(&mp4, port);
        assert!(sender.wait().unwrap().success());
        let (code, err) = wait_output(hv);
        assert_eq!(code, 0, "{what}: {err}");
        let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
        assert_eq!(got, expected, "{what}: {err}");
        assert!(got.lines().count() > 100, "{what}");
        if what == "embeddings" {
            // The vectors were used: without them the result differs.
            assert_ne!(
                got,
                file_results(&root, &mp4, &det),
                "embeddings changed nothing"
            );
        }
    }
}

#[test]
fn one_detector_connection_feeds_two_streams_by_their_numbers() {
    let root = common::tmpdir("live", "twodet");
    let (a, det_a) = clip(&root, 51, 45);
    let (b, det_b) = clip(&root, 52, 45);
    let (pa, pb, det_port) = (free_port(), free_port(), free_port());
    let out = root.join("out");
    let hv = listen_with_detector(&[pa, pb], det_port, &out);
    // One detector for both cameras: each line says whose frame it is, the two interleaved.
    let tag = |lines: Vec<String>, k: u32| -> Vec<String> {
        lines
            .into_iter()
            .map(|l| l.replacen('{', &format!("{{\"stream\": {k}, "), 1))
            .collect()
    };
    let (la, lb) = (
        tag(det_lines(&det_a, 45, false), 1),
        tag(det_lines(&det_b, 45, true), 2),
    );
    let detector = std::thread::spawn(move || {
        use std::io::Write;
        let mut s = connect(det_port);
        writeln!(s, "{{\"stream\": 3, \"frame\": 1, \"detections\": []}}").unwrap();
        for (x, y) in la.iter().zip(&lb) {
            writeln!(s, "{x}\n{y}").unwrap();
            std::thread::sleep(Duration::from_millis(30));
        }
    });
    let mut sa = send(&a, pa);
    let mut sb = send(&b, pb);
    assert!(sa.wait().unwrap().success() && sb.wait().unwrap().success());
    detector.join().unwrap();
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    for (k, (mp4, det)) in [(&a, &det_a), (&b, &det_b)].into_iter().enumerate() {
        let got = std::fs::read_to_string(out.join(format!("stream{}.txt", k + 1))).unwrap();
        assert_eq!(got, file_results(&root, mp4, det), "stream{}: {err}", k + 1);
    }
    // The line for a third stream is named, not silently kept.
    assert!(err.contains("\"stream\": 3, but 2 video streams"), "{err}");
}

/// `homview track` listening on each video port, its detections streamed in on `det_port`
/// (waiting up to 5 s a frame), results into `out`.
fn listen_with_detector(
    ports: &[u16],
    det_port: u16,
    out: &std::path::Path,
) -> std::process::Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
    c.args(["--backend", "cpu", "track"]);
    for p in ports {
        c.arg(format!("tcp://127.0.0.1:{p}?listen"));
    }
    c.arg("--det")
        .arg(format!("tcp://127.0.0.1:{det_port}?listen"))
        .args([
            "--det-wait",
            "5000",
            "--online",
            "--force",
            "--reconnect",
            "1",
        ])
        .arg("--out-dir")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A detector's connection to `port`, retried while the listener comes up.
fn connect(port: u16) -> std::net::TcpStream {
    let start = Instant::now();
    loop {
        match std::net::TcpStream::connect(("127.0.0.1", port)) {
            Ok(s) => return s,
            Err(e) if start.elapsed() > Duration::from_secs(10) => panic!("{e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}
