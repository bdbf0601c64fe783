//! The CPU twin's 2-NN Hamming search (`features::nearest::TrainColumns::nearest`, eight
//! train descriptors a step with AVX-512 where the processor has it) against the loop over one
//! descriptor at a time with the processor's popcount (the search before), in the same run:
//! 2,000 queries against 2,000 train descriptors (a crowded key frame's), half of the queries with a true match (a copy with 5-25 bits flipped),
//! the rest unrelated. Alternating, medians of 9 rounds; prints the ratio. Run: `cargo bench
//! --bench matching`.

use homview::features::nearest::TrainColumns;
use std::time::Instant;

fn main() {
    let n = 2000;
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let train: Vec<[u64; 4]> = (0..n).map(|_| std::array::from_fn(|_| next())).collect();
    let queries: Vec<[u64; 4]> = (0..n)
        .map(|i| {
            if i % 2 == 0 {
                let mut q = train[(i * 7) % n];
                for _ in 0..(5 + next() % 21) {
                    let bit = next() % 256;
                    q[(bit / 64) as usize] ^= 1 << (bit % 64);
                }
                q
            } else {
                std::array::from_fn(|_| next())
            }
        })
        .collect();
    let columns = TrainColumns::new(&train);
    let (mut fast, mut plain) = (Vec::new(), Vec::new());
    for _ in 0..9 {
        let t = Instant::now();
        let a: Vec<_> = queries.iter().map(|q| columns.nearest(q)).collect();
        fast.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let b: Vec<_> = queries.iter().map(|q| columns.nearest_in_turn(q)).collect();
        plain.push(t.elapsed().as_secs_f64());
        assert_eq!(a, b, "the two searches disagree");
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (f, p) = (median(fast), median(plain));
    let pairs = (n * n) as f64;
    println!(
        "2-NN of {n} queries among {n}: dispatched {:.2} ms ({:.0} M pairs/s), one at a time {:.2} ms ({:.0} M pairs/s), ratio {:.3}",
        f * 1e3,
        pairs / f / 1e6,
        p * 1e3,
        pairs / p / 1e6,
        f / p
    );
}
