//! Issue 19: what a new user and a hostile-input probe found. Each test is named after the item
//! it covers and runs the binary as a user would; every one failed before its fix.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::write;

fn tmpdir(name: &str) -> common::TestDir {
    common::tmpdir("field", name)
}

fn homview_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
    c.args(["--backend", "cpu"]);
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
        "HOMVIEW_SHARD_COUNT",
    ] {
        c.env_remove(k);
    }
    c
}

/// Runs homview with a time limit (a hang is a failure, not a stuck suite); (exit, stdout, stderr).
fn run_in(dir: Option<&Path>, env: &[(&str, &str)], args: &[&str]) -> (i32, String, String) {
    let mut c = homview_cmd();
    c.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    c.stdin(Stdio::null());
    if let Some(d) = dir {
        c.current_dir(d);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    let mut child = c.spawn().expect("homview runs");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("homview {args:?} hung for 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o: Output = child.wait_with_output().unwrap();
    let code = o.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        code != 101 && code != -1 && !err.contains("panicked"),
        "homview {args:?} crashed ({code}): {err}"
    );
    (code, String::from_utf8_lossy(&o.stdout).into_owned(), err)
}

fn run(args: &[&str]) -> (i32, String, String) {
    run_in(None, &[], args)
}

/// `homview track SEQ [--det DET] --out-dir OUT EXTRA...`.
fn track(seq: &Path, det: Option<&Path>, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["track", seq.to_str().unwrap()];
    if let Some(d) = det {
        args.extend(["--det", d.to_str().unwrap()]);
    }
    args.extend(["--out-dir", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    run(&args)
}

/// A MOTChallenge sequence of `frames` textured `w` x `h` PNGs named `name`, with a detection
/// per frame in det/det.txt.
fn sequence(dir: &Path, name: &str, frames: u32, w: u32, h: u32) -> PathBuf {
    write(
        &dir.join("seqinfo.ini"),
        &format!(
            "[Sequence]\nname={name}\nimDir=img1\nframeRate=25\nseqLength={frames}\nimWidth={w}\nimHeight={h}\nimExt=.png\n"
        ),
    );
    std::fs::create_dir_all(dir.join("img1")).unwrap();
    let mut det = String::new();
    for f in 1..=frames {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            let v = ((x * 7 + y * 13 + (x * y) % 17 + f * 3) % 251) as u8;
            image::Rgb([v, v.wrapping_mul(3), 255 - v])
        });
        img.save(dir.join(format!("img1/{f:06}.png"))).unwrap();
        det.push_str(&format!("{f},-1,{},10,12,14,0.9,1,-1,-1\n", 10 + f));
    }
    write(&dir.join("det/det.txt"), &det);
    dir.to_path_buf()
}

fn results(p: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

// 2. A variable-frame-rate video: every stored frame once, in order, numbered as in the file.
#[test]
fn item02_variable_frame_rate_video_numbers_frames_as_stored() {
    let d = tmpdir("vfr");
    // 30 frames, frame k a flat grey of level 8k, with intervals of 100, 20 and 300 ms.
    for k in 0..30u32 {
        let v = (8 * k) as u8;
        image::RgbImage::from_pixel(64, 48, image::Rgb([v, v, v]))
            .save(d.join(format!("src{:03}.png", k + 1)))
            .unwrap();
    }
    let video = d.join("vfr.mkv");
    common::ffmpeg(&[
        "-framerate",
        "10",
        "-i",
        d.join("src%03d.png").to_str().unwrap(),
        "-vf",
        "setpts='if(lt(N,10),N*0.1,if(lt(N,20),1+(N-10)*0.02,1.2+(N-20)*0.3))/TB'",
        "-fps_mode",
        "passthrough",
        "-c:v",
        "ffv1",
        "-pix_fmt",
        "bgr0",
        video.to_str().unwrap(),
    ]);
    write(&d.join("empty.txt"), "");
    let out = d.join("frames");
    let (code, _, err) = run(&[
        "render",
        video.to_str().unwrap(),
        "--results",
        d.join("empty.txt").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut pngs: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    pngs.sort();
    assert_eq!(pngs.len(), 30, "one output frame per stored frame");
    for (k, p) in pngs.iter().enumerate() {
        let img = image::open(p).unwrap().to_rgb8();
        let v = img.get_pixel(32, 24)[0] as i32;
        assert!(
            (v - 8 * k as i32).abs() <= 2,
            "frame {} holds level {v}, the file's frame {} has {}",
            k + 1,
            k + 1,
            8 * k
        );
    }
    // track says what it did with the timing.
    let det = write(&d.join("det.txt"), "1,-1,10,10,12,14,0.9,1,-1,-1\n");
    let (code, _, err) = track(&video, Some(&det), &d.join("res"), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("variable frame rate"), "{err}");
    assert!(err.contains("none duplicated or dropped"), "{err}");
}

// 3. A frame size that changes mid-stream is an error, not a silent rescale.
#[test]
fn item03_video_whose_frame_size_changes_is_refused() {
    let d = tmpdir("resize");
    for (name, size) in [("a.ts", "96x64"), ("b.ts", "64x48")] {
        common::ffmpeg(&[
            "-f",
            "lavfi",
            "-i",
            &format!("testsrc=size={size}:rate=10"),
            "-frames:v",
            "10",
            "-c:v",
            "mpeg2video",
            d.join(name).to_str().unwrap(),
        ]);
    }
    let mut both = std::fs::read(d.join("a.ts")).unwrap();
    both.extend(std::fs::read(d.join("b.ts")).unwrap());
    std::fs::write(d.join("ab.ts"), both).unwrap();
    let det = write(&d.join("det.txt"), "1,-1,10,10,12,14,0.9,1,-1,-1\n");
    let (code, _, err) = track(&d.join("ab.ts"), Some(&det), &d.join("res"), &[]);
    assert_ne!(code, 0);
    assert!(
        err.contains("frame size changes mid-stream, from 96x64 to 64x48"),
        "{err}"
    );
    assert!(!d.join("res/ab.txt").exists());
}

// 4. A --det folder without this sequence's file is an error, not an empty YOLO folder.
#[test]
fn item04_det_folder_without_the_sequence_is_an_error() {
    let d = tmpdir("detdir");
    let seq = sequence(&d.join("seqA"), "seqA", 3, 64, 48);
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let other = d.join("other");
    write(&other.join("seqB.txt"), "1,-1,10,10,12,14,0.9,1,-1,-1\n");
    for det in [&empty, &other] {
        let (code, _, err) = track(&seq, Some(det), &d.join("res"), &[]);
        assert_ne!(code, 0, "{err}");
        assert!(err.contains("no seqA.txt, seqA.json or seqA/"), "{err}");
        assert!(!d.join("res/seqA.txt").exists());
    }
    // YOLO labels of this sequence are still read from a folder.
    let yolo = d.join("labels");
    write(&yolo.join("000001.txt"), "0 0.3 0.4 0.2 0.3 0.9\n");
    let (code, _, err) = track(&seq, Some(&yolo), &d.join("res"), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("read as yolo"), "{err}");
}

// 5. A 9-column MOTChallenge det file keeps its scores (it is not UAVDT).
#[test]
fn item05_nine_column_mot_detections_are_not_uavdt() {
    let d = tmpdir("sniff");
    let seq = sequence(&d.join("s"), "s", 3, 64, 48);
    let mut det = String::new();
    for f in 1..=3 {
        det.push_str(&format!("{f},-1,{},10,12,14,0.{f}7,1,0.8\n", 10 + f));
    }
    let det = write(&d.join("det9.txt"), &det);
    let (code, _, err) = track(
        &seq,
        Some(&det),
        &d.join("res"),
        &[
            "--set",
            "low_score=0.05",
            "--set",
            "high_score=0.1",
            "--set",
            "new_track_score=0.1",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("detections read as mot (9 columns"), "{err}");
    let rows = results(&d.join("res/s.txt"));
    assert!(!rows.is_empty());
    assert!(rows.iter().all(|r| r[6] < 0.5), "scores kept: {rows:?}");
    // UAVDT's own files are still recognised by their codes.
    let uavdt = write(
        &d.join("M0101_gt_whole.txt"),
        "1,1,10,10,12,14,1,1,1\n2,1,11,10,12,14,1,2,3\n",
    );
    let (code, _, err) = track(&seq, Some(&uavdt), &d.join("res2"), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("read as uavdt"), "{err}");
}

// 6. COCO {images, annotations}: image_id goes through the images table.
#[test]
fn item06_coco_image_ids_map_through_the_images_table() {
    let d = tmpdir("coco");
    let seq = sequence(&d.join("s"), "s", 3, 64, 48);
    let json = r#"{"images": [{"id": 30, "file_name": "img1/000003.png"},
                             {"id": 10, "file_name": "img1/000001.png"},
                             {"id": 20, "file_name": "img1/000002.png"}],
                  "annotations": [
                    {"image_id": 10, "bbox": [5, 6, 12, 14], "score": 0.9, "category_id": 1},
                    {"image_id": 20, "bbox": [7, 6, 12, 14], "score": 0.9, "category_id": 1},
                    {"image_id": 30, "bbox": [9, 6, 12, 14], "score": 0.9, "category_id": 1}]}"#;
    let det = write(&d.join("s.json"), json);
    let (code, _, err) = track(&seq, Some(&det), &d.join("res"), &[]);
    assert_eq!(code, 0, "{err}");
    let rows = results(&d.join("res/s.txt"));
    let first = rows
        .iter()
        .find(|r| r[0] == 1.0)
        .expect("a track in frame 1");
    assert!(
        (first[2] - 5.0).abs() < 0.5,
        "frame 1 is image 10's box: {rows:?}"
    );
    // An annotation of an image not in the table is an error.
    let bad = write(
        &d.join("bad.json"),
        r#"{"images": [{"id": 1, "file_name": "000001.jpg"}], "annotations": [{"image_id": 2, "bbox": [1, 1, 5, 5]}]}"#,
    );
    let (code, _, err) = track(&seq, Some(&bad), &d.join("res3"), &[]);
    assert_ne!(code, 0);
    assert!(
        err.contains("image_id 2 is not in the file's images table"),
        "{err}"
    );
}

// 7. YOLO labels in pixels are an error naming the file and line.
#[test]
fn item07_yolo_coordinates_outside_the_unit_range_are_errors() {
    let d = tmpdir("yolo");
    let seq = sequence(&d.join("s"), "s", 3, 64, 48);
    let labels = d.join("labels");
    write(&labels.join("s_1.txt"), "0 0.5 0.5 0.2 0.2\n");
    write(
        &labels.join("s_2.txt"),
        "0 0.5 0.5 0.2 0.2\n0 32 24 12 10 0.9\n",
    );
    let (code, _, err) = track(&seq, Some(&labels), &d.join("res"), &[]);
    assert_ne!(code, 0);
    assert!(err.contains("s_2.txt:2: field `cx`"), "{err}");
    assert!(err.contains("normalised"), "{err}");
    // Rounding just past the edge is fine.
    write(&labels.join("s_2.txt"), "0 1.004 0.5 0.2 0.2\n");
    let (code, _, err) = track(&seq, Some(&labels), &d.join("res"), &[]);
    assert_eq!(code, 0, "{err}");
}

// 8. Class ids do not wrap to 32 bits.
#[test]
fn item08_class_ids_beyond_32_bits_are_errors() {
    let d = tmpdir("class");
    let seq = sequence(&d.join("s"), "s", 2, 64, 48);
    let det = write(&d.join("d.txt"), "1,-1,10,10,12,14,0.9,4294967297,-1,-1\n");
    let (code, _, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--det",
        det.to_str().unwrap(),
        "--classes",
        "1",
        "--out-dir",
        d.join("res").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("d.txt:1: field `class`"), "{err}");
    assert!(err.contains("4294967297"), "{err}");
}

// 9. eval rejects non-finite values with file:line:field.
#[test]
fn item09_eval_rejects_non_finite_values() {
    let d = tmpdir("evalnan");
    let gt = d.join("gt");
    write(
        &gt.join("a/seqinfo.ini"),
        "[Sequence]\nname=a\nseqLength=2\n",
    );
    let res = d.join("res");
    let cases = [
        (
            "1,1,10,10,5,5,nan,1,1\n",
            "1,1,10,10,5,5,1,-1,-1,-1\n",
            "gt.txt:1: field `flag`",
        ),
        (
            "1,1,10,10,5,5,1,1,1\n",
            "1,1,10,10,5,5,1,inf,-1,-1\n",
            "a.txt:1: field `class`",
        ),
        (
            "1,1,10,10,5,5,1,1,1\n",
            "1,1,10,10,5,5,nan,-1,-1,-1\n",
            "a.txt:1: field `score`",
        ),
        (
            "1,1,10,10,5,5,1,1,nan\n",
            "1,1,10,10,5,5,1,-1,-1,-1\n",
            "gt.txt:1: field `visibility`",
        ),
    ];
    for (g, r, expect) in cases {
        write(&gt.join("a/gt/gt.txt"), g);
        write(&res.join("a.txt"), r);
        let (code, _, err) = run(&[
            "eval",
            "--gt-root",
            gt.to_str().unwrap(),
            "--res-dir",
            res.to_str().unwrap(),
        ]);
        assert_ne!(code, 0, "{g} / {r}");
        assert!(err.contains(expect), "{expect}: {err}");
    }
}

// 12. An output path that is an input is refused, and the input is left alone.
#[test]
fn item12_outputs_that_are_inputs_are_refused() {
    let d = tmpdir("outin");
    let seq = sequence(&d.join("s"), "s", 2, 64, 48);
    let dets = d.join("dets");
    let det_text = "1,-1,10,10,12,14,0.9,1,-1,-1\n";
    write(&dets.join("s.txt"), det_text);
    for extra in [&["--force"][..], &["--skip-existing"][..], &[][..]] {
        let mut args = vec![
            "track",
            seq.to_str().unwrap(),
            "--det",
            dets.to_str().unwrap(),
            "--out-dir",
            dets.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (code, _, err) = run(&args);
        assert_ne!(code, 0, "{extra:?}");
        assert!(err.contains("is the --det folder"), "{err}");
        assert_eq!(
            std::fs::read_to_string(dets.join("s.txt")).unwrap(),
            det_text
        );
    }
}

// 13. A run never replaces results another run wrote meanwhile (without --force).
#[test]
fn item13_concurrent_runs_never_replace_each_others_results() {
    let d = tmpdir("race");
    let seq = sequence(&d.join("s"), "s", 120, 96, 72);
    let out = d.join("res");
    let spawn = |high: &str| {
        homview_cmd()
            .args([
                "track",
                seq.to_str().unwrap(),
                "--out-dir",
                out.to_str().unwrap(),
            ])
            .args(["--set", &format!("high_score={high}")])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("0.5"), spawn("0.6"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let ok = [a.status.success(), b.status.success()];
    assert_eq!(
        ok.iter().filter(|&&o| o).count(),
        1,
        "exactly one run may write s.txt: {}\n{}",
        String::from_utf8_lossy(&a.stderr),
        String::from_utf8_lossy(&b.stderr)
    );
    let loser = if ok[0] { &b } else { &a };
    assert!(
        String::from_utf8_lossy(&loser.stderr).contains("exists"),
        "{}",
        String::from_utf8_lossy(&loser.stderr)
    );
}

// 14. Rendering: per-process temporary names; results without their requested video are not
// "existing".
#[test]
fn item14_skip_existing_makes_a_missing_render_and_stale_partials_go() {
    let d = tmpdir("render-resume");
    let seq = sequence(&d.join("s"), "s", 4, 64, 48);
    let out = d.join("res");
    let render = d.join("video");
    let (code, _, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // A killed earlier render left its partial file (pid 999999999 is not running).
    let stale = write(&render.join(".s.mp4.999999999.partial.mp4"), "half a video");
    let (code, stdout, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--render",
        render.to_str().unwrap(),
        "--skip-existing",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        render.join("s.mp4").is_file(),
        "the requested video is made"
    );
    assert!(!stale.exists(), "the stale partial file is removed");
    assert!(!render.join("s.partial.mp4").exists());
    assert!(
        stdout.contains(&format!("rendered -> {}", render.join("s.mp4").display())),
        "{stdout}"
    );
}

// 15. A --render path that cannot be written fails before any tracking.
#[test]
fn item15_unwritable_render_path_fails_before_tracking() {
    let d = tmpdir("render-bad");
    let seq = sequence(&d.join("s"), "s", 3, 64, 48);
    let file = write(&d.join("a-file"), "x");
    let (code, _, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        d.join("res").to_str().unwrap(),
        "--render",
        file.join("sub").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--render"), "{err}");
    assert!(!d.join("res/s.txt").exists(), "nothing tracked first");
}

// 16. FIFOs and devices are refused (no hang, no memory exhaustion).
#[test]
fn item16_fifos_and_devices_are_refused() {
    let d = tmpdir("fifo");
    let seq = sequence(&d.join("s"), "s", 2, 64, 48);
    let fifo = d.join("det.fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for det in [fifo.as_path(), Path::new("/dev/zero")] {
        let (code, _, err) = track(&seq, Some(det), &d.join("res"), &[]);
        assert_ne!(code, 0);
        assert!(err.contains("not a regular file"), "{err}");
    }
    // eval with a FIFO for results.
    let gt = d.join("gt");
    write(
        &gt.join("a/seqinfo.ini"),
        "[Sequence]\nname=a\nseqLength=2\n",
    );
    write(&gt.join("a/gt/gt.txt"), "1,1,10,10,5,5,1,1,1\n");
    let res = d.join("resfifo");
    std::fs::create_dir_all(&res).unwrap();
    assert!(Command::new("mkfifo")
        .arg(res.join("a.txt"))
        .status()
        .unwrap()
        .success());
    let (code, _, err) = run(&[
        "eval",
        "--gt-root",
        gt.to_str().unwrap(),
        "--res-dir",
        res.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("not a regular file"), "{err}");
}

// 20. track --online reports real stage times and fallbacks: the log line names every stage,
// and the profile's unrounded figures are above zero for the stages that ran (the log line's
// two decimals can round one small box's appearance on a 160x120 frame to 0.00).
#[test]
fn item20_online_reports_stage_times() {
    let d = tmpdir("online");
    let seq = sequence(&d.join("s"), "s", 12, 160, 120);
    let profile = d.join("profile.json");
    let (code, stdout, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        d.join("res").to_str().unwrap(),
        "--online",
        "--profile",
        profile.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let times = &stdout[stdout.find("ms/frame").expect(&stdout)..];
    for stage in ["homography", "appearance", "hmf", "assign"] {
        assert!(times.contains(&format!("{stage} ")), "{stdout}");
    }
    assert!(stdout.contains("homography fallbacks"), "{stdout}");
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&profile).unwrap()).unwrap();
    let ms = &p["sequences"]["s"]["ms_per_frame"];
    assert!(ms["homography"].as_f64().unwrap() > 0.0, "{p}");
    assert!(ms["appearance"].as_f64().unwrap() > 0.0, "{p}");
}

// 21 and 22. Videos on the command line: the messages, odd names.
#[test]
fn item21_22_video_messages_and_odd_names() {
    let d = tmpdir("video-names");
    let video = d.join("-clip.mp4");
    common::ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=size=64x48:rate=10",
        "-frames:v",
        "5",
        "-c:v",
        "mpeg4",
        video.to_str().unwrap(),
    ]);
    // 21: no --det for a video: one clear message, the name once.
    let (code, _, err) = run_in(Some(&d), &[], &["track", "./-clip.mp4", "--out-dir", "res"]);
    assert_ne!(code, 0);
    let line = err
        .lines()
        .find(|l| l.contains("no detections"))
        .expect(&err);
    assert_eq!(line.matches("-clip.mp4").count(), 1, "{line}");
    assert!(!err.contains("det/det.txt"), "{err}");
    // 22: a name starting with '-' reaches ffmpeg as a file.
    write(&d.join("det.txt"), "1,-1,10,10,12,14,0.9,1,-1,-1\n");
    let (code, _, err) = run_in(
        Some(&d),
        &[],
        &[
            "track",
            "--out-dir",
            "res",
            "--det",
            "det.txt",
            "--",
            "-clip.mp4",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(video.exists() && d.join("res/-clip.txt").is_file());
    // 22: a sequence folder named like a video is a folder.
    let folder = sequence(&d.join("seq.mp4"), "folderseq", 2, 64, 48);
    let (code, _, err) = run(&[
        "track",
        folder.to_str().unwrap(),
        "--out-dir",
        d.join("res2").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // 22: --help names video files.
    let (_, help, _) = run(&["track", "--help"]);
    assert!(help.contains("Video files"), "{help}");
}

// 24. Slurm arrays with a step; lists refused clearly; a lone shard count warned about.
#[test]
fn item24_slurm_steps_lists_and_a_lone_shard_count() {
    let d = tmpdir("slurm");
    let root = d.join("root");
    for n in ["a", "b", "c"] {
        sequence(&root.join(n), n, 2, 64, 48);
    }
    let track = |env: &[(&str, &str)], out: &str| {
        run_in(
            None,
            env,
            &[
                "track",
                root.to_str().unwrap(),
                "--out-dir",
                d.join(out).to_str().unwrap(),
            ],
        )
    };
    // --array=0-4:2, task 2 is the second of three.
    let step = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_MAX", "4"),
        ("SLURM_ARRAY_TASK_STEP", "2"),
    ];
    let (code, _, err) = track(&step, "r1");
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("shard 1/3: 1 sequence"), "{err}");
    assert!(d.join("r1/b.txt").exists() && !d.join("r1/a.txt").exists());
    // --array=1,3,7: not evenly spaced.
    let list = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "7"),
        ("SLURM_ARRAY_TASK_STEP", "1"),
    ];
    let (code, _, err) = track(&list, "r2");
    assert_ne!(code, 0);
    assert!(err.contains("not evenly spaced"), "{err}");
    let (code, _, err) = track(&[("HOMVIEW_SHARD_COUNT", "4")], "r3");
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("HOMVIEW_SHARD_COUNT=4 is set but no JOB_COMPLETION_INDEX"),
        "{err}"
    );
}

// 25. homview bench: every set's fps is the real figure.
#[test]
fn item25_bench_report_has_real_fps() {
    let d = tmpdir("bench");
    let (code, _, err) = run(&[
        "bench",
        "--quick",
        "--frames",
        "6",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    for mode in ["offline", "online"] {
        let fps = report["combined"][mode]["fps"].as_f64().unwrap();
        assert!(fps > 0.0, "combined {mode} fps {fps}");
        for (name, p) in report["presets"].as_object().unwrap() {
            assert!(p[mode]["fps"].as_f64().unwrap() > 0.0, "{name} {mode}");
        }
    }
}

// 10, 11 and 26: labels name classes by the data's convention, draw no class for -1, and
// stay inside the frame and clear of each other.
#[test]
fn item10_11_26_labels_names_and_placement() {
    use homview::geometry::{BoxLTWH, Homography};
    use homview::render::{ClassNames, Renderer};
    use homview::TrackRow;
    let row = |id: u32, l: f64, t: f64, class: i32| TrackRow {
        frame: 1,
        id,
        bbox: BoxLTWH {
            left: l,
            top: t,
            width: 16.0,
            height: 16.0,
        },
        score: 1.0,
        class,
    };
    // A crowd of small boxes in rows 20 px apart, one at the top edge, one at the right edge.
    let mut rows = vec![row(1, 0.0, 0.0, 0), row(2, 1260.0, 300.0, 2)];
    for k in 0..20u32 {
        rows.push(row(
            10 + k,
            100.0 + 40.0 * (k % 10) as f64,
            100.0 + 20.0 * (k / 10) as f64,
            7,
        ));
    }
    let r = Renderer::new(&rows, &[Homography::identity()], 30).with_class_names(ClassNames::Coco);
    let labels = r.labels(0, 1280, 720);
    assert_eq!(labels.len(), rows.len());
    for l in &labels {
        assert!(
            l.x >= 0 && l.y >= 0 && l.x + l.w <= 1280 && l.y + l.h <= 720,
            "{l:?}"
        );
        assert!(l.h <= 12, "8-pixel font at 1280x720: {l:?}");
    }
    let crowd: Vec<_> = labels.iter().filter(|l| l.id >= 10).collect();
    for (i, a) in crowd.iter().enumerate() {
        for b in &crowd[i + 1..] {
            let apart =
                a.x + a.w <= b.x || b.x + b.w <= a.x || a.y + a.h <= b.y || b.y + b.h <= a.y;
            assert!(apart, "{a:?} overlaps {b:?}");
        }
    }
    let text = |id: u32| labels.iter().find(|l| l.id == id).unwrap().text.clone();
    assert_eq!(text(1), "1 person");
    assert_eq!(text(2), "2 car");
    assert_eq!(text(10), "10 truck");
    // No class column (-1): the id alone; no VisDrone names unless asked for.
    let plain = Renderer::new(
        &[row(5, 50.0, 50.0, -1), row(6, 200.0, 50.0, 4)],
        &[Homography::identity()],
        30,
    );
    let texts: Vec<String> = plain
        .labels(0, 640, 360)
        .into_iter()
        .map(|l| l.text)
        .collect();
    assert!(
        texts.contains(&"5".to_string()) && texts.contains(&"6 4".to_string()),
        "{texts:?}"
    );
    assert_eq!(ClassNames::Visdrone.name(4).as_deref(), Some("car"));
    // A names file: ultralytics' data.yaml map, or one name per line.
    let d = tmpdir("names");
    let yaml = write(
        &d.join("data.yaml"),
        "path: x\nnames:\n  0: plane\n  1: 'ship'\nnc: 2\n",
    );
    assert_eq!(
        ClassNames::parse(yaml.to_str().unwrap())
            .unwrap()
            .name(1)
            .as_deref(),
        Some("ship")
    );
    let list = write(&d.join("names.txt"), "cat\ndog\n");
    assert_eq!(
        ClassNames::parse(list.to_str().unwrap())
            .unwrap()
            .name(1)
            .as_deref(),
        Some("dog")
    );
    // Through the binary: an unknown spec is an error before any work.
    let seq = sequence(&d.join("s"), "s", 2, 64, 48);
    let (code, _, err) = run(&[
        "track",
        seq.to_str().unwrap(),
        "--out-dir",
        d.join("res").to_str().unwrap(),
        "--render",
        d.join("v").to_str().unwrap(),
        "--class-names",
        "no-such-names",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("class names"), "{err}");
    assert!(!d.join("res/s.txt").exists());
}

// 23. The README's install line keeps Cargo.lock's versions; the tests use their own venv.
#[test]
fn item23_install_is_locked_and_python_tests_use_a_venv() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    for l in readme.lines().filter(|l| l.contains("cargo install")) {
        assert!(l.contains("--locked"), "{l}");
    }
    let script = std::fs::read_to_string(root.join("scripts/test.sh")).unwrap();
    assert!(
        !script.contains("python3 -m pip install"),
        "no install into the system Python"
    );
    // The Python tests run in a fresh venv under target/, against the installed wheel.
    assert!(script.contains("target/wheel-venv"));
}
