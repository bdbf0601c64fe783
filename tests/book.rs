//! The user guide built with mdBook (`docs/`, `book.toml`; scripts/test.sh installs mdbook
//! 0.5.4) and looked at in a real browser: every internal link of every page resolves, and
//! headless Chromium renders the first page, the command-line reference and a results page with
//! their navigation (the sidebar lists the guide's chapters) and not blank.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// A tool found on the PATH, or None (a skip outside CI; under CI=true a failure).
fn tool(names: &[&'static str], why: &str) -> Option<&'static str> {
    for &c in names {
        if Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Some(c);
        }
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but no {} ({why})", names[0]);
    }
    eprintln!("skipping the guide check: no {}", names[0]);
    None
}

fn build(out: &Path) -> bool {
    let Some(mdbook) = tool(&["mdbook"], "scripts/test.sh installs mdbook 0.5.4") else {
        return false;
    };
    let o = Command::new(mdbook)
        .arg("build")
        .arg(env!("CARGO_MANIFEST_DIR"))
        .arg("-d")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "mdbook build failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    true
}

/// Every `href="..."` and `src="..."` of an HTML page.
fn references(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["href=\"", "src=\""] {
        let mut rest = html;
        while let Some(k) = rest.find(attr) {
            rest = &rest[k + attr.len()..];
            if let Some(end) = rest.find('"') {
                out.push(rest[..end].to_string());
                rest = &rest[end..];
            }
        }
    }
    out
}

fn html_pages(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "html") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_internal_link_of_the_built_guide_resolves() {
    let out = common::tmpdir("book", "links");
    let book = out.join("book");
    if !build(&book) {
        return;
    }
    let pages = html_pages(&book);
    assert!(pages.len() >= 20, "{} pages", pages.len());
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let html = std::fs::read_to_string(page).unwrap();
        for r in references(&html) {
            let external = r.starts_with("http://")
                || r.starts_with("https://")
                || r.starts_with("mailto:")
                || r.starts_with("data:")
                || r.starts_with('#')
                || r.starts_with("javascript:")
                || r.contains('{');
            if external || r.is_empty() {
                continue;
            }
            let file = r.split(['#', '?']).next().unwrap();
            let target = page.parent().unwrap().join(file);
            checked += 1;
            if !target.exists() {
                broken.push(format!(
                    "{} -> {r}",
                    page.strip_prefix(&book).unwrap().display()
                ));
            }
        }
    }
    assert!(checked > 100, "{checked} links checked");
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

fn headless(browser: &str, page: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args(["--window-size=1280,900"])
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap()
}

#[test]
fn the_guide_renders_in_a_browser_with_its_navigation() {
    let out = common::tmpdir("book", "browser");
    let book = out.join("book");
    if !build(&book) {
        return;
    }
    let Some(browser) = tool(
        &["chromium", "chromium-browser"],
        "scripts/test.sh installs Debian's chromium",
    ) else {
        return;
    };
    for (page, heading) in [
        ("introduction.html", "HomView"),
        ("reference/cli.html", "Command-line reference"),
        ("results.html", "Measured results"),
    ] {
        let path = book.join(page);
        // After the page's scripts ran: the sidebar holds the chapters, the page its heading.
        let dom = headless(browser, &path, &["--dump-dom"]);
        let dom = String::from_utf8_lossy(&dom.stdout);
        for chapter in ["Getting started", "Live streams", "Command line", "Layout"] {
            assert!(
                dom.contains(chapter),
                "{page}: no {chapter:?} in the navigation"
            );
        }
        assert!(dom.contains(heading), "{page}: no heading {heading:?}");
        // A screenshot that is not blank: many colours (text, sidebar, code).
        let shot = out.join(page.replace('/', "-") + ".png");
        let o = headless(
            browser,
            &path,
            &[&format!("--screenshot={}", shot.display())],
        );
        assert!(o.status.success() && shot.exists(), "{page}: no screenshot");
        let img = image::open(&shot).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (1280, 900));
        let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        colours.sort_unstable();
        colours.dedup();
        assert!(
            colours.len() > 20,
            "{page}: {} colours, blank?",
            colours.len()
        );
    }
}
