//! Pictures out (issue 12): trails live on the ground, `homview render` writes PNG frames, an
//! MP4 and the stabilized mosaic, `homview track --render` in the same run.

mod common;

use std::process::Command;

use homview::geometry::{BoxLTWH, Homography};
use homview::render::Renderer;
use homview::TrackRow;

fn row(frame: u32, id: u32, left: f64) -> TrackRow {
    TrackRow {
        frame,
        id,
        bbox: BoxLTWH {
            left,
            top: 50.0,
            width: 10.0,
            height: 20.0,
        },
        score: 1.0,
        class: 4,
    }
}

#[test]
fn trails_stay_on_the_ground_while_the_camera_moves() {
    // The camera pans: content moves 5 px left per frame.
    let pan = Homography::from_row_major(&[1.0, 0.0, -5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let to_prev = vec![pan; 10];
    // Track 1 stands still on the ground (its box moves with the content); track 2 drives
    // 2 px per frame to the right on the ground.
    let mut rows = Vec::new();
    for f in 1..=10u32 {
        rows.push(row(f, 1, 100.0 - 5.0 * (f - 1) as f64));
        rows.push(row(f, 2, 60.0 + (2.0 - 5.0) * (f - 1) as f64));
    }
    let r = Renderer::new(&rows, &to_prev, 30);
    let still = r.ground_path(1);
    assert_eq!(still.len(), 10);
    for (_, p) in still {
        assert!(
            (p.0 - 105.0).abs() < 1e-9 && (p.1 - 70.0).abs() < 1e-9,
            "{p:?}"
        );
    }
    let moving = r.ground_path(2);
    for w in moving.windows(2) {
        assert!(((w[1].1 .0 - w[0].1 .0) - 2.0).abs() < 1e-9, "{w:?}");
    }
    // Drawn into frame 10, the standing track's trail is one point: no streak behind it.
    let mut img = image::RgbImage::new(200, 120);
    r.draw(9, &mut img);
    let lit = |x0: u32, x1: u32, y: u32| {
        (x0..x1)
            .filter(|&x| img.get_pixel(x, y).0 != [0, 0, 0])
            .count()
    };
    assert_eq!(lit(75, 95, 71), 0, "no trail behind the parked car");
    assert!(lit(0, 200, 71) > 0, "the driving car's trail is drawn");
}

#[test]
fn render_writes_frames_a_video_and_a_mosaic() {
    let d = common::tmpdir("render", "cmd");
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Turn, 6, 12, 320, 240);
    let seq = homview::synth::generate(&cfg, &d.join("data")).unwrap().dir;
    let seq_s = seq.to_str().unwrap();
    let out = d.join("res");
    let video_dir = d.join("videos");
    common::homview_ok(&[
        "track",
        seq_s,
        "--out-dir",
        out.to_str().unwrap(),
        "--render",
        video_dir.to_str().unwrap(),
    ]);
    let res = out.join("turn-s6.txt");
    let frames = d.join("frames");
    common::homview_ok(&[
        "render",
        seq_s,
        "--results",
        res.to_str().unwrap(),
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 12);
    let first = image::open(frames.join("000001.png")).unwrap().to_rgb8();
    let plain = image::open(seq.join("img1/000001.jpg")).unwrap().to_rgb8();
    assert_eq!(first.dimensions(), plain.dimensions());
    assert_ne!(first.as_raw(), plain.as_raw(), "boxes and labels drawn");
    let mp4 = d.join("out.mp4");
    common::homview_ok(&[
        "render",
        seq_s,
        "--results",
        res.to_str().unwrap(),
        "--out",
        mp4.to_str().unwrap(),
    ]);
    for v in [mp4.clone(), video_dir.join("turn-s6.mp4")] {
        let info = homview::io::video::probe(&v).unwrap();
        assert_eq!(
            (info.frames, info.width, info.height),
            (12, 320, 240),
            "{}",
            v.display()
        );
    }
    let mosaic = d.join("mosaic.png");
    common::homview_ok(&[
        "render",
        seq_s,
        "--results",
        res.to_str().unwrap(),
        "--out",
        mosaic.to_str().unwrap(),
        "--stabilized",
    ]);
    let m = image::open(&mosaic).unwrap();
    assert!(
        m.width() >= 320 && m.height() >= 240,
        "the mosaic covers the flight"
    );
}

/// `homview bench`: a report with the named figures, and `--baseline` failing on a regression.
#[test]
fn bench_writes_a_report_and_catches_a_regression() {
    let d = common::tmpdir("render", "bench");
    let out = d.join("b");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "--backend",
            "cpu",
            "bench",
            "--quick",
            "--frames",
            "12",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_homview"))
            .args(&a)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for mode in ["offline", "online"] {
        for key in ["HOTA", "IDF1", "MOTA", "IDSW"] {
            assert!(report["combined"][mode][key].is_number(), "{mode} {key}");
        }
    }
    assert_eq!(report["presets"].as_object().unwrap().len(), 13);
    assert!(std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("| **all** |"));
    // The same run against itself passes; against a better baseline it fails.
    let same = d.join("same.json");
    std::fs::copy(out.join("report.json"), &same).unwrap();
    assert!(run(&["--baseline", same.to_str().unwrap()])
        .status
        .success());
    let mut better = report.clone();
    let h = better["combined"]["offline"]["HOTA"].as_f64().unwrap();
    better["combined"]["offline"]["HOTA"] = serde_json::json!(h + 5.0);
    let bp = d.join("better.json");
    std::fs::write(&bp, serde_json::to_string(&better).unwrap()).unwrap();
    let o = run(&["--baseline", bp.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("combined offline HOTA"));
}
