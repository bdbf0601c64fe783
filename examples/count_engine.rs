//! Engine counters and wall time of offline `track_sequence` over the given sequences on the GPU:
//! `cargo run --release --example count_engine -- SEQ_DIR...` (the before/after figures of issue 20).
fn main() -> anyhow::Result<()> {
    let compute = homview::gpu::Compute::open(homview::gpu::Backend::Gpu, None)?;
    let mut frames = 0;
    let t = std::time::Instant::now();
    for dir in std::env::args().skip(1) {
        let seq = homview::io::Sequence::open(std::path::Path::new(&dir))?;
        let (_rows, s) = homview::run::track_sequence(
            &compute,
            &seq,
            &homview::track::TrackOptions::default(),
            &mut |_, _| {},
        )?;
        frames += s.frames;
    }
    let c = compute.gpu().unwrap().process_counters();
    println!(
        "frames {frames} wall {:.2} s {:?} submissions/frame {:.2} readbacks/frame {:.2}",
        t.elapsed().as_secs_f64(),
        c,
        c.submissions as f64 / frames as f64,
        c.readbacks as f64 / frames as f64
    );
    Ok(())
}
