//! Every shell block of the user guide (the pages `docs/SUMMARY.md` lists) is either run here,
//! in an empty folder with this build's `homview` first on the PATH, or says what it needs that
//! the suite cannot have: the line before its fence is `<!-- runs -->` or
//! `<!-- needs: ... -->`. A block with neither fails the test, as does a block marked `runs`
//! that does not succeed.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn docs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs")
}

/// The pages of the guide, in its order.
fn pages() -> Vec<PathBuf> {
    let summary = std::fs::read_to_string(docs().join("SUMMARY.md")).unwrap();
    let mut out = Vec::new();
    for l in summary.lines() {
        if let Some(start) = l.find("](") {
            let rest = &l[start + 2..];
            if let Some(end) = rest.find(')') {
                out.push(docs().join(&rest[..end]));
            }
        }
    }
    out
}

/// A shell block: the page, its line, its marker, its text.
struct Block {
    page: PathBuf,
    line: usize,
    marker: Option<String>,
    text: String,
}

fn shell_blocks(page: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(page).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        let fence = lines[k].trim_start();
        let lang = fence.strip_prefix("```").map(str::trim);
        if let Some(lang) = lang {
            let end = (k + 1..lines.len())
                .find(|&j| lines[j].trim_start().starts_with("```"))
                .unwrap_or(lines.len());
            if matches!(lang, "sh" | "bash" | "shell" | "console") {
                let marker = lines[..k]
                    .iter()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .map(|l| l.trim())
                    .filter(|l| l.starts_with("<!--"))
                    .map(str::to_string);
                out.push(Block {
                    page: page.to_path_buf(),
                    line: k + 1,
                    marker,
                    text: lines[k + 1..end].join("\n"),
                });
            }
            k = end + 1;
        } else {
            k += 1;
        }
    }
    out
}

#[test]
fn every_shell_block_of_the_guide_runs_or_says_what_it_needs() {
    let pages = pages();
    assert!(pages.len() >= 15, "{} pages", pages.len());
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_homview"));
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut ran = 0;
    for page in &pages {
        assert!(
            page.exists(),
            "SUMMARY.md lists {} which is missing",
            page.display()
        );
        for b in shell_blocks(page) {
            let at = format!("{}:{}", b.page.display(), b.line);
            match b.marker.as_deref() {
                Some("<!-- runs -->") => {
                    let dir = common::tmpdir("guide", "block");
                    let o = Command::new("bash")
                        .args(["-euo", "pipefail", "-c", &b.text])
                        .current_dir(&*dir)
                        .env("PATH", &path)
                        .output()
                        .unwrap();
                    assert!(
                        o.status.success(),
                        "{at}: the block failed:\n{}\n{}",
                        String::from_utf8_lossy(&o.stdout),
                        String::from_utf8_lossy(&o.stderr)
                    );
                    ran += 1;
                }
                Some(m) if m.starts_with("<!-- needs:") && m.ends_with("-->") => {}
                other => panic!(
                    "{at}: a shell block needs <!-- runs --> or <!-- needs: ... --> before it (found {other:?})"
                ),
            }
        }
    }
    assert!(ran >= 1, "no block of the guide was run");
}
