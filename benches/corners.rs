//! FAST-9 scores on the CPU (`features::fast::fast_scores_cpu`: rows in parallel, each screened
//! 32 pixels a step with AVX2 where the processor has it) against the same rows scored one pixel
//! at a time (`fast_scores_unscreened`, the code before), in the same run, on the bundled aerial photograph
//! (`assets/aero1.jpg`, grey) at the default threshold and at a low one (a texture-poor frame's).
//! Then rotated BRIEF over that image's selected corners (`brief::describe_cpu_by_offsets`, the
//! pattern as index offsets) against `brief::describe_cpu` (by coordinates, the code before).
//! Alternating, medians of 9 rounds; prints the ratios. Run: `cargo bench --bench corners`.

use homview::features::brief::{
    describe_cpu, describe_cpu_by_offsets, pattern_table, smooth_cpu, PatternOffsets, MARGIN,
};
use homview::features::fast::{fast_scores_cpu, fast_scores_unscreened, select_cpu};
use homview::features::GrayImage;
use std::time::Instant;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/aero1.jpg");
    let grey = image::open(&path).expect("assets/aero1.jpg").to_luma8();
    let img = GrayImage {
        width: grey.width() as usize,
        height: grey.height() as usize,
        data: grey.into_raw(),
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for threshold in [20, 5] {
        let (mut fast, mut plain) = (Vec::new(), Vec::new());
        for _ in 0..9 {
            let t = Instant::now();
            let a = fast_scores_cpu(&img, threshold);
            fast.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let b = fast_scores_unscreened(&img, threshold);
            plain.push(t.elapsed().as_secs_f64());
            assert_eq!(a, b, "the two disagree");
        }
        let (f, p) = (median(fast), median(plain));
        println!(
            "FAST-9 at threshold {threshold}, {}x{}: {:.2} ms against {:.2} ms unscreened, ratio {:.3}",
            img.width,
            img.height,
            f * 1e3,
            p * 1e3,
            f / p
        );
    }
    let scores = fast_scores_cpu(&img, 20);
    let corners: Vec<_> = select_cpu(&scores, img.width, img.height, 32, MARGIN)
        .into_iter()
        .filter(|c| c.score > 0)
        .collect();
    let smooth = smooth_cpu(&img);
    let table = pattern_table();
    let (mut fast, mut plain) = (Vec::new(), Vec::new());
    for _ in 0..9 {
        let t = Instant::now();
        let offsets = PatternOffsets::new(&table, smooth.width);
        let a: Vec<_> = corners
            .iter()
            .map(|c| describe_cpu_by_offsets(&img, &smooth, c, &table, &offsets))
            .collect();
        fast.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let b: Vec<_> = corners
            .iter()
            .map(|c| describe_cpu(&img, &smooth, c, &table))
            .collect();
        plain.push(t.elapsed().as_secs_f64());
        assert_eq!(a, b, "the two descriptors disagree");
    }
    let (f, p) = (median(fast), median(plain));
    println!(
        "BRIEF of {} corners: {:.3} ms by offsets (the offsets made included) against {:.3} ms by coordinates, ratio {:.3}",
        corners.len(),
        f * 1e3,
        p * 1e3,
        f / p
    );
}
