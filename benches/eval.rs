//! Scoring speed: 1000 frames with 100 objects per frame (HOTA + CLEAR + Identity).
//! Run: `cargo bench --bench eval`. Prints the time per full evaluation (median of 5), then
//! the metrics alone with every matching solved by the sparse solver against the dense one
//! (SciPy's order, what every frame here gets by default), alternating, as a ratio.

use homview::detection::TrackRow;
use homview::eval::{evaluate_sequence, Protocol};
use homview::geometry::BoxLTWH;
use homview::io::mot::GtBox;

fn main() {
    let frames = 1000u32;
    let objects = 100u32;
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    // Objects live 100 frames each, 100 alive at a time; the tracker jitters boxes, misses 5%,
    // adds 5% false positives and swaps an id now and then.
    let mut gt = Vec::new();
    let mut res = Vec::new();
    for slot in 0..objects {
        let mut id = slot + 1;
        let (mut x, mut y) = (rnd() * 1800.0, rnd() * 1000.0);
        for f in 1..=frames {
            if f % 100 == slot % 100 {
                id += objects;
                x = rnd() * 1800.0;
                y = rnd() * 1000.0;
            }
            x += rnd() * 4.0 - 2.0;
            y += rnd() * 4.0 - 2.0;
            let b = BoxLTWH {
                left: x,
                top: y,
                width: 40.0,
                height: 30.0,
            };
            gt.push(GtBox {
                frame: f,
                id,
                bbox: b,
                flag: 1,
                class: 4,
                visibility: 1.0,
            });
            if rnd() > 0.05 {
                let tid = if rnd() < 0.002 { id + 100_000 } else { id };
                let j = BoxLTWH {
                    left: x + rnd() * 6.0 - 3.0,
                    top: y + rnd() * 6.0 - 3.0,
                    ..b
                };
                res.push(TrackRow {
                    frame: f,
                    id: tid,
                    bbox: j,
                    score: 1.0,
                    class: 4,
                });
            }
            if rnd() < 0.05 {
                let fp = BoxLTWH {
                    left: rnd() * 1800.0,
                    top: rnd() * 1000.0,
                    width: 40.0,
                    height: 30.0,
                };
                res.push(TrackRow {
                    frame: f,
                    id: 500_000 + f * 1000 + slot,
                    bbox: fp,
                    score: 0.5,
                    class: 4,
                });
            }
        }
    }
    gt.sort_by_key(|g| g.frame);
    res.sort_by_key(|r| r.frame);
    // HOMVIEW_BENCH_DUMP=DIR writes the same data as a MOTChallenge tree, to time TrackEval on
    // it (scripts/trackeval_compare.py).
    if let Ok(dir) = std::env::var("HOMVIEW_BENCH_DUMP") {
        let root = std::path::Path::new(&dir);
        let seq = root.join("gt").join("bench");
        let gt_text: String = gt
            .iter()
            .map(|g| {
                let b = g.bbox;
                format!(
                    "{},{},{},{},{},{},1,1,1\n",
                    g.frame, g.id, b.left, b.top, b.width, b.height
                )
            })
            .collect();
        homview::io::write_atomic(&seq.join("gt").join("gt.txt"), gt_text.as_bytes())
            .expect("write gt");
        let ini = format!(
            "[Sequence]\nname=bench\nimDir=img1\nframeRate=30\nseqLength={frames}\nimWidth=1920\nimHeight=1080\nimExt=.jpg\n"
        );
        homview::io::write_atomic(&seq.join("seqinfo.ini"), ini.as_bytes()).expect("write ini");
        homview::io::write_mot_results(&root.join("res").join("bench.txt"), &res)
            .expect("write res");
    }
    let mut times = Vec::new();
    let mut hota = 0.0;
    for _ in 0..5 {
        let t = std::time::Instant::now();
        let r = evaluate_sequence("bench", &gt, &res, frames as usize, Protocol::Default)
            .expect("valid");
        times.push(t.elapsed().as_secs_f64());
        hota = r.stats.summary().hota;
    }
    times.sort_by(f64::total_cmp);
    println!(
        "eval: {} frames, {} gt rows, {} tracker rows: median {:.1} ms (min {:.1}, max {:.1}); HOTA {:.4}",
        frames,
        gt.len(),
        res.len(),
        times[2] * 1e3,
        times[0] * 1e3,
        times[4] * 1e3,
        hota
    );
    // The matchings: the sparse solver forced against the dense one on the same data.
    let frame_rows = |f: u32| homview::eval::data::FramePrep {
        gt: gt.iter().filter(|g| g.frame == f).collect(),
        tracker: res.iter().filter(|r| r.frame == f).collect(),
    };
    let prep: Vec<_> = (1..=frames).map(frame_rows).collect();
    let mut data = homview::eval::data::build(&prep, "bench").expect("valid");
    let mut ratios = Vec::new();
    for _ in 0..5 {
        data.dense_limit = homview::eval::sparse::DENSE_LIMIT;
        let t = std::time::Instant::now();
        let dense = homview::eval::Stats::compute(&data);
        let t_dense = t.elapsed().as_secs_f64();
        data.dense_limit = 0;
        let t = std::time::Instant::now();
        let sparse = homview::eval::Stats::compute(&data);
        let t_sparse = t.elapsed().as_secs_f64();
        assert_eq!(
            format!("{dense:?}"),
            format!("{sparse:?}"),
            "the two solvers disagree"
        );
        ratios.push(t_sparse / t_dense);
    }
    ratios.sort_by(f64::total_cmp);
    println!(
        "metrics with the sparse solver / the dense one: median {:.3} (min {:.3}, max {:.3}), same figures",
        ratios[2], ratios[0], ratios[4]
    );
}
