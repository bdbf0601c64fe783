//! `--protocol visdrone` against the official VisDrone-MOT toolkit's own outputs, every cell.
//!
//! `tests/fixtures/visdrone_toolkit/<set>/` holds a set's annotations and results (made by
//! `examples/visdrone_sets.rs`) and `toolkit.txt`, what the toolkit (commit in
//! `TOOLKIT_COMMIT`) computed on them under GNU Octave (`scripts/visdrone_toolkit_compare.sh
//! TOOLKIT_DIR --record`, through `scripts/visdrone/run_toolkit.m`). The frames the toolkit read
//! only for their size and count are made here. Counts must be equal, percentages within 0.005.

mod common;

use std::path::{Path, PathBuf};

use homview::eval::{evaluate_dirs, EvalRequest, Protocol};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/visdrone_toolkit")
}

/// Copies a set's files to a fresh folder and makes its frames (`sets.txt`: name, width,
/// height, frame count per line); also leaves a `<seq>_clean.txt` as the toolkit does, which
/// must not be taken for a sequence.
fn materialize(set: &Path, dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    for sub in ["annotations", "results"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        for e in std::fs::read_dir(set.join(sub)).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, dir.join(sub).join(p.file_name().unwrap())).unwrap();
        }
    }
    let index = std::fs::read_to_string(set.join("sets.txt")).unwrap();
    for (i, line) in index.lines().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (w, h, n): (u32, u32, u32) = (
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
        );
        let seq_dir = dir.join("sequences").join(f[0]);
        std::fs::create_dir_all(&seq_dir).unwrap();
        let first = seq_dir.join("0000001.jpg");
        image::RgbImage::from_pixel(w, h, image::Rgb([96, 96, 96]))
            .save(&first)
            .unwrap();
        for k in 2..=n {
            std::fs::copy(&first, seq_dir.join(format!("{k:07}.jpg"))).unwrap();
        }
        if i == 0 {
            std::fs::copy(
                dir.join("annotations").join(format!("{}.txt", f[0])),
                dir.join("annotations").join(format!("{}_clean.txt", f[0])),
            )
            .unwrap();
        }
    }
}

const KEYS: [(&str, &str); 17] = [
    ("IDF1", "idf1"),
    ("IDP", "idp"),
    ("IDR", "idr"),
    ("Rcll", "recall"),
    ("Prcn", "precision"),
    ("FAR", "far"),
    ("GT", "gt"),
    ("MT", "mt"),
    ("PT", "pt"),
    ("ML", "ml"),
    ("FP", "fp"),
    ("FN", "fn"),
    ("IDSW", "idsw"),
    ("FM", "fm"),
    ("MOTA", "mota"),
    ("MOTP", "motp"),
    ("MOTAL", "motal"),
];

fn number(v: Option<&serde_json::Value>) -> f64 {
    v.and_then(|v| v.as_f64()).unwrap_or(f64::NAN)
}

fn same(toolkit: f64, ours: f64, count: bool) -> bool {
    if toolkit.is_nan() || ours.is_nan() {
        toolkit.is_nan() && ours.is_nan()
    } else if count {
        toolkit == ours
    } else {
        (toolkit - ours).abs() <= 0.005
    }
}

/// Compares one set; returns (cells compared, the cells that differ).
fn compare(set: &str) -> (usize, Vec<String>) {
    let dir = common::tmpdir("vdtk", set);
    materialize(&fixtures().join(set), &dir);
    let report = evaluate_dirs(&EvalRequest {
        gt_root: dir.to_path_buf(),
        res_dir: dir.join("results"),
        seqs: None,
        protocol: Protocol::Visdrone,
        allow_missing: false,
    })
    .unwrap_or_else(|e| panic!("{set}: {e}"));
    let vd =
        serde_json::to_value(report.visdrone.as_ref().expect("the toolkit's figures")).unwrap();
    let toolkit = std::fs::read_to_string(fixtures().join(set).join("toolkit.txt")).unwrap();
    let (mut cells, mut bad) = (0, Vec::new());
    let task = &vd["task4a"];
    let stopped = !task["error"].is_null();
    let mut toolkit_stopped = false;
    for line in toolkit.lines() {
        let f: Vec<&str> = line.split(',').collect();
        cells += 1;
        match f[0] {
            "B" => {
                let (seq, class, metric) = (f[1], f[2], f[3]);
                let value: f64 = f[4].parse().unwrap();
                let entry = match (seq, class) {
                    ("ALL", "ALL") => Some(&vd["combined"]),
                    ("ALL", c) => vd["classes"].get(c),
                    (s, "ALL") => vd["sequences"].get(s),
                    (s, c) => vd["sequence_classes"].get(s).and_then(|m| m.get(c)),
                };
                let key = KEYS.iter().find(|k| k.0 == metric).unwrap().1;
                let ours = number(entry.and_then(|e| e.get(key)));
                let count = ["GT", "MT", "PT", "ML", "FP", "FN", "IDSW", "FM"].contains(&metric);
                if !same(value, ours, count) {
                    bad.push(format!(
                        "4B {seq} {class} {metric}: toolkit {value}, homview {ours}"
                    ));
                }
            }
            "A" if f[1] == "ERROR" => {
                toolkit_stopped = true;
                if !stopped {
                    bad.push(format!(
                        "4A: the toolkit stops ({}), HomView does not",
                        f[2]
                    ));
                }
            }
            "A" => {
                let value: f64 = f[3].parse().unwrap();
                let i = ["0.25", "0.50", "0.75", "MEAN"]
                    .iter()
                    .position(|t| *t == f[2])
                    .unwrap();
                let ours = if f[1] == "MEAN" {
                    number(task["mean"].get(i))
                } else {
                    let classes = task["classes"].as_array().unwrap();
                    let c = classes.iter().find(|c| c[0] == f[1]);
                    number(c.and_then(|c| c[1].get(i)))
                };
                if !same(value, ours, false) {
                    bad.push(format!(
                        "4A {} AP@{}: toolkit {value}, homview {ours}",
                        f[1], f[2]
                    ));
                }
            }
            _ => panic!("unexpected line {line:?} in {set}/toolkit.txt"),
        }
    }
    if stopped && !toolkit_stopped {
        bad.push(format!(
            "4A: HomView stops ({}), the toolkit does not",
            task["error"]
        ));
    }
    let _ = std::fs::remove_dir_all(&dir);
    (cells, bad)
}

fn check(set: &str, min_cells: usize) {
    let (cells, bad) = compare(set);
    assert!(
        cells >= min_cells,
        "{set}: only {cells} cells in toolkit.txt"
    );
    assert!(
        bad.is_empty(),
        "{set}: {} of {cells} cells differ:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn ordinary_scenes_equal_the_toolkit() {
    check("ordinary", 300);
}

#[test]
fn each_rule_where_the_toolkit_departs_from_trackeval_equals_the_toolkit() {
    check("rules", 400);
}

#[test]
fn dense_random_scenes_equal_the_toolkit() {
    check("dense", 300);
}

#[test]
fn a_result_track_with_two_classes_stops_task_4a_as_in_the_toolkit() {
    check("twoclass", 150);
}
