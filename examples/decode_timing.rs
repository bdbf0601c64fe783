//! Decoding a sequence's JPEGs as HomView does (`io::frames::decode_image`) beside `image`'s own
//! decode + RGBA conversion, alternating, in one run: `cargo run --release --example
//! decode_timing -- SEQ_DIR [ROUNDS]`.

use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(args.get(1).expect("usage: decode_timing SEQ_DIR [ROUNDS]"));
    let rounds: usize = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(3);
    let mut files: Vec<_> = std::fs::read_dir(dir.join("img1"))
        .expect("img1")
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    let (mut ours, mut theirs) = (0.0, 0.0);
    for _ in 0..rounds {
        let t = Instant::now();
        for f in &files {
            std::hint::black_box(homview::io::frames::decode_image(f, None).expect("decode"));
        }
        ours += t.elapsed().as_secs_f64();
        let t = Instant::now();
        for f in &files {
            let bytes = std::fs::read(f).expect("read");
            let img = image::load_from_memory(&bytes).expect("decode").to_rgba8();
            std::hint::black_box(img);
        }
        theirs += t.elapsed().as_secs_f64();
    }
    let n = (rounds * files.len()) as f64;
    println!(
        "{} frames x {rounds}: decode_image {:.2} ms a frame, image + to_rgba8 {:.2} ms a frame, ratio {:.3}",
        files.len(),
        ours / n * 1e3,
        theirs / n * 1e3,
        ours / theirs
    );
}
