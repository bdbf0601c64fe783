//! Issue 41, item 1: the quick bench's check that the GPU path tracks exactly as the CPU twins
//! do, on every sequence of its suite (lavapipe in CI). It failed on jerky-s1001-occl while HMF
//! summed absolute coordinates (see tests/hmf.rs).

mod common;

use std::process::Command;

#[test]
fn the_gpu_path_tracks_the_quick_bench_exactly_as_the_cpu_twins() {
    // Fails loudly under CI=true when no adapter exists.
    if common::gpu().is_none() {
        return;
    }
    let root = common::tmpdir("gputwins", "quick");
    let out = root.join("bench");
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "gpu", "bench", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["backend"], "gpu");
    assert_eq!(report["gpu_differs_from_cpu_twins"], serde_json::json!([]));
    let sequences = report["sequences"].as_object().unwrap();
    assert!(sequences.len() >= 13, "{}", sequences.len());
    // Every sequence was compared (true), none skipped (null).
    for (name, s) in sequences {
        assert_eq!(s["gpu_equals_cpu_twins"], true, "{name}");
    }
}
