//! Detections from any detector and dataset layouts (issue 12): the same detections written as
//! MOTChallenge, VisDrone, YOLO and COCO JSON give byte-identical tracking output; a dataset root
//! tracks every sequence inside; batches carry on, resume and split into shards.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmpdir(name: &str) -> common::TestDir {
    common::tmpdir("formats", name)
}

fn homview(args: &[&str], envs: &[(&str, &str)]) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
    c.args(["--backend", "cpu"]).args(args);
    for (k, v) in envs {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    let code = o.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(code != 101 && !err.contains("panicked"), "{args:?}: {err}");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        err,
    )
}

fn synth(root: &Path, preset: &str, seed: u64, frames: usize) -> PathBuf {
    let preset = match preset {
        "pan" => homview::synth::Preset::Pan,
        "turn" => homview::synth::Preset::Turn,
        _ => homview::synth::Preset::Jerky,
    };
    let cfg = homview::synth::SynthConfig::new(preset, seed, frames, 320, 240);
    homview::synth::generate(&cfg, root).unwrap().dir
}

fn track(seq: &Path, out: &Path, extra: &[&str]) -> String {
    let mut a = vec![
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--force",
    ];
    a.extend_from_slice(extra);
    let (ok, _, err) = homview(&a, &[]);
    assert!(ok, "{a:?}: {err}");
    err
}

#[test]
fn the_same_detections_in_every_format_track_identically() {
    let d = tmpdir("same");
    let seq = synth(&d.join("data"), "jerky", 2, 30);
    let name = seq.file_name().unwrap().to_str().unwrap().to_string();
    let (w, h) = (320.0, 240.0);
    let dets = homview::io::read_detections(&seq.join("det/det.txt"), None)
        .unwrap()
        .rows;
    assert!(dets.len() > 100);
    // VisDrone columns (truncation, occlusion 0).
    let mut vd = String::new();
    // YOLO: one file per frame, normalised centre and size; COCO: a JSON list.
    let yolo = d.join("yolo");
    std::fs::create_dir_all(&yolo).unwrap();
    let mut per_frame: std::collections::BTreeMap<u32, String> = Default::default();
    let mut coco = Vec::new();
    for x in &dets {
        let b = x.bbox;
        vd.push_str(&format!(
            "{},-1,{},{},{},{},{},{},0,0\n",
            x.frame, b.left, b.top, b.width, b.height, x.score, x.class
        ));
        per_frame.entry(x.frame).or_default().push_str(&format!(
            "{} {:.15} {:.15} {:.15} {:.15} {}\n",
            x.class,
            (b.left + b.width / 2.0) / w,
            (b.top + b.height / 2.0) / h,
            b.width / w,
            b.height / h,
            x.score
        ));
        coco.push(serde_json::json!({
            "image_id": x.frame, "bbox": [b.left, b.top, b.width, b.height],
            "score": x.score, "category_id": x.class
        }));
    }
    std::fs::write(d.join("vd.txt"), vd).unwrap();
    for (f, text) in &per_frame {
        // ultralytics names video frames <stem>_<frame>.txt
        std::fs::write(yolo.join(format!("clip2_{f}.txt")), text).unwrap();
    }
    std::fs::write(d.join("coco.json"), serde_json::to_string(&coco).unwrap()).unwrap();

    let reference = d.join("out-mot");
    track(&seq, &reference, &[]);
    let expected = std::fs::read(reference.join(format!("{name}.txt"))).unwrap();
    assert!(expected.len() > 1000);
    for (det, fmt) in [
        (d.join("vd.txt"), "visdrone"),
        (yolo.clone(), "yolo"),
        (d.join("coco.json"), "coco"),
        (seq.join("det/det.txt"), "mot"),
    ] {
        for given in [fmt, "auto"] {
            let out = d.join(format!("out-{fmt}-{given}"));
            let err = track(
                &seq,
                &out,
                &["--det", det.to_str().unwrap(), "--det-format", given],
            );
            if given == "auto" {
                assert!(err.contains(&format!("read as {fmt}")), "{fmt}: {err}");
            }
            let got = std::fs::read(out.join(format!("{name}.txt"))).unwrap();
            assert!(got == expected, "{fmt} ({given}) differs from det.txt");
        }
    }
    // --classes keeps only the listed classes.
    let out = d.join("out-classes");
    track(&seq, &out, &["--classes", "4"]);
    let text = std::fs::read_to_string(out.join(format!("{name}.txt"))).unwrap();
    let only_cars = homview::io::read_detections(&seq.join("det/det.txt"), None)
        .unwrap()
        .rows
        .iter()
        .all(|x| x.class == 4);
    assert!(!only_cars && !text.is_empty() && text.len() < expected.len());
}

#[test]
fn dataset_roots_batches_and_shards() {
    let d = tmpdir("roots");
    // A VisDrone-MOT-style split: sequences/<seq>/0000001.jpg, detections in a folder.
    let data = d.join("data");
    let a = synth(&data, "pan", 3, 12);
    let b = synth(&data, "turn", 4, 12);
    let root = d.join("visdrone");
    let dets = d.join("dets");
    std::fs::create_dir_all(root.join("sequences")).unwrap();
    std::fs::create_dir_all(&dets).unwrap();
    for s in [&a, &b] {
        let name = s.file_name().unwrap().to_str().unwrap();
        let dst = root.join("sequences").join(name);
        std::fs::create_dir_all(&dst).unwrap();
        for e in std::fs::read_dir(s.join("img1")).unwrap().flatten() {
            let n = e.file_name().to_string_lossy().replace("00", "0"); // 000001.jpg -> 0001.jpg style names
            std::fs::copy(e.path(), dst.join(n)).unwrap();
        }
        std::fs::copy(s.join("det/det.txt"), dets.join(format!("{name}.txt"))).unwrap();
    }
    let out = d.join("out");
    let (ok, stdout, err) = homview(
        &[
            "track",
            root.to_str().unwrap(),
            "--det",
            dets.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(ok, "{err}");
    assert!(err.contains("VisDrone-MOT split with 2 sequences"), "{err}");
    assert!(
        stdout.contains("[1/2]") && stdout.contains("[2/2]"),
        "{stdout}"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
    // Two sequences at once give the same files as one at a time.
    for jobs in ["1", "2"] {
        let o = d.join(format!("jobs{jobs}"));
        let (ok, _, err) = homview(
            &[
                "track",
                root.to_str().unwrap(),
                "--det",
                dets.to_str().unwrap(),
                "--out-dir",
                o.to_str().unwrap(),
                "--jobs",
                jobs,
            ],
            &[],
        );
        assert!(ok, "{err}");
    }
    for e in std::fs::read_dir(d.join("jobs1")).unwrap().flatten() {
        let other = d.join("jobs2").join(e.file_name());
        assert_eq!(
            std::fs::read(e.path()).unwrap(),
            std::fs::read(&other).unwrap()
        );
    }
    // Resume: nothing left to do.
    let (ok, _, err) = homview(
        &[
            "track",
            root.to_str().unwrap(),
            "--det",
            dets.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--skip-existing",
        ],
        &[],
    );
    assert!(
        ok && err.contains("2 sequences already have results"),
        "{err}"
    );
    // Shards: each of two machines takes one; SLURM's variables choose the same split.
    for (i, env) in [(0, "1"), (1, "2")] {
        let so = d.join(format!("shard{i}"));
        let shard = format!("{i}/2");
        let (ok, stdout, err) = homview(
            &[
                "track",
                root.to_str().unwrap(),
                "--det",
                dets.to_str().unwrap(),
                "--out-dir",
                so.to_str().unwrap(),
                "--shard",
                &shard,
            ],
            &[],
        );
        assert!(ok && stdout.contains("[1/1]"), "{err}");
        let se = d.join(format!("slurm{i}"));
        let (ok, _, err) = homview(
            &[
                "track",
                root.to_str().unwrap(),
                "--det",
                dets.to_str().unwrap(),
                "--out-dir",
                se.to_str().unwrap(),
            ],
            &[
                ("SLURM_ARRAY_TASK_ID", env),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
            ],
        );
        assert!(ok, "{err}");
        let names = |p: &Path| {
            let mut v: Vec<_> = std::fs::read_dir(p)
                .unwrap()
                .flatten()
                .map(|e| e.file_name())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&so), names(&se));
        assert_eq!(names(&so).len(), 1);
    }
    // One bad sequence does not stop the batch: it is reported and the exit status is 1.
    let broken = root.join("sequences").join("zz-broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("0000001.jpg"), b"not a jpeg").unwrap();
    let out2 = d.join("out2");
    let (ok, _, err) = homview(
        &[
            "track",
            root.to_str().unwrap(),
            "--det",
            dets.to_str().unwrap(),
            "--out-dir",
            out2.to_str().unwrap(),
        ],
        &[],
    );
    assert!(!ok, "a failed sequence makes the batch fail");
    assert!(
        err.contains("1 of 3 sequences failed") && err.contains("zz-broken"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(&out2).unwrap().count(),
        2,
        "the others were tracked"
    );
}

/// A video opened as a sequence starts decoding while ffprobe reads it (issue 45); the frames
/// its prefetcher gives are those of a decoder started afterwards, byte for byte.
#[test]
fn a_video_decoded_with_a_head_start_gives_the_frames_of_a_plain_decode() {
    let d = tmpdir("headstart");
    let seq = synth(&d.join("data"), "jerky", 7, 24);
    let video = d.join("jerky.mp4");
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-framerate", "30", "-i"])
        .arg(seq.join("img1/%06d.jpg"))
        .args(["-c:v", "libx264", "-crf", "20", "-pix_fmt", "yuv420p"])
        .arg(&video)
        .status()
        .expect("ffmpeg is installed (scripts/test.sh installs it)");
    assert!(st.success());
    // One head start runs at a time in a process: another test's open video may hold it.
    let mut s = homview::io::Sequence::open(&video).unwrap();
    for _ in 0..600 {
        if s.head_start.is_some() {
            break;
        }
        drop(s);
        std::thread::sleep(std::time::Duration::from_millis(100));
        s = homview::io::Sequence::open(&video).unwrap();
    }
    assert!(s.head_start.is_some(), "no head start within a minute");
    let early: Vec<_> = s.prefetch(4).map(|f| f.unwrap()).collect();
    let (path, info) = s.video.clone().unwrap();
    let mut plain = Vec::new();
    homview::io::video::decode(&path, &info, |f| {
        plain.push(f.unwrap());
        true
    });
    assert_eq!(early.len(), 24);
    assert_eq!(plain.len(), 24);
    for (a, b) in early.iter().zip(&plain) {
        assert_eq!(a.number, b.number);
        assert!(a.rgba[..] == b.rgba[..], "frame {} differs", a.number);
        assert!(
            a.rgba.iter().any(|&v| v != 0),
            "frame {} is blank",
            a.number
        );
    }
    // A second prefetch of the same sequence decodes again, from the first frame.
    let again: Vec<_> = s.prefetch(2).map(|f| f.unwrap()).collect();
    assert_eq!(again.len(), 24);
    assert!(again[0].rgba[..] == plain[0].rgba[..]);
}

/// A video encoded from a synthetic sequence's frames tracks within 1 HOTA point of the JPEG
/// folder (issue 12, video in).
#[test]
fn a_video_tracks_like_its_frames() {
    let d = tmpdir("video");
    let seq = synth(&d.join("data"), "pan", 5, 40);
    let name = seq.file_name().unwrap().to_str().unwrap().to_string();
    let video = d.join(format!("{name}.mp4"));
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-framerate", "30", "-i"])
        .arg(seq.join("img1/%06d.jpg"))
        .args(["-c:v", "libx264", "-crf", "12", "-pix_fmt", "yuv444p"])
        .arg(&video)
        .status()
        .expect("ffmpeg is installed (scripts/test.sh installs it)");
    assert!(st.success());
    let s = homview::io::Sequence::open(&video).unwrap();
    assert_eq!((s.len(), s.width, s.height), (40, 320, 240));
    let det = seq.join("det/det.txt");
    // `homview track VIDEO --det DET --out-dir d/OUT` with `envs`.
    let track_video = |out: &str, envs: &[(&str, &str)]| {
        homview(
            &[
                "track",
                video.to_str().unwrap(),
                "--det",
                det.to_str().unwrap(),
                "--out-dir",
                d.join(out).to_str().unwrap(),
            ],
            envs,
        )
    };
    let (ok, _, err) = track_video("v", &[]);
    assert!(ok, "{err}");
    track(&seq, &d.join("j"), &[]);
    let score = |res: &Path| {
        homview::eval::evaluate_dirs(&homview::eval::EvalRequest {
            gt_root: d.join("data"),
            res_dir: res.to_path_buf(),
            seqs: Some(vec![name.clone()]),
            protocol: homview::eval::Protocol::Default,
            allow_missing: false,
        })
        .unwrap()
        .combined
        .hota
    };
    let (hv, hj) = (score(&d.join("v")), score(&d.join("j")));
    assert!(hj > 0.3, "JPEG folder HOTA {hj}");
    eprintln!("HOTA: video {hv:.4}, JPEG frames {hj:.4}");
    assert!((hv - hj).abs() < 0.01, "video HOTA {hv} vs frames {hj}");
    // A missing decoder is a clear error, not a panic.
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args([
            "--backend",
            "cpu",
            "track",
            video.to_str().unwrap(),
            "--det",
            det.to_str().unwrap(),
            "--out-dir",
        ])
        .arg(d.join("x"))
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("install ffmpeg"),
        "{err}"
    );
    // Software decoding only gives the same tracks as the default (`-hwaccel auto`, software
    // here), and a hardware method ffmpeg does not know is refused with ffmpeg's own words.
    let (ok, _, err) = track_video("sw", &[("HOMVIEW_HWACCEL", "none")]);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read(d.join("sw").join(format!("{name}.txt"))).unwrap(),
        std::fs::read(d.join("v").join(format!("{name}.txt"))).unwrap()
    );
    let (ok, _, err) = track_video("bogus", &[("HOMVIEW_HWACCEL", "no-such-method")]);
    assert!(
        !ok && err.contains("ffmpeg said") && err.contains("no-such-method"),
        "{err}"
    );
    assert!(!d.join("bogus").join(format!("{name}.txt")).exists());
}
