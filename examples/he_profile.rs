//! Where the CPU twins' key-frame HE time goes (one synthetic frame pair, 1920x1080 unless a
//! size is given): `cargo run --release --example he_profile [-- WxH]`.

use std::time::Instant;

use homview::features::brief::{describe_cpu, pattern_table, smooth_cpu, MARGIN};
use homview::features::fast::{fast_scores_cpu, select_cpu};
use homview::features::pyramid::{pack_rgba, pyramid_cpu};
use homview::features::{extract_cpu, FeatureConfig};

fn main() {
    let (w, h) = std::env::args()
        .nth(1)
        .and_then(|s| {
            let (a, b) = s.split_once('x')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .unwrap_or((1920usize, 1080usize));
    let root = std::env::temp_dir().join("homview-he-profile");
    let cfg =
        homview::synth::SynthConfig::new(homview::synth::Preset::Jerky, 1, 2, w as u32, h as u32);
    let s = homview::synth::generate(&cfg, &root).expect("synth");
    let f = homview::io::frames::decode_image(&s.dir.join("img1/000001.jpg"), None).expect("frame");
    let rgba = pack_rgba(&f.rgba);
    let fb =
        homview::io::frames::decode_image(&s.dir.join("img1/000002.jpg"), None).expect("frame");
    let rgba_b = pack_rgba(&fb.rgba);
    let fc = FeatureConfig::default();
    let first = fc.first_level_for(w);
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    for _ in 0..3 {
        let t = Instant::now();
        let pyr = pyramid_cpu(&rgba, w, h, first + fc.levels);
        let t_pyr = ms(t);
        let table = pattern_table();
        let (mut t_fast, mut t_sel, mut t_smooth, mut t_desc) = (0.0, 0.0, 0.0, 0.0);
        for img in pyr.levels.iter().skip(first) {
            let t = Instant::now();
            let scores = fast_scores_cpu(img, fc.threshold);
            t_fast += ms(t);
            let t = Instant::now();
            let c = select_cpu(&scores, img.width, img.height, fc.cell, MARGIN);
            t_sel += ms(t);
            let t = Instant::now();
            let sm = smooth_cpu(img);
            t_smooth += ms(t);
            let t = Instant::now();
            let _d: Vec<_> = c
                .iter()
                .map(|c| describe_cpu(img, &sm, c, &table))
                .collect();
            t_desc += ms(t);
        }
        let t = Instant::now();
        let feats = extract_cpu(&rgba, w, h, &fc);
        let t_all = ms(t);
        let t = Instant::now();
        let _m = homview::features::matcher::match_cpu(&feats.descriptors, &feats.descriptors);
        let t_match = ms(t);
        // The host part of a pair's estimate: ratio + mutual check, then RANSAC.
        let fb = extract_cpu(&rgba_b, w, h, &fc);
        let fwd = homview::features::matcher::match_cpu(&feats.descriptors, &fb.descriptors);
        let t = Instant::now();
        let pairs = homview::features::matcher::filter_matches(
            &fwd,
            &feats.descriptors,
            &fb.descriptors,
            0.8,
            64,
        );
        let t_filter = ms(t);
        let src: Vec<_> = pairs
            .iter()
            .map(|&(i, _)| (feats.keypoints[i].x as f64, feats.keypoints[i].y as f64))
            .collect();
        let dst: Vec<_> = pairs
            .iter()
            .map(|&(_, j)| (fb.keypoints[j].x as f64, fb.keypoints[j].y as f64))
            .collect();
        let t = Instant::now();
        let r = homview::geometry::ransac::ransac(
            &src,
            &dst,
            &homview::geometry::ransac::RansacConfig::for_size(w, h, 2.0),
        );
        let t_ransac = ms(t);
        println!(
            "pyramid {t_pyr:.1}  fast {t_fast:.1}  select {t_sel:.1}  smooth {t_smooth:.1}  describe (serial) {t_desc:.1}  | extract_cpu {t_all:.1}  match {t_match:.1}  filter {t_filter:.1}  ransac {t_ransac:.1} ms ({} features, {} matches, {} inliers, {} iterations)",
            feats.keypoints.len(),
            pairs.len(),
            r.as_ref().map_or(0, |r| r.count),
            r.as_ref().map_or(0, |r| r.iterations)
        );
    }
}
