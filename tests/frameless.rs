//! Issue 46: camera motion from the boxes, and detections tracked without frames. A pan over a
//! ground with nothing to see is followed by the boxes to within a stated error of the true
//! homography; a frameless run (`--det FILE --size WxH`, or a `seqinfo.ini` whose image folder
//! is absent) gives exactly the rows of the same detections on blank frames (VCIL off: blank
//! frames describe nothing); bad frameless input is a clear error; over water, where the image
//! fails often, its measured frames are refit from the boxes too. Seeds 4601-4603 and 4621 were
//! used for nothing else.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use homview::synth::{Preset, SynthConfig};

/// A small synthetic sequence under `root` (its folder).
fn sequence(
    root: &Path,
    preset: Preset,
    seed: u64,
    frames: usize,
) -> (PathBuf, homview::synth::SynthSummary) {
    let cfg = SynthConfig::new(preset, seed, frames, 640, 360);
    let s = homview::synth::generate(&cfg, root).unwrap();
    (s.dir.clone(), s)
}

/// A copy of `seq` under `root/name` without its frames: the detections, the truth and
/// seqinfo.ini (frameless, since its image folder is absent).
fn bare_copy(seq: &Path, root: &Path, name: &str) -> PathBuf {
    let dst = root.join(name);
    for f in ["det", "gt"] {
        std::fs::create_dir_all(dst.join(f)).unwrap();
        let file = format!("{f}.txt");
        std::fs::copy(seq.join(f).join(&file), dst.join(f).join(&file)).unwrap();
    }
    std::fs::copy(seq.join("seqinfo.ini"), dst.join("seqinfo.ini")).unwrap();
    dst
}

/// A copy of `seq` under `root/name` with every frame a flat grey image (the detections, the
/// truth and seqinfo.ini kept).
fn blank_copy(seq: &Path, root: &Path, name: &str) -> PathBuf {
    let dst = bare_copy(seq, root, name);
    std::fs::create_dir_all(dst.join("img1")).unwrap();
    let grey = image::RgbImage::from_pixel(640, 360, image::Rgb([128, 128, 128]));
    for e in std::fs::read_dir(seq.join("img1")).unwrap() {
        let name = e.unwrap().file_name();
        grey.save(dst.join("img1").join(name)).unwrap();
    }
    dst
}

fn homview(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu"])
        .args(args)
        .output()
        .unwrap()
}

/// The library's offline run (`run::track_detections`, CPU twins) of `seq` on the detections
/// in `det` (a sequence of `frames` frames); its summary.
fn library_run(
    seq: &homview::io::Sequence,
    det: &Path,
    frames: u32,
    opts: &homview::track::TrackOptions,
) -> homview::run::TrackSummary {
    let det = homview::io::read_detections(det, Some(frames)).unwrap();
    homview::run::track_detections(
        &homview::gpu::CPU_TWINS,
        seq,
        det.rows,
        Vec::new(),
        opts,
        &mut |_, _| {},
    )
    .unwrap()
    .1
}

#[test]
fn a_pan_over_a_blank_ground_is_followed_by_the_boxes() {
    let root = common::tmpdir("frameless", "pan");
    let (dir, synth) = sequence(&root, Preset::Pan, 4601, 40);
    let seq = homview::io::Sequence::open(&dir).unwrap();
    let frameless = homview::io::Sequence::frameless("pan", &dir, 640, 360, seq.len());
    let opts = homview::track::TrackOptions::default();
    let summary = library_run(&frameless, &dir.join("det/det.txt"), 40, &opts);
    // Every frame after the first has its motion from the boxes.
    assert_eq!(summary.from_boxes, 39, "{summary:?}");
    assert_eq!(summary.fallbacks, 0);
    let truth = homview::io::mot::read_homography_txt(&dir.join("homography.txt")).unwrap();
    assert_eq!(truth.len(), 40);
    assert_eq!(synth.frames, 40);
    // Within 2 px on average over the image, every frame (the true pan moves the ground 3 to 6
    // px a frame here; the boxes' centres jitter by about a pixel).
    let errors: Vec<f64> = (1..40)
        .map(|t| summary.homographies[t].grid_error(&truth[t], 640.0, 360.0))
        .collect();
    let worst = errors.iter().cloned().fold(0.0, f64::max);
    let still = (1..40)
        .map(|t| homview::geometry::Homography::identity().grid_error(&truth[t], 640.0, 360.0))
        .fold(f64::INFINITY, f64::min);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!("grid error from the boxes: mean {mean:.2} px, worst {worst:.2} px; identity at least {still:.2} px");
    assert!(worst < 2.0, "grid errors {errors:?}");
    // ... and the identity (no camera motion) is further off than that on every frame.
    assert!(still > worst, "the camera barely moved: {still} px");
}

#[test]
fn a_frameless_run_gives_the_rows_of_the_same_detections_on_blank_frames() {
    let root = common::tmpdir("frameless", "equal");
    let (dir, _) = sequence(&root.join("src"), Preset::Jerky, 4602, 30);
    let blank = blank_copy(&dir, &root, "blank");
    // The same folder without its image folder: the ini's size.
    let nopix = root.join("nopix");
    std::fs::create_dir_all(&nopix).unwrap();
    for f in ["det", "gt"] {
        std::fs::create_dir_all(nopix.join(f)).unwrap();
        std::fs::copy(
            blank.join(f).join(format!("{f}.txt")),
            nopix.join(f).join(format!("{f}.txt")),
        )
        .unwrap();
    }
    std::fs::copy(blank.join("seqinfo.ini"), nopix.join("seqinfo.ini")).unwrap();
    let name = dir.file_name().unwrap().to_string_lossy().to_string();
    let out = |d: &str| root.join(d);
    let (b, n, s) = (out("out-blank"), out("out-nopix"), out("out-size"));
    let run = |args: &[&str]| {
        let o = homview(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr)
    };
    let bs = b.to_str().unwrap();
    run(&[
        "track",
        blank.to_str().unwrap(),
        "--out-dir",
        bs,
        "--no-vcil",
    ]);
    let log = run(&[
        "track",
        nopix.to_str().unwrap(),
        "--out-dir",
        n.to_str().unwrap(),
    ]);
    assert!(log.contains("29 from boxes"), "{log}");
    let det = nopix.join("det/det.txt");
    let det = det.to_str().unwrap();
    run(&[
        "track",
        "--det",
        det,
        "--size",
        "640x360",
        "--out-dir",
        s.to_str().unwrap(),
    ]);
    let rows = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    let on_blank = rows(b.join(format!("{name}.txt")));
    assert!(
        on_blank.lines().count() > 500,
        "{}",
        on_blank.lines().count()
    );
    // Named by its seqinfo.ini, as the blank copy.
    assert_eq!(rows(n.join(format!("{name}.txt"))), on_blank);
    // Named by the sequence folder of `<seq>/det/det.txt`.
    assert_eq!(rows(s.join("nopix.txt")), on_blank);
    // Online as well.
    let (bo, no) = (out("on-blank"), out("on-nopix"));
    run(&[
        "track",
        blank.to_str().unwrap(),
        "--out-dir",
        bo.to_str().unwrap(),
        "--no-vcil",
        "--online",
    ]);
    run(&[
        "track",
        nopix.to_str().unwrap(),
        "--out-dir",
        no.to_str().unwrap(),
        "--online",
    ]);
    assert_eq!(
        rows(no.join(format!("{name}.txt"))),
        rows(bo.join(format!("{name}.txt")))
    );
}

#[test]
fn frameless_input_that_cannot_be_tracked_is_a_clear_error() {
    let root = common::tmpdir("frameless", "errors");
    let det = common::write(
        &root.join("d.txt"),
        "1,-1,10,10,20,20,0.9\n2,-1,12,10,20,20,0.9\n",
    );
    let det = det.to_str().unwrap();
    let out = root.join("out");
    let out = out.to_str().unwrap();
    let fails = |args: &[&str], expected: &str| {
        let o = homview(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(expected), "{args:?}: {err}");
    };
    fails(
        &["track", "--det", det, "--size", "0x360", "--out-dir", out],
        "expected WIDTHxHEIGHT",
    );
    fails(
        &["track", "--det", det, "--size", "640", "--out-dir", out],
        "expected WIDTHxHEIGHT",
    );
    let seq = root.join("seq");
    let ini = common::write(
        &seq.join("seqinfo.ini"),
        "[Sequence]\nname=seq\nimDir=img1\nseqLength=2\n",
    );
    fails(
        &[
            "track",
            seq.to_str().unwrap(),
            "--det",
            det,
            "--size",
            "640x360",
            "--out-dir",
            out,
        ],
        "--size is for detections without frames",
    );
    // No image folder and no size: the ini is named, and what it lacks.
    fails(
        &[
            "track",
            seq.to_str().unwrap(),
            "--det",
            det,
            "--out-dir",
            out,
        ],
        "imWidth and imHeight",
    );
    assert!(ini.exists());
    let empty = common::write(&root.join("empty.txt"), "");
    fails(
        &[
            "track",
            "--det",
            empty.to_str().unwrap(),
            "--size",
            "640x360",
            "--out-dir",
            out,
        ],
        "no detections",
    );
    // Nothing was written for any of them.
    assert!(!Path::new(out).join("d.txt").exists());
}

/// Boxes that lie wholly outside the frame size given (here width and height swapped) are
/// tracked as given, but the user is told, with the count and the first frames (each once).
#[test]
fn detections_outside_the_frame_size_are_said() {
    let root = common::tmpdir("frameless", "outside");
    let det = common::write(
        &root.join("d.txt"),
        "1,-1,500,10,20,20,0.9\n1,-1,540,10,20,20,0.9\n2,-1,502,10,20,20,0.9\n\
         3,-1,10,10,20,20,0.9\n",
    );
    let out = root.join("out");
    let track = |size: &str| {
        let o = homview(&[
            "track",
            "--det",
            det.to_str().unwrap(),
            "--size",
            size,
            "--out-dir",
            out.to_str().unwrap(),
            "--force",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let swapped = track("360x640");
    assert!(
        swapped.contains("3 of 4 detections lie wholly outside the 360x640 frame (frames 1, 2)"),
        "{swapped}"
    );
    assert!(out.join("d.txt").exists());
    let right = track("640x360");
    assert!(!right.contains("wholly outside"), "{right}");
}

/// `homview fhe --tracked` writes the homographies as the tracker used them: on a sequence
/// without frames every one after the first from the boxes, named, equal to the library's run
/// and as close to the truth as the library test above asks; plain `homview fhe` there, and
/// `--tracked` without detections, are clear errors that write nothing.
#[test]
fn fhe_tracked_writes_the_motion_the_tracker_used_and_names_the_boxes_frames() {
    let root = common::tmpdir("frameless", "fhe");
    let (dir, _) = sequence(&root, Preset::Pan, 4602, 30);
    // The same sequence without its image folder: frameless from its seqinfo.ini.
    let bare = bare_copy(&dir, &root, "bare");
    let out = root.join("h.txt");
    let o = homview(&[
        "fhe",
        bare.to_str().unwrap(),
        "--tracked",
        "--out",
        out.to_str().unwrap(),
    ]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(said.contains("from the boxes 29, stand-ins 0"), "{said}");
    assert!(said.contains("from the boxes: frames 2-30"), "{said}");
    let written = homview::io::mot::read_homography_txt(&out).unwrap();
    // The library's run on the same detections gives the same motion.
    let seq = homview::io::Sequence::open(&bare).unwrap();
    assert!(seq.is_frameless());
    let summary = library_run(
        &seq,
        &bare.join("det/det.txt"),
        30,
        &homview::track::TrackOptions::default(),
    );
    assert_eq!(written.len(), 30);
    assert_eq!(summary.sources.len(), 30);
    let truth = homview::io::mot::read_homography_txt(&dir.join("homography.txt")).unwrap();
    for t in 1..30 {
        assert_eq!(
            summary.sources[t],
            Some(homview::fhe::Source::Boxes),
            "frame {t}"
        );
        let used = summary.homographies[t].normalized();
        assert!(
            written[t].grid_error(&used, 640.0, 360.0) < 1e-6,
            "frame {t}"
        );
        let error = written[t].grid_error(&truth[t], 640.0, 360.0);
        assert!(error < 2.0, "frame {}: {error:.2} px off the truth", t + 1);
    }
    // Plain `fhe` has no frames to look at; `--tracked` needs detections. Neither writes.
    let plain = root.join("plain.txt");
    let refused = |tracked: bool, expected: &str| {
        let mut args = vec![
            "fhe",
            bare.to_str().unwrap(),
            "--out",
            plain.to_str().unwrap(),
        ];
        if tracked {
            args.push("--tracked");
        }
        let o = homview(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expected), "{err}");
        assert!(!plain.exists());
    };
    refused(false, "--tracked");
    std::fs::remove_file(bare.join("det/det.txt")).unwrap();
    refused(true, "no det/det.txt");
}

/// Over open water the image's motion fails on many frames, so offline the camera path refits
/// and smooths every frame, the image's measured ones too (`every_frame`), and those come
/// closer to the truth than as measured (the camera path off). Seed 4621 is used for nothing
/// else (an orbit: 26 of its 60 frames take the boxes' motion).
#[test]
fn over_water_the_image_measured_frames_are_refit_too_and_come_closer_to_the_truth() {
    let root = common::tmpdir("frameless", "water");
    // (The pan of this seed lost the image on 5 frames only: below a tenth, nothing refit.)
    let mut cfg = SynthConfig::new(Preset::Orbit, 4621, 60, 640, 360);
    cfg.ground = homview::synth::Ground::Water;
    let s = homview::synth::generate(&cfg, &root).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let truth = homview::io::mot::read_homography_txt(&s.dir.join("homography.txt")).unwrap();
    let run = |camera_path: bool| {
        let mut opts = homview::track::TrackOptions::default();
        opts.tracker.camera_path = camera_path;
        library_run(&seq, &s.dir.join("det/det.txt"), 60, &opts)
    };
    let (with, without) = (run(true), run(false));
    let boxes = with
        .sources
        .iter()
        .flatten()
        .filter(|s| s.is_boxes())
        .count();
    assert!(boxes >= 6, "{boxes} of 60 frames from the boxes");
    assert!(with.camera_path.every_frame, "{:?}", with.camera_path);
    assert_eq!(with.camera_path.refit, 59);
    // The frames the image measured, and how far each run's motion there is from the truth.
    let measured: Vec<usize> = (1..60)
        .filter(|&t| {
            without.sources[t].is_some_and(|s| s.is_key() || s == homview::fhe::Source::Derived)
        })
        .collect();
    assert!(measured.len() >= 10, "{} measured frames", measured.len());
    let error = |h: &[homview::geometry::Homography]| {
        measured
            .iter()
            .map(|&t| h[t].normalized().grid_error(&truth[t], 640.0, 360.0))
            .sum::<f64>()
            / measured.len() as f64
    };
    let (refit, as_measured) = (error(&with.homographies), error(&without.homographies));
    assert!(
        refit < 0.8 * as_measured,
        "{as_measured:.3} px as measured, {refit:.3} px refit"
    );
}
