//! Every reader fed random and mutated inputs: each must give a clean error or valid output,
//! never a panic. 1,000 inputs per reader by default (CI); the long run is
//! `HOMVIEW_FUZZ_N=100000 cargo test --release --test fuzz_readers -- --nocapture`
//! (seeded: HOMVIEW_TEST_SEED picks other inputs).

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use common::TestRng;

const TOKENS: &[&str] = &[
    "",
    " ",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "3e38",
    "-3e38",
    "1e-320",
    "-0",
    "0",
    "-1",
    "1",
    "2",
    "0.5",
    "1.5",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "99999999999999999999999999",
    "abc",
    "0x10",
    "1,2",
    "\u{feff}",
    "\u{0}",
    "\u{7}",
    "é",
    "[",
    "]",
    "=",
    "\"",
    "#",
    "1e12",
    "100000000",
    "-100000000",
];

fn iterations() -> usize {
    std::env::var("HOMVIEW_FUZZ_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000)
}

/// A mutation of `base`: fields replaced by odd tokens, lines duplicated, dropped or cut,
/// separators swapped, bytes inserted.
fn mutate(rng: &mut TestRng, base: &str) -> Vec<u8> {
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    let rounds = 1 + rng.next_u32() as usize % 4;
    for _ in 0..rounds {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let li = rng.next_u32() as usize % lines.len();
        match rng.next_u32() % 8 {
            0..=2 => {
                // Replace one field (comma- or '='-separated) by a token.
                let sep = if lines[li].contains(',') { ',' } else { '=' };
                let mut parts: Vec<String> = lines[li].split(sep).map(str::to_string).collect();
                let k = rng.next_u32() as usize % parts.len();
                parts[k] = TOKENS[rng.next_u32() as usize % TOKENS.len()].to_string();
                lines[li] = parts.join(&sep.to_string());
            }
            3 => {
                let l = lines[li].clone();
                lines.insert(li, l);
            }
            4 => {
                lines.remove(li);
            }
            5 => {
                let cut = rng.next_u32() as usize % (lines[li].len() + 1);
                let mut l = lines[li].clone();
                while !l.is_char_boundary(cut.min(l.len())) {
                    l.pop();
                }
                l.truncate(cut.min(l.len()));
                lines[li] = l;
            }
            6 => {
                let seps = [",", " ", "\t", ";", ",,", ", "];
                lines[li] = lines[li].replace(',', seps[rng.next_u32() as usize % seps.len()]);
            }
            _ => {
                // Append extra fields.
                let t = TOKENS[rng.next_u32() as usize % TOKENS.len()];
                lines[li].push(',');
                lines[li].push_str(t);
            }
        }
    }
    let mut bytes = lines.join("\n").into_bytes();
    if rng.next_u32().is_multiple_of(10) {
        // A raw byte anywhere (may break UTF-8).
        let at = rng.next_u32() as usize % (bytes.len() + 1);
        bytes.insert(at, (rng.next_u32() & 0xff) as u8);
    }
    bytes
}

/// Feeds `iterations()` mutations of `bases` to `read` through a file; counts panics, errors
/// and accepted inputs. `check` validates what was accepted.
fn fuzz<T>(
    name: &str,
    bases: &[&str],
    read: impl Fn(&Path) -> Result<T, String>,
    check: impl Fn(&T) -> bool,
) {
    let mut rng = TestRng::fresh();
    let dir = common::tmpdir("fuzz", name);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("input.txt");
    let (mut panics, mut errors, mut ok, mut bad_ok) = (0, 0, 0, 0);
    let n = iterations();
    for i in 0..n {
        let base = bases[i % bases.len()];
        let input = if i.is_multiple_of(50) {
            (0..rng.next_u32() % 200)
                .map(|_| (rng.next_u32() & 0xff) as u8)
                .collect()
        } else {
            mutate(&mut rng, base)
        };
        std::fs::write(&file, &input).unwrap();
        match catch_unwind(AssertUnwindSafe(|| read(&file))) {
            Err(_) => {
                panics += 1;
                eprintln!("{name}: panic on {:?}", String::from_utf8_lossy(&input));
            }
            Ok(Err(_)) => errors += 1,
            Ok(Ok(v)) => {
                ok += 1;
                if !check(&v) {
                    bad_ok += 1;
                    eprintln!(
                        "{name}: accepted bad output from {:?}",
                        String::from_utf8_lossy(&input)
                    );
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{name}: {n} inputs, {ok} accepted, {errors} clean errors, {panics} panics");
    assert_eq!(panics, 0, "{name}: panics");
    assert_eq!(bad_ok, 0, "{name}: accepted inputs with invalid output");
    assert!(
        ok > 0 && errors > 0,
        "{name}: the mutations must hit both paths"
    );
}

fn finite_box(b: &homview::geometry::BoxLTWH) -> bool {
    [b.left, b.top, b.width, b.height]
        .iter()
        .all(|v| v.is_finite() && v.abs() <= 1e6)
        && b.width >= 0.0
        && b.height >= 0.0
}

const DET: &str =
    "1,-1,10,20,30,40,0.9,1,-1,-1\n2,-1,11.5,20,30,40,0.4,4,-1,-1\n3,-1,0,0,5,5,0.2\n";
const GT: &str = "1,1,10,20,30,40,1,1,1\n2,1,11,20,30,40,1,1,0.5\n2,2,50,60,10,10,0,4,1\n";
const RES: &str = "1,1,10,20,30,40,0.9,-1,-1,-1\n2,1,11,20,30,40,0.8,-1,-1,-1\n";

#[test]
fn detection_gt_and_results_readers() {
    fuzz(
        "det",
        &[DET],
        |p| homview::io::read_detections(p, Some(10)).map_err(|e| e.to_string()),
        |r| {
            r.rows.iter().all(|d| {
                finite_box(&d.bbox) && d.bbox.width > 0.0 && (0.0..=1.0).contains(&d.score)
            }) && r.rows.iter().all(|d| (1..=10).contains(&d.frame))
        },
    );
    fuzz(
        "gt",
        &[GT],
        |p| homview::io::read_gt(p, None).map_err(|e| e.to_string()),
        |r| r.rows.iter().all(|g| finite_box(&g.bbox) && g.frame >= 1),
    );
    fuzz(
        "results",
        &[RES],
        |p| homview::io::read_results(p, Some(5)).map_err(|e| e.to_string()),
        |r| {
            r.rows
                .iter()
                .all(|t| finite_box(&t.bbox) && (1..=5).contains(&t.frame))
        },
    );
    fuzz(
        "visdrone",
        &["1,1,10,20,30,40,1,4,0,0\n2,1,11,20,30,40,1,4,0,1\n"],
        |p| homview::io::visdrone::read_annotations(p).map_err(|e| e.to_string()),
        |r| r.rows.iter().all(|g| finite_box(&g.bbox)),
    );
    fuzz(
        "uavdt",
        &["1,1,10,20,30,40,1,1,1\n2,1,11,20,30,40,1,1,2\n"],
        |p| homview::io::uavdt::read_annotations(p).map_err(|e| e.to_string()),
        |r| r.rows.iter().all(|g| finite_box(&g.bbox)),
    );
}

#[test]
fn seqinfo_homography_and_embeddings_readers() {
    fuzz(
        "seqinfo",
        &["[Sequence]\nname=a\nimDir=img1\nframeRate=30\nseqLength=5\nimWidth=64\nimHeight=48\nimExt=.jpg\n"],
        |p| homview::io::SeqInfo::read(p).map_err(|e| e.to_string()),
        |s| s.length >= 1 && s.width.is_none_or(|w| w >= 1) && s.frame_rate.is_none_or(|r| r > 0.0),
    );
    fuzz(
        "homography.txt",
        &["1,1,0,0,0,1,0,0,0,1\n2,1.01,0.001,-3,0,0.99,2,0,0,1\n"],
        |p| homview::io::read_homography_txt(p).map_err(|e| e.to_string()),
        |hs| hs.iter().all(|h| h.is_finite()),
    );
    fuzz(
        "embeddings",
        &["1,10,20,30,40,0.1,0.2,0.3\n2,11,20,30,40,0.3,0.2,0.1\n"],
        |p| homview::appearance::embeddings::Embeddings::read(p).map_err(|e| e.to_string()),
        |e| e.dim >= 1,
    );
}

#[test]
fn settings_reader() {
    let defaults = homview::Config::documented_defaults();
    let small = "[track]\nhigh_score = 0.6\nlost_buffer = 40\n[fhe]\nh = 5\ninterp = \"fit\"\n";
    fuzz(
        "config",
        &[&defaults, small],
        |p| {
            let text = std::fs::read_to_string(p).map_err(|e| e.to_string())?;
            homview::Config::from_toml_str(&text).map_err(|e| e.to_string())
        },
        |c| c.validate().is_ok(),
    );
}
