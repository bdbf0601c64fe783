//! The evaluation of a crowd far beyond any dense table: N objects a frame (entering, leaving,
//! drifting) over F frames, a tracker that follows them with jitter, misses, false boxes and
//! id swaps, scored by `evaluate_sequence`; prints the figures, the time and the peak memory.
//!
//!     cargo run --release --example eval_crowd -- 25000 240

use std::time::Instant;

use homview::detection::TrackRow;
use homview::eval::{evaluate_sequence, Protocol};
use homview::geometry::BoxLTWH;
use homview::io::mot::GtBox;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("usage: eval_crowd OBJECTS FRAMES"))
        .collect();
    let (n, frames) = (
        args.first().copied().unwrap_or(25_000),
        args.get(1).copied().unwrap_or(240),
    );
    // Objects spread so that about as many overlap a box as in a dense aerial crowd.
    let extent = (n as f64).sqrt() * 40.0;
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut unit = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut gt, mut res) = (Vec::new(), Vec::new());
    // Each object lives on a random interval; a new one takes its place: ~n a frame.
    let mut next_id = 1u32;
    for _ in 0..n {
        let mut f0 = 1u32;
        while f0 <= frames as u32 {
            let len = 20 + (unit() * frames as f64) as u32;
            let f1 = (f0 + len).min(frames as u32);
            let (x, y) = (unit() * extent, unit() * extent);
            let (vx, vy) = (unit() * 4.0 - 2.0, unit() * 4.0 - 2.0);
            let (w, h) = (10.0 + unit() * 20.0, 10.0 + unit() * 20.0);
            let id = next_id;
            next_id += 1;
            for f in f0..=f1 {
                let t = (f - f0) as f64;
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
                    continue;
                }
                let tid = if id.is_multiple_of(9) && t > len as f64 / 2.0 {
                    id + 50_000_000
                } else {
                    id
                };
                let jitter = BoxLTWH {
                    left: bbox.left + unit() * 6.0 - 3.0,
                    top: bbox.top + unit() * 6.0 - 3.0,
                    ..bbox
                };
                res.push(TrackRow {
                    frame: f,
                    id: tid,
                    bbox: jitter,
                    score: 1.0,
                    class: 1,
                });
            }
            f0 = f1 + 1;
        }
    }
    let per_frame = gt.len() as f64 / frames as f64;
    println!(
        "{} ground-truth ids, {:.0} boxes a frame ({} in all), {} tracker boxes",
        next_id - 1,
        per_frame,
        gt.len(),
        res.len()
    );
    let t = Instant::now();
    let r = evaluate_sequence("crowd", &gt, &res, frames, Protocol::Default).expect("evaluate");
    let m = r.stats.summary();
    println!(
        "evaluated in {:.1} s: HOTA {:.3} MOTA {:.3} IDF1 {:.3} IDSW {}; peak memory {} MiB",
        t.elapsed().as_secs_f64(),
        m.hota,
        m.mota,
        m.idf1,
        m.idsw,
        peak_rss_mib()
    );
}

/// Peak resident memory of this process, MiB (Linux; 0 elsewhere).
fn peak_rss_mib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb / 1024)
}
