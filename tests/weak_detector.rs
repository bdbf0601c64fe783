//! Issue 42: with a weak detector (`synth --weak-detector`), the offline decision per whole
//! track (`track.min_track_hits`) removes false tracks and keeps every track that follows an
//! object for ten frames or more, and by default (`track.min_track_hits_weak`) a detector
//! measured to make duplicates has its thin tracks left out; duplicate suppression (`track.duplicates`) leaves the
//! part-and-whole pairs out, and by default only where the detector is measured to make them.
//! Births are calibrated to the detector (`track.birth = "auto"`): raised for a weak one,
//! unchanged for a clean one; a flickering false box is never reported online. Shifted copies
//! beside the objects start no tracks where the detector is measured to make them
//! (`track.birth_overlap_weak`), and tracks without a confident detection are left out when asked
//! (`track.confirm_score_weak`). Seeds 503-510 were used for nothing else.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use homview::geometry::BoxLTWH;

/// A weak detector's synthetic sequence (`synth --weak-detector`), 640 x 360, under `root`.
fn weak_sequence(root: &Path, preset: homview::synth::Preset, seed: u64, frames: usize) -> PathBuf {
    let mut cfg = homview::synth::SynthConfig::new(preset, seed, frames, 640, 360);
    cfg.weak_detector = true;
    homview::synth::generate(&cfg, root).unwrap().dir
}

/// The true boxes of a sequence folder.
fn truth(seq: &Path) -> Vec<homview::io::GtBox> {
    homview::io::read_gt(&seq.join("gt/gt.txt"), None)
        .unwrap()
        .rows
}

fn track(seq: &Path, out: &Path, sets: &[&str]) -> Vec<homview::TrackRow> {
    track_with(seq, out, sets, &[])
}

fn track_with(seq: &Path, out: &Path, sets: &[&str], args: &[&str]) -> Vec<homview::TrackRow> {
    let mut c = Command::new(env!("CARGO_BIN_EXE_homview"));
    c.args(["--backend", "cpu", "track"])
        .arg(seq)
        .arg("--out-dir")
        .arg(out)
        .arg("--force")
        .args(args);
    for s in sets {
        c.args(["--set", s]);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = seq.file_name().unwrap().to_string_lossy();
    homview::io::read_results(&out.join(format!("{name}.txt")), None)
        .unwrap()
        .rows
}

/// Per track id: (rows, rows at IoU 0.5 or more with a true box of their frame).
fn truthfulness(
    rows: &[homview::TrackRow],
    gt: &[homview::io::GtBox],
) -> HashMap<u32, (usize, usize)> {
    let mut by_frame: HashMap<u32, Vec<BoxLTWH>> = HashMap::new();
    for g in gt {
        by_frame.entry(g.frame).or_default().push(g.bbox);
    }
    let mut out: HashMap<u32, (usize, usize)> = HashMap::new();
    for r in rows {
        let hit = by_frame
            .get(&r.frame)
            .is_some_and(|gs| gs.iter().any(|g| homview::eval::box_iou(&r.bbox, g) >= 0.5));
        let e = out.entry(r.id).or_default();
        e.0 += 1;
        e.1 += hit as usize;
    }
    out
}

/// Checks what a decision per whole track did, from each track's (rows, true rows) before and
/// after it: at least five tracks went, those that stay are the same rows as before (it only
/// removes), and most of the rows that went were false. The ids that went.
fn removed_mostly_false(
    before: &HashMap<u32, (usize, usize)>,
    after: &HashMap<u32, (usize, usize)>,
) -> Vec<u32> {
    let removed: Vec<u32> = before
        .keys()
        .copied()
        .filter(|i| !after.contains_key(i))
        .collect();
    assert!(removed.len() >= 5, "{} tracks removed", removed.len());
    for (id, counts) in after {
        assert_eq!(before.get(id), Some(counts), "track {id} changed");
    }
    let (rows, true_rows) = removed
        .iter()
        .map(|i| before[i])
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    assert!(
        true_rows * 2 < rows,
        "{true_rows} of {rows} removed rows were true"
    );
    removed
}

#[test]
fn the_offline_decision_removes_false_tracks_and_keeps_every_true_one_of_ten_frames() {
    let root = common::tmpdir("weak", "decision");
    let seq = weak_sequence(&root, homview::synth::Preset::Pan, 503, 60);
    let gt = truth(&seq);
    let all = track(
        &seq,
        &root.join("all"),
        &["min_track_hits=0", "min_track_hits_weak=0"],
    );
    let decided = track(&seq, &root.join("decided"), &["min_track_hits=3"]);
    let before = truthfulness(&all, &gt);
    let removed = removed_mostly_false(&before, &truthfulness(&decided, &gt));
    // Nothing that followed an object for ten frames went.
    for i in &removed {
        assert!(
            before[i].1 < 10,
            "track {i} followed an object for {} frames",
            before[i].1
        );
    }
}

/// By default a detector measured to make duplicates has its whole tracks matched fewer than
/// `min_track_hits_weak` times left out offline (mostly false ones, the others unchanged); a
/// clean detector's tracks all stay.
#[test]
fn a_detector_measured_to_make_duplicates_has_its_thin_tracks_left_out_offline() {
    let root = common::tmpdir("weak", "thin");
    let seq = weak_sequence(&root, homview::synth::Preset::Turn, 504, 60);
    let gt = truth(&seq);
    let kept = track(&seq, &root.join("kept"), &["min_track_hits_weak=0"]);
    let default = track(&seq, &root.join("default"), &[]);
    removed_mostly_false(&truthfulness(&kept, &gt), &truthfulness(&default, &gt));
    // A clean detector (the standard simulated one): every track stays.
    let clean = homview::synth::generate(
        &homview::synth::SynthConfig::new(homview::synth::Preset::Turn, 504, 60, 640, 360),
        &root.join("clean"),
    )
    .unwrap()
    .dir;
    assert_eq!(
        track(&clean, &root.join("c0"), &["min_track_hits_weak=0"]),
        track(&clean, &root.join("c8"), &[])
    );
}

#[test]
fn duplicates_of_one_object_start_no_second_track() {
    let root = common::tmpdir("weak", "duplicates");
    let seq = weak_sequence(&root, homview::synth::Preset::Hover, 504, 40);
    let gt = truth(&seq);
    // Whole tracks all kept, so that only the duplicates differ (a detector measured to make
    // them also has its thin tracks left out by default: `min_track_hits_weak`).
    let keep = "min_track_hits_weak=0";
    let plain = track(&seq, &root.join("plain"), &["duplicates=\"off\"", keep]);
    let merged = track(&seq, &root.join("merged"), &["duplicates=\"on\"", keep]);
    // The default measures the detector and finds it makes duplicates: as `on` after its
    // first 500 boxes (here within the first frames), so nearly the same rows.
    let auto = track(&seq, &root.join("auto"), &[keep]);
    assert_ne!(auto, plain);
    // Rows that are no true box's (at IoU 0.5) drop (here by 4%); true rows stay within 3%.
    let count = |rows: &[homview::TrackRow]| {
        truthfulness(rows, &gt)
            .values()
            .fold((0, 0), |a, b| (a.0 + b.0 - b.1, a.1 + b.1))
    };
    let ((false_plain, true_plain), (false_merged, true_merged)) = (count(&plain), count(&merged));
    assert!(
        (false_merged as f64) < 0.98 * false_plain as f64,
        "false rows {false_plain} -> {false_merged}"
    );
    assert!(
        (true_merged as f64) > 0.97 * true_plain as f64,
        "true rows {true_plain} -> {true_merged}"
    );
}

#[test]
fn duplicates_are_left_out_only_where_the_detector_is_measured_to_make_them() {
    // A standard detector nests boxes for about 1% of its boxes: the default measures that
    // and changes nothing (the rows of `off`, byte for byte).
    let root = common::tmpdir("weak", "auto");
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Turn, 505, 40, 640, 360);
    let seq = homview::synth::generate(&cfg, &root).unwrap().dir;
    let auto = track(&seq, &root.join("auto"), &[]);
    let off = track(&seq, &root.join("off"), &["duplicates=\"off\""]);
    let on = track(&seq, &root.join("on"), &["duplicates=\"on\""]);
    assert_eq!(auto, off);
    assert!(!auto.is_empty());
    // (`on` may or may not differ on so clean a detector; it is a valid setting.)
    let _ = on;
}

/// (false rows, true rows) of a run: rows at IoU 0.5 or more with a true box of their frame
/// are true.
fn false_and_true(rows: &[homview::TrackRow], gt: &[homview::io::GtBox]) -> (usize, usize) {
    truthfulness(rows, gt)
        .values()
        .fold((0, 0), |a, b| (a.0 + b.0 - b.1, a.1 + b.1))
}

#[test]
fn births_calibrated_to_a_weak_detector_rise_and_a_clean_detector_keeps_the_fixed_rows() {
    let root = common::tmpdir("weak", "birth");
    let weak = weak_sequence(&root.join("weak"), homview::synth::Preset::Pan, 506, 150);
    let gt = truth(&weak);
    for mode in [&[][..], &["--online"][..]] {
        let auto = track_with(&weak, &root.join("auto"), &[], mode);
        let fixed = track_with(&weak, &root.join("fixed"), &["birth=\"fixed\""], mode);
        let ((false_auto, true_auto), (false_fixed, true_fixed)) =
            (false_and_true(&auto, &gt), false_and_true(&fixed, &gt));
        // Fewer false rows by a tenth at least; the true rows within 5%.
        assert!(
            (false_auto as f64) < 0.9 * false_fixed as f64,
            "{mode:?}: false rows {false_fixed} -> {false_auto}"
        );
        assert!(
            (true_auto as f64) > 0.95 * true_fixed as f64,
            "{mode:?}: true rows {true_fixed} -> {true_auto}"
        );
    }
    // A clean detector: its confirmed tracks are mostly real, the threshold stays where it was
    // and the rows are those of the fixed threshold, byte for byte.
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Orbit, 507, 90, 640, 360);
    let clean = homview::synth::generate(&cfg, &root.join("clean"))
        .unwrap()
        .dir;
    for mode in [&[][..], &["--online"][..]] {
        let auto = track_with(&clean, &root.join("auto"), &[], mode);
        let fixed = track_with(&clean, &root.join("fixed"), &["birth=\"fixed\""], mode);
        assert!(!auto.is_empty());
        assert_eq!(auto, fixed, "{mode:?}");
    }
}

#[test]
fn a_flickering_false_box_on_static_clutter_is_never_reported_online() {
    // A hovering camera over a weak detector's scene, and one more false box: confident (0.9),
    // on the same spot of the ground, there every other frame from the second on.
    let root = common::tmpdir("weak", "flicker");
    let seq = weak_sequence(&root, homview::synth::Preset::Hover, 508, 60);
    let det = seq.join("det/det.txt");
    let mut text = std::fs::read_to_string(&det).unwrap();
    let flicker = BoxLTWH {
        left: 300.0,
        top: 200.0,
        width: 30.0,
        height: 24.0,
    };
    for frame in (2..=60).step_by(2) {
        text.push_str(&format!("{frame},-1,300,200,30,24,0.9,1,-1,-1\n"));
    }
    std::fs::write(&det, text).unwrap();
    let rows = track_with(&seq, &root.join("out"), &[], &["--online"]);
    assert!(!rows.is_empty());
    let on_it: Vec<_> = rows
        .iter()
        .filter(|r| homview::eval::box_iou(&r.bbox, &flicker) >= 0.5)
        .collect();
    // Every track reported there must be a true object's (a box of the truth there too).
    let gt = truth(&seq);
    for r in on_it {
        assert!(
            gt.iter()
                .any(|g| g.frame == r.frame && homview::eval::box_iou(&r.bbox, &g.bbox) >= 0.3),
            "frame {}: track {} reported on the flickering box",
            r.frame,
            r.id
        );
    }
}

/// A weak detector with shifted copies beside its objects (`synth --weak-shifted`, seed 509,
/// used for nothing else) is measured to make them, and the copies beside matched boxes start
/// no tracks (`track.birth_overlap_weak`): the false rows fall by a tenth, more than twice as
/// many as the true rows, in both modes; the same detector without copies keeps the rows of the rule turned off, byte for byte.
#[test]
fn shifted_copies_beside_matched_boxes_start_no_tracks() {
    let root = common::tmpdir("weak", "shifted");
    let mut cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Pan, 509, 90, 640, 360);
    cfg.weak_detector = true;
    cfg.weak_persist = 15.0;
    cfg.weak_shifted = 0.5;
    let shifted = homview::synth::generate(&cfg, &root.join("shifted"))
        .unwrap()
        .dir;
    let gt = truth(&shifted);
    for mode in [&[][..], &["--online"][..]] {
        let on = track_with(&shifted, &root.join("on"), &[], mode);
        let off = track_with(&shifted, &root.join("off"), &["birth_overlap_weak=0"], mode);
        let ((false_on, true_on), (false_off, true_off)) =
            (false_and_true(&on, &gt), false_and_true(&off, &gt));
        // False rows fall by a tenth at least, more than twice as many as the true rows.
        let fell = |on: usize, off: usize| off as f64 - on as f64;
        let (false_fell, true_fell) = (fell(false_on, false_off), fell(true_on, true_off));
        assert!(
            false_fell > 0.1 * false_off as f64 && false_fell > 2.0 * true_fell,
            "{mode:?}: false rows {false_off} -> {false_on}, true rows {true_off} -> {true_on}"
        );
    }
    // Offline the detector is measured before the first frame, so the copies beside the
    // objects of frame 1 (where every object is new) start no tracks either; online the
    // measurement needs the first frames' boxes, so frame 1's births are those of the rule off,
    // and the copies' tracks among them are swept once it is known: fewer of frame 1's tracks
    // go on past frame 10.
    let from_frame_1 = |rows: &[homview::TrackRow], past: u32| {
        let mut span: HashMap<u32, (u32, u32)> = HashMap::new();
        for r in rows {
            let s = span.entry(r.id).or_insert((r.frame, r.frame));
            *s = (s.0.min(r.frame), s.1.max(r.frame));
        }
        span.values().filter(|s| s.0 == 1 && s.1 > past).count()
    };
    let on = track(&shifted, &root.join("on"), &[]);
    let off = track(&shifted, &root.join("off"), &["birth_overlap_weak=0"]);
    let (with, without) = (from_frame_1(&on, 0), from_frame_1(&off, 0));
    assert!(
        with < without,
        "offline, tracks from frame 1: {without} -> {with}"
    );
    let on = track_with(&shifted, &root.join("on"), &[], &["--online"]);
    let off = track_with(
        &shifted,
        &root.join("off"),
        &["birth_overlap_weak=0"],
        &["--online"],
    );
    assert_eq!(from_frame_1(&on, 0), from_frame_1(&off, 0));
    let (with, without) = (from_frame_1(&on, 10), from_frame_1(&off, 10));
    assert!(with < without, "online, past frame 10: {without} -> {with}");
    cfg.weak_shifted = 0.0;
    let plain = homview::synth::generate(&cfg, &root.join("plain"))
        .unwrap()
        .dir;
    for mode in [&[][..], &["--online"][..]] {
        let on = track_with(&plain, &root.join("on"), &[], mode);
        let off = track_with(&plain, &root.join("off"), &["birth_overlap_weak=0"], mode);
        assert!(!on.is_empty());
        assert_eq!(on, off, "{mode:?}");
    }
}

/// Offline, `track.confirm_score_weak` leaves out the whole tracks of a weak detector none of
/// whose detections reached the score: every track kept has one that did, and some went.
#[test]
fn tracks_without_a_confident_detection_are_left_out_offline_when_asked() {
    let root = common::tmpdir("weak", "confirm");
    let seq = weak_sequence(&root, homview::synth::Preset::Turn, 510, 60);
    let all = track(&seq, &root.join("all"), &[]);
    let confirmed = track(&seq, &root.join("confirmed"), &["confirm_score_weak=0.8"]);
    let best = |rows: &[homview::TrackRow]| {
        let mut m: HashMap<u32, f32> = HashMap::new();
        for r in rows {
            let e = m.entry(r.id).or_default();
            *e = e.max(r.score);
        }
        m
    };
    let (before, after) = (best(&all), best(&confirmed));
    assert!(
        after.len() < before.len(),
        "{} -> {}",
        before.len(),
        after.len()
    );
    assert!(!after.is_empty());
    assert!(after.values().all(|&s| s >= 0.8), "{after:?}");
}
