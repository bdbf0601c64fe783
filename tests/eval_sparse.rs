//! The evaluation on the pairs of boxes that overlap: the same figures as the dense tables
//! TrackEval keeps (on the TUD fixture and on random crowds, with the sparse solver forced
//! everywhere), and a crowd far beyond any dense table scored in memory linear in the boxes.

mod common;

use std::path::Path;

use homview::detection::TrackRow;
use homview::eval::data::{build, FramePrep};
use homview::eval::sparse::DENSE_LIMIT;
use homview::eval::{evaluate_sequence, Protocol, SeqData, Stats};
use homview::geometry::BoxLTWH;
use homview::io::mot::GtBox;

/// The statistics of `d` solved densely (as TrackEval) and on the pairs alone.
fn both_ways(mut d: SeqData) -> (Stats, Stats) {
    d.dense_limit = DENSE_LIMIT;
    let dense = Stats::compute(&d);
    d.dense_limit = 0;
    (dense, Stats::compute(&d))
}

fn seq_data(gt: &[GtBox], res: &[TrackRow], frames: usize) -> SeqData {
    let prep: Vec<FramePrep> = (1..=frames as u32)
        .map(|f| FramePrep {
            gt: gt.iter().filter(|g| g.frame == f && g.flag != 0).collect(),
            tracker: res.iter().filter(|r| r.frame == f).collect(),
        })
        .collect();
    build(&prep, "test").unwrap()
}

/// `n` objects drifting over `frames` frames in a `extent` square, each on an interval, and a
/// tracker that follows them with jitter, swaps some ids, and adds false boxes.
fn crowd(
    rng: &mut common::TestRng,
    n: usize,
    frames: u32,
    extent: f64,
) -> (Vec<GtBox>, Vec<TrackRow>) {
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let (mut gt, mut res) = (Vec::new(), Vec::new());
    for id in 1..=n as u32 {
        let (x, y) = (unit() * extent, unit() * extent);
        let (vx, vy) = (unit() * 4.0 - 2.0, unit() * 4.0 - 2.0);
        let (w, h) = (8.0 + unit() * 20.0, 8.0 + unit() * 20.0);
        let start = (unit() * frames as f64 * 0.5) as u32 + 1;
        let end = (start + (unit() * frames as f64) as u32).min(frames);
        let swap_at = start + (unit() * (end - start + 1) as f64) as u32;
        for f in start..=end {
            let t = (f - start) as f64;
            let bbox = BoxLTWH {
                left: x + vx * t,
                top: y + vy * t,
                width: w,
                height: h,
            };
            gt.push(GtBox {
                frame: f,
                id,
                bbox,
                flag: 1,
                class: 1,
                visibility: 1.0,
            });
            if unit() < 0.1 {
                continue; // missed
            }
            // Ids swap between neighbours in id order now and then.
            let tid = if f >= swap_at && id.is_multiple_of(7) {
                id + n as u32
            } else {
                id
            };
            res.push(TrackRow {
                frame: f,
                id: tid,
                bbox: BoxLTWH {
                    left: bbox.left + unit() * 6.0 - 3.0,
                    top: bbox.top + unit() * 6.0 - 3.0,
                    ..bbox
                },
                score: 1.0,
                class: 1,
            });
        }
    }
    for f in 1..=frames {
        for k in 0..(n / 20) as u32 {
            res.push(TrackRow {
                frame: f,
                id: 10 * n as u32 + k + 1,
                bbox: BoxLTWH {
                    left: unit() * extent,
                    top: unit() * extent,
                    width: 10.0,
                    height: 10.0,
                },
                score: 0.5,
                class: 1,
            });
        }
    }
    (gt, res)
}

#[test]
fn the_pairs_alone_give_the_dense_figures_on_the_fixture_and_on_random_crowds() {
    let tud = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/motmetrics-tud");
    for seq in ["TUD-Campus", "TUD-Stadtmitte"] {
        let gt = homview::io::read_gt(&tud.join("gt").join(seq).join("gt/gt.txt"), None)
            .unwrap()
            .rows;
        let res = homview::io::read_results(&tud.join("res").join(format!("{seq}.txt")), None)
            .unwrap()
            .rows;
        let frames = gt.iter().map(|g| g.frame).max().unwrap() as usize;
        let (dense, sparse) = both_ways(seq_data(&gt, &res, frames));
        assert!(dense.clear.tp > 100, "{seq}: the fixture was not read");
        assert_eq!(format!("{dense:?}"), format!("{sparse:?}"), "{seq}");
    }
    let mut rng = common::TestRng::fresh();
    for (n, extent) in [(40, 120.0), (150, 200.0), (400, 300.0)] {
        let (gt, res) = crowd(&mut rng, n, 30, extent);
        let (dense, sparse) = both_ways(seq_data(&gt, &res, 30));
        assert!(
            dense.clear.idsw > 0 && dense.clear.fp > 0,
            "{n}: not a test of anything"
        );
        assert_eq!(format!("{dense:?}"), format!("{sparse:?}"), "{n} objects");
    }
}

/// Peak resident memory of this process so far, bytes (Linux).
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: u64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

#[test]
fn a_crowd_far_beyond_any_dense_table_is_scored_in_memory_linear_in_the_boxes() {
    // 12,000 objects on intervals over 120 frames, more than 4,000 a frame: a dense evaluation
    // would hold 16 million pairs a frame and a 12,000 x 13,700 id table per metric.
    let mut rng = common::TestRng::fresh();
    let (gt, res) = crowd(&mut rng, 12_000, 120, 4000.0);
    let per_frame = gt.iter().filter(|g| g.frame == 60).count();
    assert!(per_frame > 4_000, "{per_frame} objects in frame 60");
    let r = evaluate_sequence("crowd", &gt, &res, 120, Protocol::Default).unwrap();
    let m = r.stats.summary();
    assert!(
        m.mota > 0.5 && m.mota < 1.0 && m.hota > 0.3 && m.idf1 > 0.5,
        "{m:?}"
    );
    if let Some(peak) = peak_rss() {
        assert!(peak < 2 << 30, "peak memory {} MiB", peak >> 20);
    }
}
