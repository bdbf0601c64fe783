//! `homview eval --html`: a self-contained page (nothing fetched), opened in headless Chromium
//! (Debian's `chromium`, which scripts/test.sh installs): the screenshot is not blank, the page's
//! script ran without an error, and the gallery holds crops of the switches.

mod common;

use std::path::Path;
use std::process::Command;

/// Debian's Chromium, or None (a skip outside CI; under CI=true a failure).
fn chromium() -> Option<&'static str> {
    for c in ["chromium", "chromium-browser"] {
        if Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Some(c);
        }
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but no chromium (scripts/test.sh installs Debian's chromium)");
    }
    eprintln!("skipping the browser check: no chromium");
    None
}

fn headless(browser: &str, page: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args(["--window-size=1100,1400"])
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap()
}

#[test]
fn the_html_report_is_self_contained_and_renders_in_a_browser() {
    let root = common::tmpdir("html", "report");
    let gt = root.join("gt");
    for (p, seed) in [("pan", "61"), ("jerky", "62")] {
        common::homview_ok(&[
            "synth",
            "--preset",
            p,
            "--seed",
            seed,
            "--frames",
            "40",
            "--size",
            "320x240",
            "--hard-detector",
            "--out",
            gt.to_str().unwrap(),
        ]);
    }
    // Plain IoU association, so there are switches to show.
    let res = root.join("res");
    let seqs: Vec<String> = std::fs::read_dir(&gt)
        .unwrap()
        .map(|e| e.unwrap().path().to_string_lossy().to_string())
        .filter(|p| !p.contains("/."))
        .collect();
    let mut args = vec!["track"];
    args.extend(seqs.iter().map(String::as_str));
    args.extend(["--no-hmf", "--no-vcil", "--out-dir", res.to_str().unwrap()]);
    common::homview_ok(&args);
    let page = root.join("report.html");
    common::homview_ok(&[
        "eval",
        "--gt-root",
        gt.to_str().unwrap(),
        "--res-dir",
        res.to_str().unwrap(),
        "--html",
        page.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: no external resource of any kind.
    for external in ["src=\"http", "href=\"http", "<link", "@import", "url(http"] {
        assert!(!html.contains(external), "{external} in the page");
    }
    assert!(html.contains("<table class=\"metrics\"") && html.matches("<svg").count() == 2);
    let crops = html.matches("data:image/png;base64,").count();
    let switches = html.matches("<div class=\"switch\">").count();
    assert!(
        switches > 0 && crops >= switches,
        "{switches} switches, {crops} crops"
    );
    let Some(browser) = chromium() else { return };
    // The script ran to its end and reported no error.
    let dom = headless(browser, &page, &["--dump-dom"]);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("data-ready=\"1\""),
        "the page's script did not finish"
    );
    assert!(
        dom.contains("<pre id=\"errors\"></pre>"),
        "script errors on the page"
    );
    // The screenshot is not blank: many colours, much of it not white.
    let shot = root.join("report.png");
    let o = headless(
        browser,
        &page,
        &[&format!("--screenshot={}", shot.display())],
    );
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    let mut colours = std::collections::HashSet::new();
    let mut inked = 0usize;
    for p in img.pixels() {
        colours.insert(p.0);
        if p.0.iter().any(|&c| c < 200) {
            inked += 1;
        }
    }
    let share = inked as f64 / (img.width() * img.height()) as f64;
    assert!(
        colours.len() > 200 && share > 0.05,
        "{} colours, {share:.3} inked",
        colours.len()
    );
}
