//! The tracker: configuration, the sequence runner against ground truth (HMF must beat plain
//! IoU when the camera moves), and the embedding API.

mod common;

use homview::eval::{evaluate_sequence, Protocol};
use homview::gpu::Compute;
use homview::run::{track_sequence, Tracker};
use homview::synth::{self, Preset, SynthConfig};
use homview::track::{TrackOptions, TrackerConfig};
use homview::Config;

fn compute() -> Compute {
    match common::gpu() {
        Some(c) => Compute::Gpu(c),
        None => Compute::Cpu,
    }
}

#[test]
fn config_from_toml_and_overrides() {
    let dir = common::tmpdir("cfg", "");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.toml");
    std::fs::write(
        &p,
        "[track]\nhigh_score = 0.7\nlost_buffer = 12\n[fhe]\nh = 7\n",
    )
    .unwrap();
    let c = Config::from_toml_file(&p).unwrap();
    assert_eq!(
        (c.track.high_score, c.track.lost_buffer, c.fhe.h),
        (0.7, 12, 7)
    );
    assert_eq!(
        c.track.low_score,
        TrackerConfig::default().low_score,
        "unset fields keep defaults"
    );
    let o = c
        .with_overrides(&["track.match_high=0.25".into(), "hmf=false".into()])
        .unwrap();
    assert_eq!(
        (o.track.match_high, o.track.hmf, o.track.high_score),
        (0.25, false, 0.7)
    );
    let err = c.with_overrides(&["nonsense=1".into()]).unwrap_err();
    assert!(err.to_string().contains("nonsense"), "{err}");
    assert!(c.with_overrides(&["high_score".into()]).is_err());
    std::fs::write(&p, "[track]\nhigh_scor = 0.7\n").unwrap();
    let err = Config::from_toml_file(&p).unwrap_err().to_string();
    assert!(err.contains("high_scor") && err.contains("t.toml"), "{err}");
}

#[test]
fn hmf_beats_plain_iou_when_the_camera_moves() {
    let compute = compute();
    let root = common::tmpdir("track", "");
    let s = synth::generate(&SynthConfig::new(Preset::Jerky, 5, 60, 640, 360), &root).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let gt = homview::io::read_gt(&s.dir.join("gt/gt.txt"), None)
        .unwrap()
        .rows;
    let score = |opts: &TrackOptions| {
        let (rows, sum) = track_sequence(&compute, &seq, opts, &mut |_, _| {}).unwrap();
        assert_eq!(sum.frames, 60);
        assert!(rows
            .iter()
            .all(|r| r.frame >= 1 && r.frame <= 60 && r.id >= 1));
        evaluate_sequence("jerky", &gt, &rows, 60, Protocol::Default)
            .unwrap()
            .stats
            .summary()
    };
    let full = score(&TrackOptions::default());
    let mut plain = TrackOptions::default();
    plain.tracker.hmf = false;
    plain.tracker.vcil = false;
    let base = score(&plain);
    eprintln!(
        "HMF: HOTA {:.3} IDSW {} | plain IoU: HOTA {:.3} IDSW {}",
        full.hota, full.idsw, base.hota, base.idsw
    );
    assert!(
        full.hota > base.hota + 0.1,
        "HMF {:.3} vs plain IoU {:.3}",
        full.hota,
        base.hota
    );
    assert!(full.idsw < base.idsw);
    // At 640x360 many objects are too small for the simulated detector: recall bounds MOTA.
    assert!(full.hota > 0.45 && full.mota > 0.45, "{full:?}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn embedding_api_keeps_identities_across_frames() {
    let compute = compute();
    let root = common::tmpdir("embed", "");
    let s = synth::generate(&SynthConfig::new(Preset::Pan, 6, 20, 480, 270), &root).unwrap();
    let dets = homview::io::read_detections(&s.dir.join("det/det.txt"), None)
        .unwrap()
        .rows;
    let mut tracker = Tracker::new(&compute, TrackerConfig::default(), 480, 270);
    let mut ids_per_frame = Vec::new();
    for f in 1..=20u32 {
        let img = image::open(s.dir.join(format!("img1/{f:06}.jpg")))
            .unwrap()
            .to_rgba8();
        let these: Vec<_> = dets.iter().filter(|d| d.frame == f).copied().collect();
        let tracks = tracker.step(img.as_raw(), &these).unwrap();
        ids_per_frame.push(
            tracks
                .iter()
                .map(|t| t.id)
                .collect::<std::collections::BTreeSet<_>>(),
        );
    }
    // Most identities of frame 10 are still there at frame 11.
    let kept = ids_per_frame[9].intersection(&ids_per_frame[10]).count();
    assert!(
        ids_per_frame[9].len() > 5 && kept * 10 >= ids_per_frame[9].len() * 7,
        "{kept} of {}",
        ids_per_frame[9].len()
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn gap_interpolation_follows_the_object_not_the_camera() {
    use homview::detection::TrackRow;
    use homview::geometry::BoxLTWH;
    use homview::geometry::Homography;
    use homview::run::gaps::interpolate_gaps;
    // The camera pans 10 px per frame to the left: image content moves +10 px in x per frame.
    // The object stands still on the ground, so in the image it moves with the content.
    let pan = Homography::from_row_major(&[1.0, 0.0, 10.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let to_prev = vec![pan; 40];
    let row = |frame: u32, left: f64| TrackRow {
        frame,
        id: 7,
        bbox: BoxLTWH {
            left,
            top: 50.0,
            width: 20.0,
            height: 30.0,
        },
        score: 0.9,
        class: 4,
    };
    // Seen at frames 1 and 6 (x = 100 and 150); missing 2..5.
    let rows = vec![row(1, 100.0), row(6, 150.0), row(30, 200.0)];
    let out = interpolate_gaps(rows, &to_prev, 20, false, 640.0, 480.0);
    let filled: Vec<_> = out.iter().filter(|r| r.frame > 1 && r.frame < 6).collect();
    assert_eq!(filled.len(), 4);
    for r in &filled {
        let want = 100.0 + 10.0 * (r.frame - 1) as f64;
        assert!(
            (r.bbox.left - want).abs() < 1e-6,
            "frame {}: {} vs {want}",
            r.frame,
            r.bbox.left
        );
        assert!((r.bbox.width - 20.0).abs() < 1e-9);
    }
    // The 24-frame gap is longer than 20: not filled.
    assert!(!out.iter().any(|r| r.frame > 6 && r.frame < 30));
    // Boxes whose centre would leave the frame are not added.
    let rows = vec![row(1, 600.0), row(6, 650.0)];
    let out = interpolate_gaps(rows, &to_prev, 20, false, 640.0, 480.0);
    let added: Vec<u32> = out
        .iter()
        .filter(|r| r.frame > 1 && r.frame < 6)
        .map(|r| r.frame)
        .collect();
    assert_eq!(
        added,
        vec![2, 3],
        "centres at 620 and 630 are in the 640-wide frame, 640 and 650 are not"
    );
}

#[test]
fn the_live_tracker_refuses_bad_input_with_an_error() {
    use homview::geometry::BoxLTWH;
    use homview::Detection;
    let compute = Compute::Cpu;
    let mut tracker = Tracker::new(&compute, TrackerConfig::default(), 64, 48);
    let d = |left: f64, score: f32| Detection {
        frame: 1,
        bbox: BoxLTWH {
            left,
            top: 5.0,
            width: 10.0,
            height: 10.0,
        },
        score,
        class: 1,
    };
    let short = vec![0u8; 64 * 48 * 4 - 4];
    let err = tracker
        .step(&short, &[d(5.0, 0.9)])
        .unwrap_err()
        .to_string();
    assert!(err.contains("expected 64 x 48 x 4"), "{err}");
    let frame = vec![90u8; 64 * 48 * 4];
    for bad in [d(f64::NAN, 0.9), d(1e300, 0.9), d(5.0, f32::NAN)] {
        let err = tracker.step(&frame, &[bad]).unwrap_err().to_string();
        assert!(err.contains("not a finite box"), "{err}");
    }
    // Refused frames are not counted: the first good frame is frame 1 and tracks at once.
    let tracks = tracker.step(&frame, &[d(5.0, 0.9)]).unwrap();
    assert_eq!(tracks.len(), 1);
    assert_eq!(
        tracker.homography(),
        homview::geometry::Homography::identity()
    );
}

#[test]
fn track_online_from_the_command_line_is_the_tracker_step_path() {
    let compute = Compute::Cpu;
    let root = common::tmpdir("online-cli", "");
    let s = synth::generate(&SynthConfig::new(Preset::Turn, 8, 20, 320, 240), &root).unwrap();
    let seq = homview::io::Sequence::open(&s.dir).unwrap();
    let dets = homview::io::read_detections(&s.dir.join("det/det.txt"), None)
        .unwrap()
        .rows;
    // Tracker::step frame by frame, by hand.
    let mut tracker = Tracker::new(&compute, TrackerConfig::default(), 320, 240);
    let mut by_hand = Vec::new();
    for (i, p) in seq.frames.iter().enumerate() {
        let f = homview::io::frames::decode_frame(p, i as u32 + 1, None).unwrap();
        let d: Vec<_> = dets
            .iter()
            .filter(|d| d.frame as usize == i + 1)
            .copied()
            .collect();
        for t in tracker.step(&f.rgba, &d).unwrap() {
            by_hand.push(t.reported_row(i));
        }
    }
    by_hand.sort_by_key(|r| (r.frame, r.id));
    let out = root.join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .args([
            "--backend",
            "cpu",
            "track",
            s.dir.to_str().unwrap(),
            "--online",
            "--out-dir",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cli = std::fs::read_to_string(out.join("turn-s8.txt")).unwrap();
    assert_eq!(cli, homview::io::write::mot_results_text(&by_hand));
    assert!(!by_hand.is_empty());
    // `--latency 0` is the same live path, byte for byte.
    let zero = root.join("out-latency0");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", s.dir.to_str().unwrap()])
        .args(["--online", "--latency", "0", "--out-dir"])
        .arg(&zero)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(zero.join("turn-s8.txt")).unwrap(),
        cli
    );
    // A latency without --online is refused, saying why.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track", s.dir.to_str().unwrap()])
        .args(["--latency", "5", "--out-dir"])
        .arg(root.join("out-refused"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--online"));
}

/// Two static objects side by side, and a homography that is wrong for them (it follows
/// another plane): it moves them 8 px a frame for ten frames, then 25 px a frame, onto the
/// neighbour. HMF alone hands the left object's track to the right object's detection; with
/// `image_fallback` the track's own matches have shown that the image explains it better, and
/// it keeps its object.
#[test]
fn a_track_the_homography_explains_badly_falls_back_to_image_iou() {
    use homview::detection::Detection;
    use homview::geometry::{BoxLTWH, Homography};
    use homview::track::TrackerCore;
    let run = |fallback: bool| -> Vec<(u32, u32)> {
        let cfg = TrackerConfig {
            image_fallback: fallback,
            vcil: false,
            ..TrackerConfig::default()
        };
        let mut core = TrackerCore::new(cfg);
        core.set_frame_size(640, 360);
        let mut ids = Vec::new();
        for t in 0..16usize {
            let shift = if t == 0 {
                0.0
            } else if t <= 10 {
                8.0
            } else {
                25.0
            };
            let h = Homography::from_rows([[1.0, 0.0, shift], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
            let dets: Vec<Detection> = [100.0, 130.0]
                .iter()
                .map(|&left| Detection {
                    frame: t as u32 + 1,
                    bbox: BoxLTWH {
                        left,
                        top: 100.0,
                        width: 30.0,
                        height: 60.0,
                    },
                    score: 0.9,
                    class: 4,
                })
                .collect();
            let tracks = core.step(&Compute::Cpu, t, &h, &dets).unwrap();
            let id_at = |left: f32| {
                tracks
                    .iter()
                    .find(|tr| (tr.bbox[0] - left).abs() < 0.5)
                    .map_or(0, |tr| tr.id)
            };
            ids.push((id_at(100.0), id_at(130.0)));
        }
        ids
    };
    let with = run(true);
    assert!(
        with.iter().all(|&ids| ids == with[0]) && with[0].0 > 0 && with[0].1 > 0,
        "identities kept with the fallback: {with:?}"
    );
    let without = run(false);
    assert!(
        without.iter().any(|&ids| ids != without[0]),
        "HMF alone must lose an identity here, or the test shows nothing: {without:?}"
    );
}
