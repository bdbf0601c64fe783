//! `homview tune` on small synthetic sequences: from a deliberately poor starting
//! configuration, a small budget ends at least as good as the defaults on the held-out
//! sequences; the TOML it writes is what `--config` reads; `--resume` continues a journal.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use homview::tune::space;
use homview::tune::{LabelledSequence, Objective, TuneSettings};

/// Six labelled sequences of different flights.
fn sequences(root: &Path) -> PathBuf {
    let data = root.join("data");
    for (preset, seed) in [
        (homview::synth::Preset::Pan, 31),
        (homview::synth::Preset::Jerky, 32),
        (homview::synth::Preset::Orbit, 33),
        (homview::synth::Preset::Pan, 34),
        (homview::synth::Preset::Climb, 35),
        (homview::synth::Preset::Turn, 36),
    ] {
        let cfg = homview::synth::SynthConfig::new(preset, seed, 30, 320, 180);
        homview::synth::generate(&cfg, &data).unwrap();
    }
    data
}

fn tune(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "tune"])
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_small_search_from_poor_settings_ends_at_least_as_good_as_the_defaults_held_out() {
    let root = common::tmpdir("tune", "poor");
    let data = sequences(&root);
    // Thresholds that drop most detections and start few tracks. 20 trials: with births
    // calibrated and gaps earned (issue 42) the defaults scored 0.5345 held out here and 10
    // trials reached 0.5315.
    let poor = common::write(
        &root.join("poor.toml"),
        "[track]\nhigh_score = 0.9\nnew_track_score = 0.93\nmatch_high = 0.85\n",
    );
    let out = root.join("best.toml");
    let o = tune(&[
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--trials",
        "20",
        "--config",
        poor.to_str().unwrap(),
        "--holdout",
        "orbit-s33,turn-s36",
    ]);
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(report.contains("| orbit-s33 | held out |"), "{report}");
    // Scored here, independently of the report: the written settings against the defaults
    // and the poor start on the held-out sequences.
    let held: Vec<LabelledSequence> = ["orbit-s33", "turn-s36"]
        .iter()
        .map(|n| {
            let d = data.join(n);
            LabelledSequence::open(&d, None, Default::default(), false).unwrap()
        })
        .collect();
    let refs: Vec<&LabelledSequence> = held.iter().collect();
    let settings = TuneSettings {
        objective: Objective::Hota,
        trials: 0,
        jobs: 2,
        online: false,
        latency: 0,
        seed: 1,
        prune: true,
    };
    let compute = homview::gpu::Compute::Cpu;
    let mean = |c: &homview::Config| {
        let s = homview::tune::score_all(&compute, c, &refs, &settings).unwrap();
        s.iter().map(|s| s.hota).sum::<f64>() / s.len() as f64
    };
    let tuned = homview::Config::from_toml_file(&out).unwrap();
    let (t, d) = (mean(&tuned), mean(&homview::Config::default()));
    let p = mean(&homview::Config::from_toml_file(&poor).unwrap());
    assert!(
        d > p + 0.05,
        "the poor start is not poor: {p:.4} vs defaults {d:.4}"
    );
    assert!(
        t >= d,
        "held-out HOTA: tuned {t:.4} below the defaults' {d:.4}"
    );
    // The file is the best trial's settings applied to the start, as --config reads them.
    let journal = homview::tune::Journal::new(&root.join("best.toml.journal"));
    let trials = journal.read(&space::default_space()).unwrap();
    assert_eq!(trials.len(), 20);
    let best = homview::tune::best(&trials).unwrap();
    let start = homview::Config::from_toml_file(&poor).unwrap();
    let again = space::apply(&start, &space::default_space(), &best.values).unwrap();
    assert_eq!(
        toml::to_string(&again).unwrap(),
        toml::to_string(&tuned).unwrap()
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# homview tune: objective HOTA"), "{text}");
}

#[test]
fn resume_continues_the_journal_and_an_existing_one_is_not_overwritten() {
    let root = common::tmpdir("tune", "resume");
    let data = sequences(&root);
    let out = root.join("best.toml");
    let journal = root.join("best.toml.journal");
    let base = [
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--holdout-fraction",
        "0",
    ];
    let o = tune(&[&base[..], &["--trials", "4"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(first.lines().count(), 4);
    // Without --resume the journal is not touched.
    let o = tune(&[&base[..], &["--trials", "6"]].concat());
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    assert_eq!(std::fs::read_to_string(&journal).unwrap(), first);
    let o = tune(&[&base[..], &["--trials", "6", "--resume"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let both = std::fs::read_to_string(&journal).unwrap();
    assert!(both.starts_with(&first), "the first trials were rewritten");
    assert_eq!(both.lines().count(), 6);
    let numbers: Vec<u64> = both
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["number"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(numbers, vec![0, 1, 2, 3, 4, 5]);
}

#[test]
fn a_visdrone_split_is_tuned_on_its_annotations_under_the_toolkit_rules() {
    let root = common::tmpdir("tune", "visdrone");
    let data = sequences(&root);
    // sequences/<seq>/ frames, annotations/<seq>.txt (VisDrone columns), detections in a folder.
    let split = root.join("visdrone");
    let dets = root.join("dets");
    std::fs::create_dir_all(split.join("annotations")).unwrap();
    std::fs::create_dir_all(&dets).unwrap();
    for name in ["pan-s31", "jerky-s32", "orbit-s33"] {
        let src = data.join(name);
        let dst = split.join("sequences").join(name);
        std::fs::create_dir_all(&dst).unwrap();
        for e in std::fs::read_dir(src.join("img1")).unwrap().flatten() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
        std::fs::copy(src.join("det/det.txt"), dets.join(format!("{name}.txt"))).unwrap();
        // frame,id,left,top,width,height,score(1: evaluated),category,truncation,occlusion
        let ann: String = std::fs::read_to_string(src.join("gt/gt.txt"))
            .unwrap()
            .lines()
            .map(|l| {
                let v: Vec<&str> = l.split(',').collect();
                format!(
                    "{},{},{},{},{},{},1,{},0,0\n",
                    v[0], v[1], v[2], v[3], v[4], v[5], v[7]
                )
            })
            .collect();
        std::fs::write(split.join("annotations").join(format!("{name}.txt")), ann).unwrap();
    }
    let s = LabelledSequence::open(
        &split.join("sequences/pan-s31"),
        Some(&dets),
        Default::default(),
        false,
    )
    .unwrap();
    assert_eq!(s.protocol, homview::eval::Protocol::Visdrone);
    let out = root.join("best.toml");
    let o = tune(&[
        split.to_str().unwrap(),
        "--det",
        dets.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--trials",
        "4",
        "--holdout",
        "orbit-s33",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(report.contains("| orbit-s33 | held out |"), "{report}");
    homview::Config::from_toml_file(&out).unwrap();
}

/// Issue 41, items 10-13: a bad space, output path or journal is refused before the first
/// trial, naming the file (and line) and what was expected.
#[test]
fn bad_spaces_outputs_and_journals_are_refused_before_any_trial() {
    let root = tempfile::Builder::new()
        .prefix("homview-tune-refused-")
        .tempdir()
        .unwrap();
    let data = root.path().join("data");
    let cfg = homview::synth::SynthConfig::new(homview::synth::Preset::Pan, 37, 20, 320, 180);
    let seq = homview::synth::generate(&cfg, &data).unwrap().dir;
    let out = root.path().join("best.toml");
    let refused = |args: &[&str], want: &str| {
        let o = tune(args);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "{args:?} succeeded: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        // Nothing was tried: no trial reached a journal.
        assert!(!err.contains("trial "), "{err}");
        err
    };
    let space = |name: &str, text: &str| {
        common::write(&root.path().join(name), text)
            .to_string_lossy()
            .into_owned()
    };
    let d = data.to_str().unwrap();
    let o = out.to_str().unwrap();
    // Item 10: lo above hi says so.
    let s = space(
        "a.toml",
        "[\"track.high_score\"]\nkind = \"float\"\nlo = 0.9\nhi = 0.2\n",
    );
    refused(
        &[d, "--out", o, "--space", &s],
        "lo 0.9 must not be above hi 0.2",
    );
    // Item 11: wrong types and misspelt keys.
    let s = space(
        "b.toml",
        "[\"track.high_score\"]\nkind = \"float\"\nlo = \"five\"\n",
    );
    refused(
        &[d, "--out", o, "--space", &s],
        "lo = \"five\" is not a number",
    );
    let s = space(
        "c.toml",
        "[\"track.high_score\"]\nkind = \"float\"\nlow = 0.3\n",
    );
    refused(&[d, "--out", o, "--space", &s], "unknown field `low`");
    // Item 12: a folder, and a file of the sequence (its ground truth stays as it was).
    refused(&[d, "--out", root.path().to_str().unwrap()], "a folder");
    let gt = seq.join("gt/gt.txt");
    let before = std::fs::read(&gt).unwrap();
    refused(
        &[d, "--out", gt.to_str().unwrap()],
        "is one of the search's inputs",
    );
    assert_eq!(std::fs::read(&gt).unwrap(), before);
    assert!(!seq.join("gt/gt.txt.journal").exists());
    // Item 13: a journal record outside the search's ranges names the journal and its line.
    let journal = root.path().join("best.toml.journal");
    let names: Vec<String> = space::default_space().into_iter().map(|p| p.name).collect();
    let mut values: Vec<serde_json::Value> =
        space::values_of(&homview::Config::default(), &space::default_space())
            .iter()
            .map(|v| serde_json::to_value(v).unwrap())
            .collect();
    let k = names.iter().position(|n| n == "track.high_score").unwrap();
    values[k] = serde_json::json!(7.5);
    let record = serde_json::json!({
        "number": 0, "names": names, "values": values, "scores": [0.5],
        "objective": 0.5, "pruned": false,
    });
    common::write(&journal, &format!("{record}\n"));
    let err = refused(
        &[d, "--out", o, "--resume"],
        "track.high_score = 7.5 is outside the search's range",
    );
    assert!(
        err.contains("best.toml.journal") && err.contains("line 1"),
        "{err}"
    );
    std::fs::remove_file(&journal).unwrap();
    // --resume with no journal says it starts afresh (and then searches).
    let o2 = tune(&[d, "--out", o, "--resume", "--trials", "1"]);
    let err = String::from_utf8_lossy(&o2.stderr);
    assert!(o2.status.success(), "{err}");
    assert!(err.contains("the search starts afresh"), "{err}");
}
