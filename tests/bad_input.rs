//! Bad input, as a careful user and a security-minded tester would try it (issue 11): every case
//! ends in a clean error naming what is wrong (or a documented correction), never a panic, a
//! write outside `--out-dir`, a deleted folder we did not make, or a silently wrong result.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use homview::geometry::{BoxLTWH, Homography};
use homview::gpu::Compute;
use homview::track::{TrackerConfig, TrackerCore};
use homview::Detection;

use common::write;

fn tmpdir(name: &str) -> common::TestDir {
    common::tmpdir("bad", name)
}

fn homview(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu"])
        .args(args)
        .output()
        .expect("homview runs")
}

/// Exit status, stderr; a panic (101) or abort is always a test failure.
fn run(args: &[&str]) -> (i32, String) {
    let o = homview(args);
    let code = o.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        code != 101 && code != -1 && !err.contains("panicked"),
        "homview {args:?} crashed ({code}): {err}"
    );
    (code, err)
}

/// A tiny MOTChallenge sequence: `frames` textured 64x48 PNGs, a detection per frame, and a
/// seqinfo.ini with the given `name` line (or none).
fn tiny_sequence(dir: &Path, name_line: Option<&str>, frames: u32) -> PathBuf {
    let mut ini = String::from("[Sequence]\n");
    if let Some(n) = name_line {
        ini.push_str(n);
        ini.push('\n');
    }
    ini.push_str(&format!(
        "imDir=img1\nframeRate=25\nseqLength={frames}\nimWidth=64\nimHeight=48\nimExt=.png\n"
    ));
    write(&dir.join("seqinfo.ini"), &ini);
    std::fs::create_dir_all(dir.join("img1")).unwrap();
    let mut det = String::new();
    for f in 1..=frames {
        let img = image::RgbImage::from_fn(64, 48, |x, y| {
            let v = ((x * 7 + y * 13 + f * 3) % 251) as u8;
            image::Rgb([v, v.wrapping_mul(3), 255 - v])
        });
        img.save(dir.join(format!("img1/{f:06}.png"))).unwrap();
        det.push_str(&format!("{f},-1,{},10,12,14,0.9,1,-1,-1\n", 10 + f));
    }
    write(&dir.join("det/det.txt"), &det);
    dir.to_path_buf()
}

fn files_under(d: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(d) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_under(&p));
            } else {
                v.push(p);
            }
        }
    }
    v
}

// 1. Sequence names become file names only when they are plain file names.
#[test]
fn sequence_names_cannot_escape_the_output_folder() {
    let d = tmpdir("names");
    let victim = write(&d.join("victim.txt"), "keep me\n");
    let out = d.join("out");
    for (k, line) in [
        format!("name={}", d.join("victim").display()),
        "name=../../escaped".to_string(),
        "name=".to_string(),
        "name=a\u{7}b".to_string(),
        "name=..".to_string(),
    ]
    .iter()
    .enumerate()
    {
        let seq = tiny_sequence(&d.join(format!("s{k}")), Some(line), 2);
        let (code, err) = run(&[
            "track",
            seq.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--visdrone",
        ]);
        assert_ne!(code, 0, "{line}: accepted");
        assert!(err.contains("plain file name"), "{line}: {err}");
    }
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me\n");
    assert!(files_under(&out).is_empty(), "{:?}", files_under(&out));
    assert!(!d.join("escaped.txt").exists() && !d.parent().unwrap().join("escaped.txt").exists());
}

// 2 and 14. Two sequences of one name, and a file as --out-dir: errors before any tracking.
#[test]
fn duplicate_names_and_a_bad_out_dir_fail_before_tracking() {
    let d = tmpdir("dups");
    let a = tiny_sequence(&d.join("a"), Some("name=same"), 2);
    let b = tiny_sequence(&d.join("b"), Some("name=same"), 2);
    let out = d.join("out");
    let (code, err) = run(&[
        "track",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("both named"), "{err}");
    assert!(
        files_under(&out).is_empty(),
        "nothing tracked: {:?}",
        files_under(&out)
    );
    let file = write(&d.join("not-a-dir"), "x");
    let (code, err) = run(&[
        "track",
        a.to_str().unwrap(),
        "--out-dir",
        file.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("not a folder"), "{err}");
}

// 3. Results and synthetic folders are not replaced silently.
#[test]
fn existing_results_and_foreign_folders_are_not_replaced_silently() {
    let d = tmpdir("overwrite");
    let seq = tiny_sequence(&d.join("seq"), Some("name=seq"), 2);
    let out = d.join("out");
    let args = [
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ];
    assert_eq!(run(&args).0, 0);
    let first = std::fs::read_to_string(out.join("seq.txt")).unwrap();
    write(&out.join("seq.txt"), "mine\n");
    let (code, err) = run(&args);
    assert_ne!(code, 0);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("seq.txt")).unwrap(),
        "mine\n"
    );
    let mut forced = args.to_vec();
    forced.push("--force");
    assert_eq!(run(&forced).0, 0);
    assert_eq!(std::fs::read_to_string(out.join("seq.txt")).unwrap(), first);

    // synth: a folder it did not make survives; one it made is replaced.
    let root = d.join("synth");
    let foreign = write(&root.join("hover-s1").join("notes.txt"), "my notes\n");
    let synth = [
        "synth", "--preset", "hover", "--seed", "1", "--frames", "2", "--size", "64x48", "--out",
    ];
    let mut a = synth.to_vec();
    a.push(root.to_str().unwrap());
    let (code, err) = run(&a);
    assert_ne!(code, 0);
    assert!(err.contains("not made by homview synth"), "{err}");
    assert!(foreign.exists());
    std::fs::remove_dir_all(root.join("hover-s1")).unwrap();
    assert_eq!(run(&a).0, 0);
    assert_eq!(run(&a).0, 0, "its own folder is replaced");
}

// 4. Temporary files of killed runs are cleaned up; hidden folders are not sequences.
#[test]
fn stale_temporary_files_are_removed_and_hidden_folders_not_scored() {
    let d = tmpdir("stale");
    // A pid no process has (above Linux's pid_max).
    let stale = write(&d.join(".res.txt.99999999.tmp"), "partial");
    let other = write(&d.join(".unrelated.99999999.tmp"), "not ours to judge");
    homview::io::write_atomic(&d.join("res.txt"), b"done\n").unwrap();
    assert!(
        !stale.exists(),
        "stale temp file of the same target removed"
    );
    assert!(other.exists(), "other names are left alone");
    let root = d.join("synth");
    let tmp = root.join(".hover-s1.tmp-99999999");
    write(&tmp.join("gt/gt.txt"), "1,1,1,1,5,5,1,1,1\n");
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Hover, 1, 2, 64, 48);
    homview::synth::generate(&cfg, &root).unwrap();
    assert!(!tmp.exists(), "the killed synth's folder is removed");
    // eval does not score a hidden folder as a sequence.
    write(&root.join(".ghost/gt/gt.txt"), "1,1,1,1,5,5,1,1,1\n");
    let res = d.join("res");
    write(&res.join("hover-s1.txt"), "");
    let report = homview::eval::evaluate_dirs(&homview::eval::EvalRequest {
        gt_root: root.clone(),
        res_dir: res,
        seqs: None,
        protocol: homview::eval::Protocol::Default,
        allow_missing: false,
    })
    .unwrap();
    assert_eq!(report.order, vec!["hover-s1".to_string()]);
}

// 5 and 14. seqLength is checked against the frames present; counts are whole numbers.
#[test]
fn seq_length_must_match_the_frames_present() {
    let d = tmpdir("seqlen");
    let seq = tiny_sequence(&d.join("s"), Some("name=s"), 2);
    for bad in ["100000000", "1e12", "2.5", "-3", "4294967296"] {
        let ini = std::fs::read_to_string(seq.join("seqinfo.ini"))
            .unwrap()
            .replace("seqLength=2", &format!("seqLength={bad}"));
        write(&seq.join("seqinfo.ini"), &ini);
        let t = std::time::Instant::now();
        let e = homview::io::Sequence::open(&seq).unwrap_err().to_string();
        assert!(e.contains("seqLength"), "{bad}: {e}");
        assert!(t.elapsed().as_secs() < 2, "{bad}: no huge allocation");
    }
    // eval with a huge (valid) seqLength and a small ground truth: sized by the files.
    let gt = d.join("gt");
    write(
        &gt.join("g/seqinfo.ini"),
        "[Sequence]\nname=g\nseqLength=100000000\n",
    );
    write(
        &gt.join("g/gt/gt.txt"),
        "1,1,10,10,5,5,1,1,1\n2,1,11,10,5,5,1,1,1\n",
    );
    write(&d.join("res/g.txt"), "1,7,10,10,5,5,1,-1,-1,-1\n");
    let r = homview::eval::evaluate_dirs(&homview::eval::EvalRequest {
        gt_root: gt,
        res_dir: d.join("res"),
        seqs: None,
        protocol: homview::eval::Protocol::Default,
        allow_missing: false,
    })
    .unwrap();
    assert_eq!((r.combined.fn_, r.combined.fp), (1, 0));
}

// 6. Tens of thousands of detections: the sparse association keeps memory bounded (candidate
// pairs, small components); the dense reference path refuses with its limit instead of aborting.
#[test]
fn tens_of_thousands_of_detections_track_or_fail_clearly() {
    let dets: Vec<Detection> = (0..25_000)
        .map(|k| Detection {
            frame: 1,
            bbox: BoxLTWH {
                left: (k % 500) as f64 * 5.0,
                top: (k / 500) as f64 * 5.0,
                width: 4.0,
                height: 4.0,
            },
            score: 0.9,
            class: 1,
        })
        .collect();
    let h = Homography::identity();
    let mut core = TrackerCore::new(TrackerConfig {
        vcil: false,
        ..TrackerConfig::default()
    });
    assert_eq!(
        core.step(&Compute::Cpu, 0, &h, &dets).unwrap().len(),
        25_000
    );
    assert_eq!(
        core.step(&Compute::Cpu, 1, &h, &dets).unwrap().len(),
        25_000
    );
    let mut dense = TrackerCore::new(TrackerConfig {
        vcil: false,
        dense_association: true,
        ..TrackerConfig::default()
    });
    dense.step(&Compute::Cpu, 0, &h, &dets).unwrap();
    let e = dense
        .step(&Compute::Cpu, 1, &h, &dets)
        .unwrap_err()
        .to_string();
    assert!(e.contains("25000 tracks x 25000 detections"), "{e}");
}

// 7. Frames beyond the GPU's buffer limits go through the CPU twins instead of panicking.
#[test]
fn frames_beyond_the_gpu_binding_limit_do_not_panic() {
    let Some(ctx) = common::gpu() else {
        return;
    };
    let limit = ctx.limits.max_storage_buffer_binding_size as usize;
    let compute = Compute::Gpu(ctx);
    // The smallest square frame whose RGBA upload exceeds the binding limit.
    let side = ((limit / 4) as f64).sqrt() as usize + 1;
    assert!(matches!(compute.for_frame(side, side), Compute::Cpu));
    assert!(matches!(compute.for_frame(640, 480), Compute::Gpu(_)));
    let rgba: Vec<u32> = (0..side * side)
        .map(|i| {
            let v = (((i % side) / 9 + (i / side) / 7) % 2 * 200) as u32;
            0xff00_0000 | v << 16 | v << 8 | v
        })
        .collect();
    let mut he = homview::fhe::KeyframeEstimator::new(&compute, Default::default());
    let f = he.features(&rgba, side, side).expect("features, no panic");
    assert!(!f.keypoints.is_empty());
}

// 8. Absurd coordinates are errors on input; a non-finite number is never written.
#[test]
fn absurd_boxes_are_rejected_and_non_finite_results_never_written() {
    let d = tmpdir("absurd");
    for (v, field) in [("1e300", "left"), ("3e38", "top"), ("1e30", "width")] {
        let line = match field {
            "left" => format!("1,-1,{v},10,5,5,0.9"),
            "top" => format!("1,-1,10,{v},5,5,0.9"),
            _ => format!("1,-1,10,10,{v},5,0.9"),
        };
        let p = write(&d.join("det.txt"), &format!("{line}\n"));
        let e = homview::io::read_detections(&p, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(":1:") && e.contains(field), "{v}: {e}");
        // The number said as a user wrote it, not three hundred digits.
        assert!(
            e.contains(&format!("{:e}", v.parse::<f64>().unwrap())),
            "{v}: {e}"
        );
        assert!(e.len() < 200, "{v}: {e}");
    }
    let row = homview::TrackRow {
        frame: 1,
        id: 1,
        bbox: BoxLTWH {
            left: f64::INFINITY,
            top: 0.0,
            width: f64::NAN,
            height: 1.0,
        },
        score: 1.0,
        class: 1,
    };
    let out = d.join("res.txt");
    assert!(homview::io::write_mot_results(&out, &[row]).is_err());
    assert!(homview::io::write_visdrone_results(&out, &[row]).is_err());
    assert!(!out.exists());
}

// 9. A truncated JPEG is an error naming the file.
#[test]
fn truncated_jpegs_are_errors() {
    let d = tmpdir("jpeg");
    let img =
        image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 9]));
    let p = d.join("000001.jpg");
    img.save(&p).unwrap();
    homview::io::frames::decode_image(&p, None).expect("the whole file decodes");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = homview::io::frames::decode_image(&p, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("000001.jpg") && e.contains("truncated"), "{e}");
}

// 10. Noise gives no trustworthy evidence: the fallback is the identity, not a fitted similarity.
#[test]
fn noise_frames_fall_back_to_the_identity() {
    let mut rng = common::TestRng::fresh();
    let (w, h) = (160usize, 120usize);
    let frames: Vec<Vec<u32>> = (0..12)
        .map(|_| {
            (0..w * h)
                .map(|_| {
                    let v = rng.next_u32() & 0xff;
                    0xff00_0000 | v << 16 | v << 8 | v
                })
                .collect()
        })
        .collect();
    let cfg = homview::fhe::FheConfig {
        h: 5,
        ..Default::default()
    };
    let compute = Compute::Cpu;
    let mut engine = homview::fhe::FheEngine::new(&compute, cfg, w, h);
    let mut out = Vec::new();
    for (i, f) in frames.into_iter().enumerate() {
        out.extend(engine.push(i, f, Vec::new()).unwrap());
    }
    out.extend(engine.finish().unwrap());
    assert_eq!(out.len(), 12);
    for e in &out {
        assert_ne!(
            e.diag.source,
            homview::fhe::Source::FallbackSimilarity,
            "frame {}",
            e.index
        );
        assert!(e.to_prev.is_finite());
    }
    assert!(out
        .iter()
        .any(|e| e.diag.source == homview::fhe::Source::FallbackIdentity));
}

// 11. Without seqinfo.ini, frame numbers come from the file names: gaps and duplicates are errors.
#[test]
fn frame_numbers_come_from_file_names() {
    let d = tmpdir("numbers");
    let img = image::RgbImage::from_pixel(16, 16, image::Rgb([5, 5, 5]));
    for n in ["0000001.png", "0000003.png"] {
        img.save(d.join(n)).unwrap();
    }
    let e = homview::io::Sequence::open(&d).unwrap_err().to_string();
    assert!(e.contains("frame 2 is missing"), "{e}");
    img.save(d.join("0000002.png")).unwrap();
    assert_eq!(homview::io::Sequence::open(&d).unwrap().len(), 3);
    img.save(d.join("3.png")).unwrap();
    let e = homview::io::Sequence::open(&d).unwrap_err().to_string();
    assert!(e.contains("frame 3 twice"), "{e}");
}

// 12. Out-of-range settings, embeddings and scores.
#[test]
fn out_of_range_settings_embeddings_and_scores() {
    let d = tmpdir("ranges");
    let seq = tiny_sequence(&d.join("s"), Some("name=s"), 2);
    for set in [
        "high_score=nan",
        "box_smoothing=2",
        "fhe.h=0",
        "he.ratio=-1",
    ] {
        let (code, err) = run(&[
            "track",
            seq.to_str().unwrap(),
            "--out-dir",
            d.join("out").to_str().unwrap(),
            "--set",
            set,
        ]);
        assert_ne!(code, 0, "{set}");
        assert!(err.contains("must be from"), "{set}: {err}");
    }
    let p = write(&d.join("emb.txt"), "1,10,10,5,5,0.5,3e38\n");
    let e = homview::appearance::embeddings::Embeddings::read(&p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("emb.txt:1") && e.contains("3e38") || e.contains("300000000"),
        "{e}"
    );
    let p = write(
        &d.join("det.txt"),
        "1,-1,10,10,5,5,1.7\n1,-1,20,10,5,5,-0.2\n1,-1,30,10,5,5,0.5\n",
    );
    let rows = homview::io::read_detections(&p, None).unwrap();
    let scores: Vec<f32> = rows.rows.iter().map(|r| r.score).collect();
    assert_eq!(scores, vec![1.0, 0.0, 0.5]);
    assert_eq!(rows.warnings.len(), 2);
    assert!(
        rows.report(&p)[0].contains("2 lines corrected"),
        "{:?}",
        rows.report(&p)
    );
}

// 13. eval refuses what TrackEval refuses, and accepts what it accepts.
#[test]
fn eval_errors_and_minimal_seqinfo() {
    let d = tmpdir("eval");
    let gt = d.join("gt");
    // Only name and seqLength: all TrackEval needs.
    write(
        &gt.join("a/seqinfo.ini"),
        "[Sequence]\nname=a\nseqLength=3\n",
    );
    write(&gt.join("a/gt/gt.txt"), "1,1,10,10,5,5,1,1,1\n");
    let res = d.join("res");
    let eval = |res: &Path, extra: &[&str]| {
        let mut a = vec![
            "eval",
            "--gt-root",
            gt.to_str().unwrap(),
            "--res-dir",
            res.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    let (code, err) = eval(&d.join("no-such-dir"), &[]);
    assert_ne!(code, 0);
    assert!(err.contains("results folder not found"), "{err}");
    std::fs::create_dir_all(&res).unwrap();
    let (code, err) = eval(&res, &[]);
    assert_ne!(code, 0);
    assert!(err.contains("--allow-missing"), "{err}");
    assert_eq!(eval(&res, &["--allow-missing"]).0, 0);
    write(&res.join("a.txt"), "1,4294967297,10,10,5,5,1,-1,-1,-1\n");
    let (code, err) = eval(&res, &[]);
    assert_ne!(code, 0);
    assert!(err.contains("a.txt:1") && err.contains("id"), "{err}");
    write(&res.join("a.txt"), "1,1,10,10,5,5,1,-1,-1,-1\n");
    assert_eq!(eval(&res, &[]).0, 0);
    let (code, err) = eval(&res, &["--seqs", "a,a"]);
    assert_ne!(code, 0);
    assert!(err.contains("twice"), "{err}");
    write(
        &gt.join("a/gt/gt.txt"),
        "1,1,10,10,5,5,1,1,1\n1,1,30,10,5,5,1,1,1\n",
    );
    let (code, err) = eval(&res, &[]);
    assert_ne!(code, 0);
    assert!(
        err.contains("gt.txt") && err.contains("ground-truth id 1"),
        "{err}"
    );
}

// 14. Smaller ones: BOMs, one OS error per message, listed drops, missing images named as such.
#[test]
fn boms_os_errors_drops_and_missing_images() {
    let d = tmpdir("small");
    let p = write(
        &d.join("det.txt"),
        "\u{feff}1,-1,10,10,5,5,0.9\n1,-1,10,10,0,5,0.9\n",
    );
    let rows = homview::io::read_detections(&p, None).unwrap();
    assert_eq!((rows.rows.len(), rows.dropped.len()), (1, 1));
    let p = write(&d.join("res.txt"), "\u{feff}1,1,10,10,5,5,1,-1,-1,-1\n");
    assert_eq!(homview::io::read_results(&p, None).unwrap().rows.len(), 1);
    let seq = tiny_sequence(&d.join("s"), Some("name=s"), 2);
    let ini = std::fs::read_to_string(seq.join("seqinfo.ini")).unwrap();
    write(&seq.join("seqinfo.ini"), &format!("\u{feff}{ini}"));
    assert_eq!(homview::io::Sequence::open(&seq).unwrap().name, "s");
    // A zero-size detection is listed on stderr.
    let det = std::fs::read_to_string(seq.join("det/det.txt")).unwrap();
    write(
        &seq.join("det/det.txt"),
        &format!("{det}2,-1,5,5,0,4,0.9,1,-1,-1\n"),
    );
    let (code, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        d.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("1 lines dropped") && err.contains("zero-size"),
        "{err}"
    );
    // The OS error once; a missing image is named as a missing file.
    let (code, err) = run(&[
        "eval",
        "--gt-root",
        d.join("nope").to_str().unwrap(),
        "--res-dir",
        d.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    let (code, err) = run(&[
        "homography",
        d.join("a.png").to_str().unwrap(),
        d.join("b.png").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains("a.png") && err.contains("No such file") && !err.contains("frame 1"),
        "{err}"
    );
}

// Issue 12, item 8: a healthy headless machine prints no `error:` line.
#[test]
fn info_on_a_headless_machine_prints_no_error_line() {
    if common::gpu().is_none() {
        return;
    }
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .arg("info")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{all}");
    assert!(!all.contains("error:"), "{all}");
    assert!(all.contains("adapter:"), "{all}");
}

/// A reader that goes away (`homview config | head -1`, `homview eval ... | head`) ends the
/// printing commands quietly, as other tools end: by SIGPIPE, with no panic message.
#[test]
fn printing_commands_end_quietly_when_their_reader_goes() {
    use std::os::unix::process::ExitStatusExt;
    // The reader is gone before the command starts, so its first write fails whatever the
    // timing (closing a piped stdout after spawning raced the child: the whole output can fit
    // in the pipe's buffer before the parent closes it).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let c = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .arg("config")
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let o = c.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        o.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        o.status
    );
}
