//! Evaluation: the published TUD scores to 1e-5, and properties on random sequences.

mod common;

use std::path::{Path, PathBuf};

use homview::detection::TrackRow;
use homview::eval::{evaluate_dirs, evaluate_sequence, EvalRequest, Protocol, Stats};
use homview::geometry::BoxLTWH;
use homview::io::mot::GtBox;

/// `n` grey `w` x `h` frames in `dir` (the VisDrone toolkit's rules read the frames' size and
/// count).
fn frames(dir: &Path, n: u32, w: u32, h: u32) {
    std::fs::create_dir_all(dir).unwrap();
    for k in 1..=n {
        image::RgbImage::from_pixel(w, h, image::Rgb([90, 90, 90]))
            .save(dir.join(format!("{k:07}.jpg")))
            .unwrap();
    }
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/motmetrics-tud")
}

#[test]
fn reproduces_published_tud_scores() {
    let report = evaluate_dirs(&EvalRequest {
        gt_root: fixture().join("gt"),
        res_dir: fixture().join("res"),
        seqs: None,
        protocol: Protocol::Default,
        allow_missing: false,
    })
    .unwrap();
    let close =
        |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-5, "{what}: {a} vs published {b}");
    let c = &report.sequences["TUD-Campus"];
    close(c.hota, 0.391397, "Campus HOTA");
    close(c.mota, 0.526462, "Campus MOTA");
    close(c.motp, 0.722799, "Campus MOTP");
    close(c.idf1, 0.557659, "Campus IDF1");
    assert_eq!((c.fp, c.fn_, c.idsw), (13, 150, 7));
    let s = &report.sequences["TUD-Stadtmitte"];
    close(s.hota, 0.397849, "Stadtmitte HOTA");
    close(s.mota, 0.564014, "Stadtmitte MOTA");
    close(s.motp, 0.654096, "Stadtmitte MOTP");
    close(s.idf1, 0.644619, "Stadtmitte IDF1");
    assert_eq!((s.fp, s.fn_, s.idsw), (45, 452, 7));
    let all = &report.combined;
    close(all.hota, 0.399957, "combined HOTA");
    close(all.mota, 0.555116, "combined MOTA");
    close(all.idf1, 0.624296, "combined IDF1");
}

/// Random GT: `n` objects moving linearly over `frames` frames, each present on an interval.
fn random_gt(rng: &mut common::TestRng, n: usize, frames: u32) -> Vec<GtBox> {
    let mut out = Vec::new();
    for id in 1..=n as u32 {
        let start = 1 + (rng.uniform() * frames as f64 * 0.3) as u32;
        let end = (start + 10 + (rng.uniform() * frames as f64) as u32).min(frames);
        let (x, y) = (rng.range(0.0, 1500.0), rng.range(0.0, 900.0));
        let (vx, vy) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let (w, h) = (rng.range(15.0, 80.0), rng.range(15.0, 80.0));
        for f in start..=end {
            let k = (f - start) as f64;
            out.push(GtBox {
                frame: f,
                id,
                bbox: BoxLTWH {
                    left: x + vx * k,
                    top: y + vy * k,
                    width: w,
                    height: h,
                },
                flag: 1,
                class: 4,
                visibility: 1.0,
            });
        }
    }
    out.sort_by_key(|g| g.frame);
    out
}

fn as_results(gt: &[GtBox]) -> Vec<TrackRow> {
    gt.iter()
        .map(|g| TrackRow {
            frame: g.frame,
            id: g.id + 100,
            bbox: g.bbox,
            score: 1.0,
            class: g.class,
        })
        .collect()
}

fn score(gt: &[GtBox], res: &[TrackRow], frames: u32) -> Stats {
    evaluate_sequence("random", gt, res, frames as usize, Protocol::Default)
        .unwrap()
        .stats
}

#[test]
fn perfect_results_score_one_everywhere() {
    let mut rng = common::TestRng::fresh();
    let gt = random_gt(&mut rng, 25, 60);
    let s = score(&gt, &as_results(&gt), 60).summary();
    for (name, v) in [
        ("HOTA", s.hota),
        ("DetA", s.det_a),
        ("AssA", s.ass_a),
        ("LocA", s.loc_a),
        ("DetRe", s.det_re),
        ("DetPr", s.det_pr),
        ("AssRe", s.ass_re),
        ("AssPr", s.ass_pr),
        ("MOTA", s.mota),
        ("MOTP", s.motp),
        ("IDF1", s.idf1),
        ("IDP", s.idp),
        ("IDR", s.idr),
    ] {
        assert!((v - 1.0).abs() < 1e-12, "{name} = {v}");
    }
    assert_eq!(
        (s.fp, s.fn_, s.idsw, s.frag, s.ml, s.pt),
        (0, 0, 0, 0, 0, 0)
    );
    assert_eq!(s.mt, 25);
}

#[test]
fn empty_results_give_zero_mota_and_all_false_negatives() {
    let mut rng = common::TestRng::fresh();
    let gt = random_gt(&mut rng, 12, 40);
    let s = score(&gt, &[], 40).summary();
    assert_eq!(s.mota, 0.0);
    assert_eq!(s.fn_ as usize, gt.len());
    assert_eq!((s.fp, s.idsw, s.mt), (0, 0, 0));
    assert_eq!(s.ml, 12);
    assert_eq!((s.hota, s.idf1), (0.0, 0.0));
}

#[test]
fn one_identity_swap_gives_one_switch_per_track_and_the_hand_computed_idf1() {
    // Two objects far apart, 40 frames each; at frame 21 the tracker swaps their ids.
    let frames = 40u32;
    let mut gt = Vec::new();
    for f in 1..=frames {
        for (id, x) in [(1u32, 100.0), (2, 600.0)] {
            gt.push(GtBox {
                frame: f,
                id,
                bbox: BoxLTWH {
                    left: x + f as f64,
                    top: 200.0,
                    width: 40.0,
                    height: 60.0,
                },
                flag: 1,
                class: 4,
                visibility: 1.0,
            });
        }
    }
    let res: Vec<TrackRow> = gt
        .iter()
        .map(|g| {
            let swapped = if g.frame > 20 { 3 - g.id } else { g.id };
            TrackRow {
                frame: g.frame,
                id: swapped,
                bbox: g.bbox,
                score: 1.0,
                class: 4,
            }
        })
        .collect();
    let s = score(&gt, &res, frames).summary();
    assert_eq!(s.idsw, 2, "one switch per swapped track");
    assert_eq!((s.fp, s.fn_), (0, 0));
    // Best global id pairing keeps 20 of each gt track's 40 frames: IDTP = 40 of 80.
    let idf1 = 40.0 / (40.0 + 0.5 * 40.0 + 0.5 * 40.0);
    assert!((s.idf1 - idf1).abs() < 1e-12, "IDF1 {} vs {idf1}", s.idf1);
    assert!((s.mota - (80.0 - 2.0) / 80.0).abs() < 1e-12);
}

#[test]
fn shifting_boxes_lowers_loca_monotonically() {
    let mut rng = common::TestRng::fresh();
    let gt = random_gt(&mut rng, 20, 50);
    let mut last = 1.0 + 1e-12;
    for k in 0..6 {
        let frac = k as f64 * 0.04;
        let res: Vec<TrackRow> = as_results(&gt)
            .into_iter()
            .map(|mut r| {
                r.bbox.left += frac * r.bbox.width;
                r.bbox.top += frac * r.bbox.height;
                r
            })
            .collect();
        let s = score(&gt, &res, 50).summary();
        assert!(
            s.loc_a < last,
            "shift {frac}: LocA {} not below {last}",
            s.loc_a
        );
        last = s.loc_a;
    }
}

#[test]
fn visdrone_protocol_drops_ignored_regions_and_scores_per_class() {
    let mut gt = Vec::new();
    let mut res = Vec::new();
    for f in 1..=10u32 {
        // A car and a pedestrian tracked perfectly.
        let car = BoxLTWH {
            left: 100.0,
            top: 100.0,
            width: 50.0,
            height: 30.0,
        };
        let ped = BoxLTWH {
            left: 300.0,
            top: 100.0,
            width: 10.0,
            height: 25.0,
        };
        gt.push(GtBox {
            frame: f,
            id: 1,
            bbox: car,
            flag: 1,
            class: 4,
            visibility: 1.0,
        });
        gt.push(GtBox {
            frame: f,
            id: 2,
            bbox: ped,
            flag: 1,
            class: 1,
            visibility: 1.0,
        });
        res.push(TrackRow {
            frame: f,
            id: 7,
            bbox: car,
            score: 1.0,
            class: 4,
        });
        res.push(TrackRow {
            frame: f,
            id: 8,
            bbox: ped,
            score: 1.0,
            class: 1,
        });
        // An ignored region (class 0) with a tracker box inside it: dropped, not a FP.
        let region = BoxLTWH {
            left: 500.0,
            top: 0.0,
            width: 200.0,
            height: 200.0,
        };
        gt.push(GtBox {
            frame: f,
            id: 0,
            bbox: region,
            flag: 0,
            class: 0,
            visibility: 1.0,
        });
        res.push(TrackRow {
            frame: f,
            id: 9,
            bbox: BoxLTWH {
                left: 550.0,
                top: 50.0,
                width: 40.0,
                height: 30.0,
            },
            score: 1.0,
            class: 4,
        });
        // A van with the wrong class in the results: a miss for van and a FP for truck.
        let van = BoxLTWH {
            left: 800.0,
            top: 300.0,
            width: 60.0,
            height: 35.0,
        };
        gt.push(GtBox {
            frame: f,
            id: 3,
            bbox: van,
            flag: 1,
            class: 5,
            visibility: 1.0,
        });
        res.push(TrackRow {
            frame: f,
            id: 10,
            bbox: van,
            score: 1.0,
            class: 6,
        });
    }
    let r = evaluate_sequence("vd", &gt, &res, 10, Protocol::Visdrone).unwrap();
    let get = |n: &str| {
        r.per_class
            .iter()
            .find(|(c, _)| *c == n)
            .unwrap()
            .1
            .summary()
    };
    let car = get("car");
    assert_eq!(
        (car.fp, car.fn_),
        (0, 0),
        "the box inside the ignored region is dropped"
    );
    assert!((car.hota - 1.0).abs() < 1e-12);
    assert!((get("pedestrian").idf1 - 1.0).abs() < 1e-12);
    assert_eq!(get("van").fn_, 10);
    // No truck in the ground truth: as in the toolkit, the class is not scored in this
    // sequence, so the van reported as a truck costs only the van's misses.
    assert!(r.per_class.iter().all(|(c, _)| *c != "truck"));
    // The default protocol ignores classes: there the van is matched, the ignored-region box
    // is a false positive.
    let d = evaluate_sequence("vd", &gt, &res, 10, Protocol::Default)
        .unwrap()
        .stats
        .summary();
    assert_eq!((d.fp, d.fn_), (10, 0));
}

#[test]
fn mot17_protocol_removes_tracker_boxes_on_distractors() {
    let mut gt = Vec::new();
    let mut res = Vec::new();
    for f in 1..=5u32 {
        let b = BoxLTWH {
            left: 10.0,
            top: 10.0,
            width: 20.0,
            height: 50.0,
        };
        let d = BoxLTWH {
            left: 200.0,
            top: 10.0,
            width: 20.0,
            height: 50.0,
        };
        gt.push(GtBox {
            frame: f,
            id: 1,
            bbox: b,
            flag: 1,
            class: 1,
            visibility: 1.0,
        });
        gt.push(GtBox {
            frame: f,
            id: 2,
            bbox: d,
            flag: 0,
            class: 7,
            visibility: 1.0,
        });
        res.push(TrackRow {
            frame: f,
            id: 1,
            bbox: b,
            score: 1.0,
            class: -1,
        });
        res.push(TrackRow {
            frame: f,
            id: 2,
            bbox: d,
            score: 1.0,
            class: -1,
        });
    }
    let m = evaluate_sequence("m", &gt, &res, 5, Protocol::Mot17)
        .unwrap()
        .stats
        .summary();
    assert_eq!((m.fp, m.fn_), (0, 0));
    let d = evaluate_sequence("m", &gt, &res, 5, Protocol::Default)
        .unwrap()
        .stats
        .summary();
    assert_eq!(
        d.fp, 5,
        "default protocol: a box on a dropped row is a false positive"
    );
}

#[test]
fn duplicate_ids_in_a_frame_are_an_error() {
    let b = BoxLTWH {
        left: 0.0,
        top: 0.0,
        width: 10.0,
        height: 10.0,
    };
    let gt = vec![GtBox {
        frame: 1,
        id: 1,
        bbox: b,
        flag: 1,
        class: 1,
        visibility: 1.0,
    }];
    let res = vec![
        TrackRow {
            frame: 1,
            id: 4,
            bbox: b,
            score: 1.0,
            class: 1,
        },
        TrackRow {
            frame: 1,
            id: 4,
            bbox: b,
            score: 1.0,
            class: 1,
        },
    ];
    let e = evaluate_sequence("dup", &gt, &res, 1, Protocol::Default)
        .unwrap_err()
        .to_string();
    assert!(e.contains("id 4") && e.contains("frame 1"), "{e}");
}

#[test]
fn eval_on_a_synthetic_sequence_with_gt_and_perturbed_results() {
    use homview::synth::{self, Preset, SynthConfig};
    let root = common::tmpdir("eval-synth", "");
    let s = synth::generate(
        &SynthConfig::new(Preset::Orbit, 5, 15, 320, 180),
        &root.join("gt"),
    )
    .unwrap();
    let name = s.dir.file_name().unwrap().to_string_lossy().into_owned();
    let gt = homview::io::read_gt(&s.dir.join("gt/gt.txt"), None)
        .unwrap()
        .rows;
    let res_dir = root.join("res");
    homview::io::write_mot_results(&res_dir.join(format!("{name}.txt")), &as_results(&gt)).unwrap();
    let req = EvalRequest {
        gt_root: root.join("gt"),
        res_dir: res_dir.clone(),
        seqs: None,
        protocol: Protocol::Default,
        allow_missing: false,
    };
    let perfect = evaluate_dirs(&req).unwrap().combined;
    assert!(
        (perfect.hota - 1.0).abs() < 1e-9 && (perfect.mota - 1.0).abs() < 1e-9,
        "{perfect:?}"
    );
    // Perturbed: drop every 4th row, shift the rest by a tenth of their size.
    let perturbed: Vec<TrackRow> = as_results(&gt)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % 4 != 0)
        .map(|(_, mut r)| {
            r.bbox.left += 0.1 * r.bbox.width;
            r
        })
        .collect();
    homview::io::write_mot_results(&res_dir.join(format!("{name}.txt")), &perturbed).unwrap();
    let worse = evaluate_dirs(&req).unwrap().combined;
    assert!(worse.hota < 0.95 && worse.hota > 0.3, "{worse:?}");
    assert!(worse.mota < 0.8 && worse.loc_a < 0.95);
    let _ = std::fs::remove_dir_all(&root);
}

/// The VisDrone toolkit's aggregate, worked by hand: counts are summed over classes and
/// sequences (not averaged over classes).
///
/// Sequence v1, two frames: two pedestrians (ids 1, 2) tracked perfectly (4 TP); one car (id 3)
/// matched in frame 1 only (1 TP, 1 FN) and a false car in frame 2 (1 FP, another track).
/// Sequence v2: one car in one frame, not tracked (1 FN).
/// Summed: 7 GT boxes, FN 2, FP 1, IDSW 0 -> MOTA = 1 - 3/7; IDTP 5, IDFN 2, IDFP 1 ->
/// IDF1 = 10/13. The class mean would give MOTA (1 + 0)/2 = 0.5 on v1 alone.
#[test]
fn visdrone_aggregate_sums_counts_over_classes_and_sequences() {
    let root = common::tmpdir("vd-agg", "");
    let _ = std::fs::remove_dir_all(&root);
    let ann = root.join("gt/annotations");
    let res = root.join("res");
    std::fs::create_dir_all(&ann).unwrap();
    std::fs::create_dir_all(&res).unwrap();
    // frame,id,l,t,w,h,score(considered),category,truncation,occlusion
    std::fs::write(
        ann.join("v1.txt"),
        "1,1,10,10,10,20,1,1,0,0\n1,2,40,10,10,20,1,1,0,0\n1,3,100,100,40,20,1,4,0,0\n\
         2,1,11,10,10,20,1,1,0,0\n2,2,41,10,10,20,1,1,0,0\n2,3,102,100,40,20,1,4,0,0\n",
    )
    .unwrap();
    std::fs::write(ann.join("v2.txt"), "1,1,50,50,40,20,1,4,0,0\n").unwrap();
    frames(&root.join("gt/sequences/v1"), 2, 640, 480);
    frames(&root.join("gt/sequences/v2"), 1, 640, 480);
    std::fs::write(
        res.join("v1.txt"),
        "1,7,10,10,10,20,0.9,1,-1,-1\n1,8,40,10,10,20,0.9,1,-1,-1\n1,9,100,100,40,20,0.9,4,-1,-1\n\
         2,7,11,10,10,20,0.9,1,-1,-1\n2,8,41,10,10,20,0.9,1,-1,-1\n2,10,300,300,40,20,0.9,4,-1,-1\n",
    )
    .unwrap();
    std::fs::write(res.join("v2.txt"), "").unwrap();
    let report = evaluate_dirs(&EvalRequest {
        gt_root: root.join("gt"),
        res_dir: res.clone(),
        seqs: None,
        protocol: Protocol::Default, // VisDrone ground truth: the toolkit's protocol is chosen
        allow_missing: false,
    })
    .unwrap();
    let c = &report.combined;
    assert_eq!((c.fn_, c.fp, c.idsw), (2, 1, 0), "{c:?}");
    assert!(
        (c.mota - (1.0 - 3.0 / 7.0)).abs() < 1e-12,
        "MOTA {}",
        c.mota
    );
    assert!((c.idf1 - 10.0 / 13.0).abs() < 1e-12, "IDF1 {}", c.idf1);
    let v1 = &report.sequences["v1"];
    assert!(
        (v1.mota - (1.0 - 2.0 / 6.0)).abs() < 1e-12,
        "v1 MOTA {}",
        v1.mota
    );
    assert!(report.table().contains("VisDrone-MOT"));
    // The toolkit's own figures agree here (percentages in 0..100).
    let t = &report.visdrone.as_ref().unwrap().combined;
    assert_eq!((t.fn_, t.fp, t.idsw), (2, 1, 0), "{t:?}");
    assert!((t.mota - 100.0 * (1.0 - 3.0 / 7.0)).abs() < 1e-9, "{t:?}");
    assert!((t.idf1 - 100.0 * 10.0 / 13.0).abs() < 1e-9, "{t:?}");
    // Results without a class cannot be scored per class: an error, not zeros.
    std::fs::write(res.join("v2.txt"), "1,4,50,50,40,20,0.9,-1,-1,-1\n").unwrap();
    let e = evaluate_dirs(&EvalRequest {
        gt_root: root.join("gt"),
        res_dir: res,
        seqs: None,
        protocol: Protocol::Visdrone,
        allow_missing: false,
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("v2.txt") && e.contains("no class"), "{e}");
}

/// UAVDT ground truth is read as UAVDT (not as VisDrone), with its ignore regions.
#[test]
fn uavdt_ground_truth_with_ignore_regions() {
    let root = common::tmpdir("uavdt", "");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("gt/GT")).unwrap();
    std::fs::create_dir_all(root.join("res")).unwrap();
    // frame,id,l,t,w,h,out_of_view,occlusion,category (1 car)
    std::fs::write(
        root.join("gt/GT/M0101_gt_whole.txt"),
        "1,1,10,10,40,20,1,1,1\n2,1,12,10,40,20,1,1,1\n",
    )
    .unwrap();
    // An ignored region where the tracker reports a car nobody annotated.
    std::fs::write(
        root.join("gt/GT/M0101_gt_ignore.txt"),
        "1,-1,200,200,100,100,1,1,1\n",
    )
    .unwrap();
    frames(&root.join("gt/M0101"), 2, 640, 480);
    std::fs::write(
        root.join("res/M0101.txt"),
        "1,5,10,10,40,20,0.9,4,-1,-1\n2,5,12,10,40,20,0.9,4,-1,-1\n1,6,220,220,30,30,0.9,4,-1,-1\n",
    )
    .unwrap();
    let report = evaluate_dirs(&EvalRequest {
        gt_root: root.join("gt"),
        res_dir: root.join("res"),
        seqs: None,
        protocol: Protocol::Default,
        allow_missing: false,
    })
    .unwrap();
    let c = &report.combined;
    assert_eq!(
        (c.fn_, c.fp, c.idsw),
        (0, 0, 0),
        "the box in the ignored region is not an FP"
    );
    assert!((c.mota - 1.0).abs() < 1e-12);
    assert!(report.table().contains("UAVDT"));
}

/// `--explain`: each identity switch by cause, worked by hand.
/// Objects 1 and 2 are tracked by 11 and 12, which swap in frame 3 (two swaps while tracked).
/// Object 3 is tracked by 13 in frames 1-2, missed in frame 3, and picked up in frame 4 by 14,
/// which already tracked a false alarm in frame 1 (taken after a gap). Object 4 is tracked by 15
/// in frames 1-2 and by 16, born in frame 3 (a new track).
#[test]
fn explain_classifies_identity_switches() {
    let root = common::tmpdir("explain", "");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("gt/s/gt")).unwrap();
    std::fs::create_dir_all(root.join("res")).unwrap();
    let b = |x: u32| format!("{},10,20,20", 100 * x);
    let mut gt = String::new();
    for f in 1..=4 {
        for o in 1..=4 {
            gt.push_str(&format!("{f},{o},{},1,1,1\n", b(o)));
        }
    }
    std::fs::write(root.join("gt/s/gt/gt.txt"), gt).unwrap();
    let mut res = String::new();
    let mut row =
        |f: u32, id: u32, at: u32| res.push_str(&format!("{f},{id},{},1,-1,-1,-1\n", b(at)));
    for f in 1..=4 {
        let (a, c) = if f < 3 { (11, 12) } else { (12, 11) };
        row(f, a, 1);
        row(f, c, 2);
        if f <= 2 {
            row(f, 13, 3);
            row(f, 15, 4);
        } else {
            row(f, 16, 4);
        }
        if f == 4 {
            row(f, 14, 3);
        }
    }
    row(1, 14, 9); // 14's false alarm in frame 1
    std::fs::write(root.join("res/s.txt"), res).unwrap();
    let mut report = evaluate_dirs(&EvalRequest {
        gt_root: root.join("gt"),
        res_dir: root.join("res"),
        seqs: None,
        protocol: Protocol::Default,
        allow_missing: false,
    })
    .unwrap();
    let table = report.explain();
    let e = &report.explain["s"];
    assert_eq!(
        (e.idsw, e.swap_while_tracked, e.taken_after_gap, e.new_track),
        (4, 2, 1, 1),
        "{table}"
    );
    assert_eq!(report.explain["COMBINED"], *e);
    assert!(serde_json::to_string(&report)
        .unwrap()
        .contains("taken_after_gap"));
}
