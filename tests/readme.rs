//! The README's figures come from the code: the quick start's demo lines are what `homview
//! demo` prints (CPU twins, as `auto` picks on the development machine), so they cannot drift.

mod common;

use std::process::Command;

#[test]
fn the_readme_shows_the_figures_the_demo_prints() {
    let out = common::tmpdir("readme-demo", "");
    let o = Command::new(env!("CARGO_BIN_EXE_homview"))
        .args(["--backend", "cpu", "demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed = String::from_utf8_lossy(&o.stdout);
    // "homview  HOTA 0.866  IDF1 ...  IDSW 1  (homview eval ...)": the figures, without the
    // command that reproduces them.
    let lines: Vec<&str> = printed
        .lines()
        .filter(|l| l.starts_with("homview  HOTA") || l.starts_with("no-hmf   HOTA"))
        .map(|l| l.split("  (").next().unwrap_or(l).trim_end())
        .collect();
    assert_eq!(lines.len(), 2, "demo output changed shape:\n{printed}");
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    for l in lines {
        assert!(
            readme.lines().any(|r| r.trim_end() == l),
            "README.md does not show the demo's line {l:?} (update the quick start)"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
