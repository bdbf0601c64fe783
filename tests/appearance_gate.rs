//! The built-in appearance descriptor left out of frames too dark or flat to describe objects
//! (`track.appearance_min_contrast`, off by default): on a night sequence the gated rows are
//! those of VCIL off, on a textured one those of the gate off. Seed 512, used for nothing else.

mod common;

use std::path::Path;
use std::process::Command;

use homview::synth::{Ground, Preset, SynthConfig};

fn track(seq: &Path, out: &Path, args: &[&str]) -> Vec<homview::TrackRow> {
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "track"])
        .arg(seq)
        .arg("--out-dir")
        .arg(out)
        .arg("--force")
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = seq.file_name().unwrap().to_string_lossy();
    homview::io::read_results(&out.join(format!("{name}.txt")), None)
        .unwrap()
        .rows
}

#[test]
fn gated_a_dark_picture_tracks_as_without_appearance_and_a_textured_one_as_before() {
    let root = common::tmpdir("appearance", "gate");
    // The traffic scene (similar colours crossing), where appearance changes the rows.
    let mut cfg = SynthConfig::new(Preset::Orbit, 512, 60, 640, 360);
    cfg.traffic = true;
    cfg.ground = Ground::Night;
    let night = homview::synth::generate(&cfg, &root.join("night"))
        .unwrap()
        .dir;
    cfg.ground = Ground::Photo;
    let photo = homview::synth::generate(&cfg, &root.join("photo"))
        .unwrap()
        .dir;
    let gate = ["--set", "track.appearance_min_contrast=24"];
    let (gated, no_vcil, default) = (
        track(&night, &root.join("a"), &gate),
        track(&night, &root.join("b"), &["--no-vcil"]),
        track(&night, &root.join("c"), &[]),
    );
    assert!(!gated.is_empty());
    assert!(
        gated == no_vcil,
        "at night the rows are not those of VCIL off"
    );
    assert!(gated != default, "the gate changed nothing at night");
    let (gated, no_vcil, default) = (
        track(&photo, &root.join("a"), &gate),
        track(&photo, &root.join("b"), &["--no-vcil"]),
        track(&photo, &root.join("c"), &[]),
    );
    assert!(
        gated == default,
        "the gate changed the rows on the photographs"
    );
    assert!(
        gated != no_vcil,
        "appearance changed nothing on the photographs"
    );
    let _ = std::fs::remove_dir_all(&root);
}
