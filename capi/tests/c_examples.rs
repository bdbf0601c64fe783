//! The C examples compiled with the system C compiler against `libhomview.so` and run on
//! synthetic sequences frame by frame: their rows equal `homview track SEQ --online` byte for
//! byte, one tracker alone and two trackers on two threads on one engine.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Where cargo put `libhomview.so` for this profile.
fn lib_dir() -> PathBuf {
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
    target.join(profile)
}

/// Builds the C ABI library (a no-op when it is current) and compiles `examples/c/<name>.c`.
fn compile(name: &str, out: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "-p", "homview-capi"]);
    if !cfg!(debug_assertions) {
        build.arg("--release");
    }
    let st = build.current_dir(&root).status().expect("cargo");
    assert!(st.success(), "building libhomview failed");
    let lib = lib_dir();
    assert!(
        lib.join("libhomview.so").exists(),
        "no {}",
        lib.join("libhomview.so").display()
    );
    let exe = out.join(name);
    let o = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        // Strict C11 as a user's build may be: POSIX calls need their feature macro.
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror"])
        .arg("-O2")
        .arg(root.join(format!("examples/c/{name}.c")))
        .arg(format!("-I{}", root.join("include").display()))
        .arg(format!("-L{}", lib.display()))
        .args(["-lhomview", "-lpthread"])
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("a C compiler (cc)");
    assert!(
        o.status.success(),
        "cc {name}.c: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    exe
}

/// A synthetic sequence with its frames as binary PPMs decoded the way HomView decodes them.
fn sequence(root: &Path, seed: u64) -> (PathBuf, PathBuf) {
    let cfg = homview_core::synth::SynthConfig::new(
        homview_core::synth::Preset::Jerky,
        seed,
        40,
        320,
        180,
    );
    let s = homview_core::synth::generate(&cfg, root).unwrap();
    let ppm = root.join(format!("ppm{seed}"));
    std::fs::create_dir_all(&ppm).unwrap();
    for f in 1..=40 {
        let jpg = s.dir.join(format!("img1/{f:06}.jpg"));
        let frame = homview_core::io::frames::decode_image(&jpg, None).unwrap();
        let mut bytes = format!("P6\n{} {}\n255\n", frame.width, frame.height).into_bytes();
        for px in frame.rgba.chunks_exact(4) {
            bytes.extend_from_slice(&px[..3]);
        }
        std::fs::write(ppm.join(format!("{f:06}.ppm")), bytes).unwrap();
    }
    (s.dir, ppm)
}

/// What `homview track SEQ --online` writes (the command line, built here if need be).
fn cli_online(seq: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "-p", "homview", "--bin", "homview"]);
    if !cfg!(debug_assertions) {
        build.arg("--release");
    }
    assert!(build.current_dir(&root).status().unwrap().success());
    let out = seq.with_extension("cli");
    let o = Command::new(lib_dir().join("homview"))
        .args(["--backend", "cpu", "track"])
        .arg(seq)
        .args(["--online", "--force", "--out-dir"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = seq.file_name().unwrap().to_string_lossy();
    std::fs::read_to_string(out.join(format!("{name}.txt"))).unwrap()
}

/// A fresh folder, removed with its contents when the guard drops (the test ends).
fn tmpdir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("homview-capi-{name}-"))
        .tempdir()
        .unwrap()
}

#[test]
fn the_c_example_tracks_a_sequence_as_the_command_line_does_online() {
    let guard = tmpdir("one");
    let root = guard.path();
    let exe = compile("track_seq", root);
    let (seq, ppm) = sequence(root, 71);
    let o = Command::new(&exe)
        .arg(&ppm)
        .arg(seq.join("det/det.txt"))
        .args(["320", "180", "30", "cpu"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let got = String::from_utf8(o.stdout).unwrap();
    assert!(got.lines().count() > 100, "{got}");
    assert_eq!(
        got,
        cli_online(&seq),
        "C rows differ from the command line's"
    );
    eprintln!("C example: {err}");
}

#[test]
fn two_trackers_on_two_threads_of_one_engine_each_give_their_own_rows() {
    let guard = tmpdir("two");
    let root = guard.path();
    let exe = compile("two_threads", root);
    let (a, ppm_a) = sequence(root, 72);
    let (b, ppm_b) = sequence(root, 73);
    let (out_a, out_b) = (root.join("a.txt"), root.join("b.txt"));
    let o = Command::new(&exe)
        .arg(&ppm_a)
        .arg(a.join("det/det.txt"))
        .arg(&out_a)
        .arg(&ppm_b)
        .arg(b.join("det/det.txt"))
        .arg(&out_b)
        .args(["320", "180", "30", "cpu"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(out_a).unwrap(),
        cli_online(&a),
        "stream A"
    );
    assert_eq!(
        std::fs::read_to_string(out_b).unwrap(),
        cli_online(&b),
        "stream B"
    );
}
