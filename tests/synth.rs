//! Synthetic sequences: complete folders, exact homographies, realistic density, determinism.

mod common;

use homview::geometry::Homography;
use homview::io;
use homview::synth::{self, Preset, SynthConfig};

fn read_homographies(path: &std::path::Path) -> Vec<Homography> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 10);
            assert_eq!(v[0] as usize, i + 1);
            Homography::from_row_major(&v[1..10].try_into().unwrap())
        })
        .collect()
}

#[test]
fn homography_txt_maps_ground_points_between_frames_on_every_preset() {
    let root = common::tmpdir("synth", "");
    for preset in Preset::ALL {
        let cfg = SynthConfig::new(preset, 7, 12, 320, 180);
        let s = synth::generate(&cfg, &root).unwrap();
        let homs = read_homographies(&s.dir.join("homography.txt"));
        assert_eq!(homs.len(), 12);
        assert_eq!(homs[0], Homography::identity());
        let mut worst = 0f64;
        for t in 1..homs.len() {
            let g0 = s.camera.ground_to_image(&s.poses[t - 1]);
            let g1 = s.camera.ground_to_image(&s.poses[t]);
            let inv = g0.inverse().unwrap();
            // Ground points under a grid of frame t-1 pixels.
            for gy in 0..6 {
                for gx in 0..8 {
                    let (u, v) = (20.0 + gx as f64 * 40.0, 10.0 + gy as f64 * 32.0);
                    let (x, y) = inv.apply(u, v).unwrap();
                    let p0 = g0.apply(x, y).unwrap();
                    let p1 = g1.apply(x, y).unwrap();
                    let q = homs[t].apply(p0.0, p0.1).unwrap();
                    worst = worst.max(((q.0 - p1.0).powi(2) + (q.1 - p1.1).powi(2)).sqrt());
                }
            }
        }
        assert!(worst < 0.01, "{preset:?}: worst error {worst} px");
        // The folder is a complete MOTChallenge sequence.
        let seq = io::Sequence::open(&s.dir).unwrap();
        assert_eq!((seq.width, seq.height, seq.len()), (320, 180, 12));
        assert!(seq.frames.iter().all(|f| f.exists()));
        let gt = io::read_gt(seq.gt_path.as_ref().unwrap(), Some(12)).unwrap();
        let det = io::read_detections(seq.det_path.as_ref().unwrap(), Some(12)).unwrap();
        assert!(!gt.rows.is_empty() && !det.rows.is_empty(), "{preset:?}");
        assert!(gt
            .rows
            .iter()
            .all(|g| g.visibility > 0.0 && g.visibility <= 1.0));
        assert!(gt
            .rows
            .iter()
            .all(|g| g.bbox.left >= 0.0 && g.bbox.right() <= 320.01));
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn generation_is_deterministic_and_detections_are_realistic() {
    let root = common::tmpdir("synth-det", "");
    let cfg = SynthConfig::new(Preset::Jerky, 3, 20, 640, 360);
    let a = synth::generate(&cfg, &root.join("a")).unwrap();
    let b = synth::generate(&cfg, &root.join("b")).unwrap();
    for f in [
        "gt/gt.txt",
        "det/det.txt",
        "homography.txt",
        "img1/000017.jpg",
    ] {
        assert_eq!(
            std::fs::read(a.dir.join(f)).unwrap(),
            std::fs::read(b.dir.join(f)).unwrap(),
            "{f} differs between two runs of one seed"
        );
    }
    let other = synth::generate(
        &SynthConfig::new(Preset::Jerky, 4, 20, 640, 360),
        &root.join("c"),
    )
    .unwrap();
    assert_ne!(
        std::fs::read(a.dir.join("gt/gt.txt")).unwrap(),
        std::fs::read(other.dir.join("gt/gt.txt")).unwrap()
    );
    let gt = io::read_gt(&a.dir.join("gt/gt.txt"), None).unwrap().rows;
    let det = io::read_detections(&a.dir.join("det/det.txt"), None)
        .unwrap()
        .rows;
    let low = det.iter().filter(|d| d.score < 0.5).count() as f64 / det.len() as f64;
    assert!(
        low > 0.08 && low < 0.6,
        "share of low-score detections {low}"
    );
    // Some GT boxes are missed, some detections are false positives (match no GT box).
    let mut matched = 0;
    let mut false_pos = 0;
    for d in &det {
        let best = gt
            .iter()
            .filter(|g| g.frame == d.frame)
            .map(|g| g.bbox.iou(&d.bbox))
            .fold(0.0f64, f64::max);
        if best > 0.5 {
            matched += 1;
        } else if best < 0.1 {
            false_pos += 1;
        }
    }
    assert!(matched < gt.len(), "every GT box was detected: no misses");
    assert!(false_pos > 0, "no false positives");
    assert!(gt.iter().any(|g| g.visibility < 0.7), "no occlusion at all");
    let per_frame = gt.len() as f64 / 20.0;
    assert!(
        per_frame > 10.0,
        "too sparse: {per_frame} objects per frame at 640x360"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Issue 42: the weak detector has the statistics of real ones (recall and precision with no
/// threshold 0.25-0.49 / 0.2-0.48, a hit's IoU about 0.7, false boxes that recur, true and
/// false scores overlapping), as `homview detstats` measures them; the standard detector does
/// not. Seed 502 was used for nothing else.
#[test]
fn the_weak_detector_looks_like_a_real_one_to_detstats() {
    let root = common::tmpdir("synth-weak", "");
    let mut cfg = SynthConfig::new(Preset::Pan, 502, 45, 960, 540);
    cfg.weak_detector = true;
    let weak = synth::generate(&cfg, &root).unwrap();
    assert!(
        weak.dir.ends_with("pan-s502-weak"),
        "{}",
        weak.dir.display()
    );
    cfg.weak_detector = false;
    let standard = synth::generate(&cfg, &root).unwrap();
    let stats = |dir: &std::path::Path| detstats(&[dir.to_path_buf()], &root.join("stats.json"));
    let w = stats(&weak.dir);
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let every = &w["by_threshold"][0];
    assert!((0.22..0.5).contains(&f(&every["recall"])), "{w}");
    assert!((0.15..0.48).contains(&f(&every["precision"])), "{w}");
    assert!((0.62..0.78).contains(&f(&w["mean_hit_iou"])), "{w}");
    assert!(f(&w["false_recurring"]) > 0.2, "{w}");
    assert!(f(&w["false_near_truth"]) > 0.1, "{w}");
    // Scores overlap: false boxes score lower on average, but not far lower.
    let (t, fa) = (f(&w["mean_score_true"]), f(&w["mean_score_false"]));
    assert!(t > fa && t - fa < 0.3, "{w}");
    // Precision rises with the threshold.
    let p: Vec<f64> = (0..4)
        .map(|k| f(&w["by_threshold"][k]["precision"]))
        .collect();
    assert!(p.windows(2).all(|x| x[1] > x[0]), "{p:?}");
    let s = stats(&standard.dir);
    assert!(f(&s["by_threshold"][0]["precision"]) > 0.85, "{s}");
    assert!(f(&s["by_threshold"][0]["recall"]) > 0.7, "{s}");
}

/// Issue 42: the weak detector with ranked scores has SSDLite-on-tiles' statistics as the
/// issue gives them (recall / precision about 0.49 / 0.20 at a score of 0.1, 0.34 / 0.52 at
/// 0.5, 0.26 / 0.65 at 0.7; 41-74% of false boxes recurring, 25-65% near a true object), as
/// `homview detstats` measures them (thresholds 0, 0.3, 0.5, 0.7) over two 60-frame
/// sequences (seed 503, used for nothing else; the tolerances allow for so few frames).
#[test]
fn the_ranked_weak_detector_looks_like_ssdlite_on_tiles_to_detstats() {
    let root = common::tmpdir("synth-weakr", "");
    let mut dirs = Vec::new();
    for preset in [Preset::Turn, Preset::Pan] {
        let mut cfg = SynthConfig::new(preset, 503, 60, 960, 540);
        cfg.weak_detector = true;
        cfg.weak_scores = homview::synth::WeakScores::Ranked;
        let seq = synth::generate(&cfg, &root).unwrap();
        assert!(
            seq.dir.to_string_lossy().ends_with("-s503-weakr"),
            "{}",
            seq.dir.display()
        );
        dirs.push(seq.dir);
    }
    let w = detstats(&dirs, &root.join("stats.json"));
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let at = |k: usize| {
        let b = &w["by_threshold"][k];
        (f(&b["recall"]), f(&b["precision"]))
    };
    let ((r0, p0), (r5, p5), (r7, p7)) = (at(0), at(2), at(3));
    assert!(
        (0.35..0.58).contains(&r0) && (0.12..0.28).contains(&p0),
        "{w}"
    );
    assert!(
        (0.25..0.42).contains(&r5) && (0.4..0.62).contains(&p5),
        "{w}"
    );
    assert!(
        (0.18..0.33).contains(&r7) && (0.57..0.8).contains(&p7),
        "{w}"
    );
    // Its confident boxes keep more of what it finds than the flat scores' do (0.41 there).
    assert!(r7 / r0 > 0.48, "{w}");
    assert!((0.25..0.74).contains(&f(&w["false_recurring"])), "{w}");
    assert!((0.2..0.65).contains(&f(&w["false_near_truth"])), "{w}");
    // Unlike the flat scores, the false boxes score far below the true ones on average.
    assert!(
        f(&w["mean_score_true"]) - f(&w["mean_score_false"]) > 0.25,
        "{w}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Issue 42: a weak detector whose errors persist (`weak_persist`) repeats itself as real ones
/// do: a true object found in one frame is found again in the next far more often than when
/// every frame is drawn afresh, and its false boxes recur more, while each frame's recall,
/// precision and looseness stay what they were (seed 504, used for nothing else).
#[test]
fn a_persistent_weak_detector_repeats_itself_with_the_same_recall() {
    let root = common::tmpdir("synth-weakp", "");
    let stats = |persist: f64| {
        let suffix = if persist > 0.0 {
            "-weak-persist15"
        } else {
            "-weak"
        };
        weak_stats(&root, [Preset::Turn, Preset::Pan], 504, suffix, |cfg| {
            cfg.weak_persist = persist
        })
    };
    let (fresh, persistent) = (stats(0.0), stats(15.0));
    let f = |w: &serde_json::Value, k: &str| w[k].as_f64().unwrap();
    let recall = |w: &serde_json::Value| w["by_threshold"][0]["recall"].as_f64().unwrap();
    assert!(
        f(&persistent, "true_found_again") > f(&fresh, "true_found_again") + 0.15,
        "{fresh} {persistent}"
    );
    assert!(
        f(&persistent, "false_recurring") > f(&fresh, "false_recurring") + 0.05,
        "{fresh} {persistent}"
    );
    assert!(
        (recall(&persistent) - recall(&fresh)).abs() < 0.05,
        "{fresh} {persistent}"
    );
    assert!(
        (f(&persistent, "mean_hit_iou") - f(&fresh, "mean_hit_iou")).abs() < 0.02,
        "{fresh} {persistent}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Issue 42: `weak_loose` widens the weak detector's box errors towards a real detector's loose
/// boxes: a lower mean IoU of a hit and more false boxes near a true object (its near misses),
/// on the walking street (seed 505, used for nothing else).
#[test]
fn a_looser_weak_detector_misses_more_true_objects_by_a_little() {
    let root = common::tmpdir("synth-weakloose", "");
    let stats = |loose: f64| {
        let suffix = if loose == 1.0 {
            "-weak-persist15".to_string()
        } else {
            format!("-weak-persist15-loose{loose}")
        };
        weak_stats(&root, [Preset::Walk, Preset::Walk], 505, &suffix, |cfg| {
            cfg.weak_persist = 15.0;
            cfg.weak_loose = loose;
        })
    };
    let (own, loose) = (stats(1.0), stats(2.5));
    let f = |w: &serde_json::Value, k: &str| w[k].as_f64().unwrap();
    assert!(
        f(&loose, "mean_hit_iou") < f(&own, "mean_hit_iou") - 0.04,
        "{own} {loose}"
    );
    assert!(
        f(&loose, "false_near_truth") > f(&own, "false_near_truth") + 0.03,
        "{own} {loose}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// A weak detector with shifted copies (`weak_shifted`) has more of its false boxes near a true
/// object (IoU 0.3-0.5 with it: the benchmark's real detectors 25-65%), its recall and the fit
/// of its hits unchanged (seed 511, used for nothing else).
#[test]
fn shifted_copies_put_false_boxes_near_true_objects() {
    let root = common::tmpdir("synth-weakps", "");
    let stats = |shifted: f64| {
        let suffix = if shifted > 0.0 {
            "-persist15-shift0.5"
        } else {
            "-persist15"
        };
        weak_stats(&root, [Preset::Jerky, Preset::Orbit], 511, suffix, |cfg| {
            cfg.weak_persist = 15.0;
            cfg.weak_shifted = shifted;
        })
    };
    let (plain, shifted) = (stats(0.0), stats(0.5));
    let f = |w: &serde_json::Value, k: &str| w[k].as_f64().unwrap();
    let recall = |w: &serde_json::Value| w["by_threshold"][0]["recall"].as_f64().unwrap();
    assert!(
        f(&shifted, "false_near_truth") > f(&plain, "false_near_truth") + 0.04,
        "{plain} {shifted}"
    );
    // The tracker's measure of shifted copies, as detstats reports it: above the share that
    // turns `track.birth_overlap_weak` on with the copies, below it without; both nest boxes.
    let gate = homview::track::duplicates::NEIGHBOUR_SHARE;
    assert!(
        f(&shifted, "shifted_neighbours") > gate && f(&plain, "shifted_neighbours") < gate,
        "{plain} {shifted}"
    );
    assert!(f(&plain, "nested") > homview::track::duplicates::DUPLICATE_SHARE);
    assert!(
        (recall(&shifted) - recall(&plain)).abs() < 0.05,
        "{plain} {shifted}"
    );
    assert!(
        (f(&shifted, "mean_hit_iou") - f(&plain, "mean_hit_iou")).abs() < 0.02,
        "{plain} {shifted}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// `homview detstats` over two weak-detector sequences (60 frames, 960 x 540) of `presets` and
/// `seed`, made under `root` with `configure`'s settings; each folder's name must end with
/// `suffix`.
fn weak_stats(
    root: &std::path::Path,
    presets: [Preset; 2],
    seed: u64,
    suffix: &str,
    configure: impl Fn(&mut SynthConfig),
) -> serde_json::Value {
    let mut dirs = Vec::new();
    for preset in presets {
        let mut cfg = SynthConfig::new(preset, seed, 60, 960, 540);
        cfg.weak_detector = true;
        configure(&mut cfg);
        let seq = synth::generate(&cfg, root).unwrap();
        assert!(
            seq.dir.to_string_lossy().ends_with(suffix),
            "{}",
            seq.dir.display()
        );
        dirs.push(seq.dir);
    }
    detstats(&dirs, &root.join("stats.json"))
}

/// `homview detstats DIRS... --json JSON` run, checked and read back.
fn detstats(dirs: &[std::path::PathBuf], json: &std::path::Path) -> serde_json::Value {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .arg("detstats")
        .args(dirs)
        .arg("--json")
        .arg(json)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("recall / precision"));
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}
