//! Live sources on the loopback interface: ffmpeg sends a `homview synth` clip at its frame
//! rate (`-re`) over TCP to 127.0.0.1, `homview track tcp://...?listen` tracks it as it
//! arrives. Rows appear before the sender finishes; the results equal tracking the clip file
//! with `--online`; a sender killed mid-stream and SIGINT to HomView both leave complete,
//! valid files; two streams at once give each stream's own results; classes, rendering, the
//! stream's frame rate and a sender of data that is not video. (Detections streamed in and
//! the other input forms: `tests/live_detections.rs`.)

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::live::*;

#[test]
fn a_stream_is_tracked_as_it_arrives_and_equals_the_file() {
    let root = common::tmpdir("live", "one");
    let (mp4, det) = clip(&root, 31, 150);
    let expected = file_results(&root, &mp4, &det);
    let out = root.join("out");
    let port = free_port();
    let hv = listen(&[port], &det, &out, &[]);
    let mut sender = send(&mp4, port);
    // Rows are in the file while the sender is still sending.
    let live = out.join("stream1.txt.live");
    let started = Instant::now();
    let mut early = false;
    while sender.try_wait().unwrap().is_none() {
        if std::fs::metadata(&live).is_ok_and(|m| m.len() > 0) {
            early = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        early,
        "no row before the sender finished ({:?})",
        started.elapsed()
    );
    assert!(sender.wait().unwrap().success());
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    assert!(!live.exists(), "the .live file was not renamed");
    let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    assert_eq!(got, expected, "{err}");
    assert!(
        err.contains("150 frames arrived, 150 tracked, 0 dropped"),
        "{err}"
    );
}

#[test]
fn a_killed_sender_and_sigint_both_leave_complete_files() {
    let root = common::tmpdir("live", "kill");
    let (mp4, det) = clip(&root, 32, 300);
    for how in ["sender", "sigint"] {
        let out = root.join(format!("out-{how}"));
        let port = free_port();
        let mut hv = listen(&[port], &det, &out, &["--out-format", "mot"]);
        let mut sender = send(&mp4, port);
        // Let about 2 s of the 10 s clip through.
        let live = out.join("stream1.txt.live");
        let t = Instant::now();
        while !std::fs::metadata(&live).is_ok_and(|m| m.len() > 0) && t.elapsed().as_secs() < 20 {
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_millis(1000));
        let expected_code = if how == "sender" {
            sender.kill().unwrap();
            0
        } else {
            // SAFETY: sending a signal to our own child process.
            unsafe { libc::kill(hv.id() as i32, libc::SIGINT) };
            130
        };
        let _ = sender.kill();
        let _ = sender.wait();
        let code = loop {
            if let Some(s) = hv.try_wait().unwrap() {
                break s.code().unwrap_or(-1);
            }
            assert!(t.elapsed().as_secs() < 60, "homview did not stop");
            std::thread::sleep(Duration::from_millis(50));
        };
        assert_eq!(code, expected_code, "{how}");
        assert!(!live.exists(), "{how}: the .live file was left");
        let text = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
        let frames = valid_rows(&text);
        assert!(
            !frames.is_empty() && frames.len() < 300,
            "{how}: {} frames",
            frames.len()
        );
        assert!(text.ends_with('\n'), "{how}: a cut last line");
    }
}

#[test]
fn two_streams_at_once_give_each_its_own_results() {
    let root = common::tmpdir("live", "two");
    let (a, det_a) = clip(&root, 33, 90);
    let (b, det_b) = clip(&root, 34, 90);
    let dets = root.join("dets");
    std::fs::create_dir_all(&dets).unwrap();
    std::fs::copy(&det_a, dets.join("stream1.txt")).unwrap();
    std::fs::copy(&det_b, dets.join("stream2.txt")).unwrap();
    let (pa, pb) = (free_port(), free_port());
    let out = root.join("out");
    let profile = root.join("profile.json");
    let hv = {
        let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
        c.args(["--backend", "cpu", "track"])
            .arg(format!("tcp://127.0.0.1:{pa}?listen"))
            .arg(format!("tcp://127.0.0.1:{pb}?listen"))
            .arg("--det")
            .arg(&dets)
            .args(["--online", "--force", "--reconnect", "1", "--out-dir"])
            .arg(&out)
            .arg("--profile")
            .arg(&profile)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c.spawn().unwrap()
    };
    let mut sa = send(&a, pa);
    let mut sb = send(&b, pb);
    assert!(sa.wait().unwrap().success() && sb.wait().unwrap().success());
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    for (k, (mp4, det)) in [(&a, &det_a), (&b, &det_b)].into_iter().enumerate() {
        let got = std::fs::read_to_string(out.join(format!("stream{}.txt", k + 1))).unwrap();
        assert_eq!(got, file_results(&root, mp4, det), "stream{}", k + 1);
    }
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&profile).unwrap()).unwrap();
    for s in ["stream1", "stream2"] {
        let l = &p["live"][s];
        assert_eq!(l["frames_tracked"], 90, "{p}");
        assert!(l["latency_ms"]["p99"].as_f64().unwrap() > 0.0, "{p}");
    }
}

#[test]
fn jsonl_rows_go_to_standard_output_frame_by_frame() {
    let root = common::tmpdir("live", "jsonl");
    let (mp4, det) = clip(&root, 35, 45);
    // Standard input is a live source too (MPEG-TS: an MP4 cannot be read from a pipe).
    let ts = root.join("clip.ts");
    common::ffmpeg(&[
        "-i",
        mp4.to_str().unwrap(),
        "-c",
        "copy",
        "-f",
        "mpegts",
        ts.to_str().unwrap(),
    ]);
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", "-", "--det"])
        .arg(&det)
        .args(["--online", "--out-dir", "-", "--out-format", "jsonl"])
        .stdin(std::fs::File::open(&ts).unwrap())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 45);
    for (k, v) in lines.iter().enumerate() {
        assert_eq!(v["frame"], k as u64 + 1);
        assert!(v["time"].as_f64().is_some());
    }
    let tracks: usize = lines
        .iter()
        .map(|v| v["tracks"].as_array().unwrap().len())
        .sum();
    assert!(tracks > 100, "{tracks} track rows");
    assert!(lines[44]["tracks"][0]["bbox"].as_array().unwrap().len() == 4);
}

#[test]
fn beyond_max_lag_the_oldest_frames_are_dropped_and_counted() {
    use homview::io::live::{LiveOptions, LiveSource};
    let root = common::tmpdir("live", "lag");
    let (mp4, _) = clip(&root, 36, 60);
    // A file is read as fast as ffmpeg decodes it; a consumer at 20 ms a frame falls behind.
    let source = LiveSource::open(
        mp4.to_str().unwrap(),
        LiveOptions {
            reconnect: Duration::ZERO,
            max_lag: Some(2),
        },
    )
    .unwrap();
    let mut numbers = Vec::new();
    while let Some(f) = source.next_frame() {
        numbers.push(f.unwrap().frame.number);
        assert!(source.waiting() <= 2);
        std::thread::sleep(Duration::from_millis(20));
    }
    let c = source.counters();
    let (arrived, dropped) = (
        c.arrived.load(std::sync::atomic::Ordering::Relaxed),
        c.dropped.load(std::sync::atomic::Ordering::Relaxed),
    );
    assert_eq!(arrived, 60);
    assert!(dropped > 0, "nothing dropped");
    assert_eq!(numbers.len() as u64 + dropped, arrived);
    // Numbers are arrival numbers: increasing, with the dropped ones missing, the last kept.
    assert!(numbers.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(*numbers.last().unwrap(), 60);
}

#[test]
fn a_udp_stream_ends_on_its_own_once_it_falls_silent() {
    let root = common::tmpdir("live", "udp");
    let (mp4, det) = clip(&root, 37, 90);
    let out = root.join("out");
    let port = free_port();
    let url = format!("udp://127.0.0.1:{port}");
    let hv = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", &url, "--det"])
        .arg(&det)
        .args(["--online", "--force", "--reconnect", "1", "--out-dir"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let sent = Command::new("ffmpeg")
        .args(["-v", "error", "-re", "-i"])
        .arg(&mp4)
        .args(["-c", "copy", "-f", "mpegts"])
        .arg(format!("{url}?pkt_size=1316"))
        .status()
        .unwrap();
    assert!(sent.success());
    // UDP has no end of stream: the run ends when the source stays silent for --reconnect.
    let t = Instant::now();
    let (code, err) = wait_output(hv);
    assert!(
        t.elapsed() < Duration::from_secs(20),
        "took {:?}",
        t.elapsed()
    );
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    let frames = valid_rows(&text);
    assert!(
        frames.len() >= 70,
        "{} frames with rows: {err}",
        frames.len()
    );
}

#[test]
fn a_live_run_filters_classes_as_the_file_path_does_and_refuses_what_it_cannot_do() {
    let root = common::tmpdir("live", "flags");
    let (mp4, det) = clip(&root, 37, 60);
    // The file path with --classes 4.
    let file_out = root.join("file");
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(&mp4)
        .arg("--det")
        .arg(&det)
        .args(["--online", "--force", "--classes", "4", "--out-dir"])
        .arg(&file_out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expected = std::fs::read_to_string(file_out.join("clip37.txt")).unwrap();
    // The filter bites: fewer rows than without it (and some).
    let all = file_results(&root, &mp4, &det);
    assert!(!expected.is_empty() && expected.lines().count() < all.lines().count());
    let out = root.join("out");
    let port = free_port();
    let hv = listen(&[port], &det, &out, &["--classes", "4"]);
    let mut sender = send(&mp4, port);
    assert!(sender.wait().unwrap().success());
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    assert_eq!(got, expected, "{err}");
    // Flags a live run cannot honour are errors that name them (before any connection).
    for extra in [vec!["--visdrone"], vec!["--shard", "1/2"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_homview"))
            .args([
                "--backend",
                "cpu",
                "track",
                "tcp://127.0.0.1:9?listen",
                "--det",
            ])
            .arg(&det)
            .arg("--out-dir")
            .arg(root.join("refused"))
            .args(&extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} was accepted");
        assert!(err.contains(extra[0]), "{extra:?}: {err}");
    }
}

#[test]
fn a_sender_of_data_that_is_not_video_is_named_at_once_and_the_next_sender_is_tracked() {
    let root = common::tmpdir("live", "garbage");
    let (mp4, det) = clip(&root, 37, 30);
    let expected = file_results(&root, &mp4, &det);
    let out = root.join("out");
    let port = free_port();
    // (A reconnect window that outlasts the bad sender: a listener waits for the next.)
    let hv = listen_reconnecting(&[port], &det, &out, "5", &[]);
    // A sender of bytes that are not video, which then hangs up.
    std::thread::sleep(Duration::from_millis(700));
    let started = Instant::now();
    let mut s = loop {
        match std::net::TcpStream::connect(("127.0.0.1", port)) {
            Ok(s) => break s,
            Err(_) if started.elapsed() < Duration::from_secs(10) => {
                std::thread::sleep(Duration::from_millis(50))
            }
            Err(e) => panic!("the listener never opened: {e}"),
        }
    };
    let garbage: Vec<u8> = (0..100_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::io::Write::write_all(&mut s, &garbage).unwrap();
    drop(s);
    // Then a real one: its frames are tracked as if it had come first.
    let mut sender = send(&mp4, port);
    assert!(sender.wait().unwrap().success());
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("no video in what was received"), "{err}");
    let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    assert_eq!(got, expected, "{err}");
}

#[test]
fn a_live_run_takes_settings_in_seconds_at_the_stream_frame_rate() {
    let root = common::tmpdir("live", "fps");
    let (mp4, det) = clip(&root, 45, 90);
    // 0.1 s is 3 frames of this 30 fps clip (the default keeps a lost track 30 frames).
    let set = ["--set", "lost_buffer_s=0.1"];
    let expected = file_results_with(&root, &mp4, &det, &set);
    assert_ne!(
        expected,
        file_results(&root, &mp4, &det),
        "the setting changes nothing on this clip: the test cannot tell"
    );
    let out = root.join("out");
    let port = free_port();
    let hv = listen(&[port], &det, &out, &set);
    let mut sender = send(&mp4, port);
    assert!(sender.wait().unwrap().success());
    let (code, err) = wait_output(hv);
    assert_eq!(code, 0, "{err}");
    let got = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
    assert_eq!(got, expected, "{err}");
}

#[test]
fn a_live_run_renders_its_video_as_it_goes_and_finishes_it_at_the_end() {
    let root = common::tmpdir("live", "render");
    let (mp4, det) = clip(&root, 47, 40);
    for latency in ["0", "3"] {
        let out = root.join(format!("out{latency}"));
        let video_dir = root.join(format!("video{latency}"));
        let port = free_port();
        let hv = listen(
            &[port],
            &det,
            &out,
            &[
                "--latency",
                latency,
                "--render",
                video_dir.to_str().unwrap(),
            ],
        );
        let mut sender = send(&mp4, port);
        assert!(sender.wait().unwrap().success());
        let (code, err) = wait_output(hv);
        assert_eq!(code, 0, "{err}");
        // One complete video, every frame in it, nothing partial left beside it.
        let names: Vec<String> = std::fs::read_dir(&video_dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec!["stream1.mp4".to_string()], "{err}");
        let o = Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args([
                "-show_entries",
                "stream=nb_read_frames,width,height",
                "-of",
                "csv=p=0",
            ])
            .arg(video_dir.join("stream1.mp4"))
            .output()
            .unwrap();
        let info = String::from_utf8_lossy(&o.stdout).trim().to_string();
        assert_eq!(info, "320,180,40", "latency {latency}");
        // And the stream was tracked (the drawing itself is the renderer tests' business).
        let rows = std::fs::read_to_string(out.join("stream1.txt")).unwrap();
        assert!(rows.lines().count() > 40, "latency {latency}");
    }
}
