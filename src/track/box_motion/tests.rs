//! The camera motion from the boxes on synthetic pairs: a pan, turn and zoom among false boxes,
//! the static half carrying it, a lattice, too few or disagreeing boxes.

use super::*;
use rand::{Rng, SeedableRng};

fn point(x: f64, y: f64, size: f64) -> BoxPoint {
    BoxPoint {
        x,
        y,
        size,
        class: 1,
        weight: 1.0,
    }
}

fn moved(m: &Similarity, p: &BoxPoint) -> BoxPoint {
    let (x, y) = m.apply(p.x, p.y);
    BoxPoint {
        x,
        y,
        size: p.size * m.scale(),
        ..*p
    }
}

#[test]
fn a_pan_with_a_turn_and_a_zoom_is_found_among_noise_and_false_boxes() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(46);
    let truth = Similarity {
        a: 1.02 * 0.03f64.cos(),
        b: 1.02 * 0.03f64.sin(),
        tx: -31.0,
        ty: 12.0,
    };
    let src: Vec<BoxPoint> = (0..60)
        .map(|_| {
            point(
                rng.random_range(40.0..900.0),
                rng.random_range(40.0..500.0),
                rng.random_range(15.0..40.0),
            )
        })
        .collect();
    let mut dst: Vec<BoxPoint> = src
        .iter()
        .map(|p| {
            let mut q = moved(&truth, p);
            q.x += rng.random_range(-1.5..1.5);
            q.y += rng.random_range(-1.5..1.5);
            q
        })
        .collect();
    // A fifth missed, and false boxes where nothing was.
    dst.truncate(48);
    dst.extend((0..20).map(|_| {
        point(
            rng.random_range(0.0..960.0),
            rng.random_range(0.0..540.0),
            25.0,
        )
    }));
    let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
    let err = m.to_prev.grid_error(&truth.homography(), 960.0, 540.0);
    assert!(err < 1.5, "grid error {err} px");
    assert!(m.inliers >= 44, "{m:?}");
}

#[test]
fn the_static_half_carries_the_estimate_when_the_other_half_moves() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let pan = Similarity::translation(18.0, -9.0);
    let src: Vec<BoxPoint> = (0..40)
        .map(|_| {
            point(
                rng.random_range(40.0..900.0),
                rng.random_range(40.0..500.0),
                30.0,
            )
        })
        .collect();
    let dst: Vec<BoxPoint> = src
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut q = moved(&pan, p);
            if k % 2 == 1 {
                // Its own motion, in a direction of its own (more than the tolerance).
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                q.x += 20.0 * a.cos();
                q.y += 20.0 * a.sin();
            }
            q
        })
        .collect();
    let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
    let err = m.to_prev.grid_error(&pan.homography(), 960.0, 540.0);
    assert!(err < 0.5, "grid error {err} px");
    assert!((18..=26).contains(&m.inliers), "{m:?}");
}

/// `points` moved by (dx, dy).
fn shifted(points: &[BoxPoint], dx: f64, dy: f64) -> Vec<BoxPoint> {
    points
        .iter()
        .map(|p| BoxPoint {
            x: p.x + dx,
            y: p.y + dy,
            ..*p
        })
        .collect()
}

#[test]
fn a_lattice_shifted_is_ambiguous_and_gives_no_estimate() {
    // Parked cars in rows: shifted by (6, 4), every shift by one spacing matches nearly as
    // many (a row or a column fewer).
    let src: Vec<BoxPoint> = (0..100)
        .map(|k| {
            point(
                100.0 + 28.0 * (k % 10) as f64,
                100.0 + 28.0 * (k / 10) as f64,
                20.0,
            )
        })
        .collect();
    let dst = shifted(&src, 6.0, 4.0);
    assert_eq!(estimate(&src, &dst, 1101.0, true, None), None);
    // The same boxes scattered (no period): the shift is found.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let src: Vec<BoxPoint> = (0..100)
        .map(|_| {
            point(
                rng.random_range(40.0..900.0),
                rng.random_range(40.0..500.0),
                20.0,
            )
        })
        .collect();
    let dst = shifted(&src, 6.0, 4.0);
    let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
    assert!(
        m.to_prev.grid_error(
            &Similarity::translation(6.0, 4.0).homography(),
            960.0,
            540.0
        ) < 0.1
    );
}

#[test]
fn too_few_boxes_or_no_agreement_give_no_estimate() {
    let src = [
        point(100.0, 100.0, 20.0),
        point(300.0, 100.0, 20.0),
        point(500.0, 300.0, 20.0),
    ];
    assert_eq!(estimate(&src, &src, 1000.0, true, None), None);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let scatter = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<BoxPoint> {
        (0..30)
            .map(|_| {
                point(
                    rng.random_range(0.0..960.0),
                    rng.random_range(0.0..540.0),
                    20.0,
                )
            })
            .collect()
    };
    let (a, b) = (scatter(&mut rng), scatter(&mut rng));
    // Unrelated boxes: chance pairs exist, a quarter of them agreeing does not.
    assert_eq!(estimate(&a, &b, 1101.0, true, None), None);
}

/// The first round's vote, computed from the detections' side, equals the vote of a grid-free
/// brute force over every voter, translation and detection bit for bit: sparse and crowded
/// frames, two classes, translations both from displacements (most of them hit something) and
/// anywhere in reach, a fresh seed each case.
#[test]
fn the_first_round_vote_equals_the_brute_force_vote() {
    for (case, (n, voters, hyps)) in [(30, 20, 150), (500, 40, 320), (2000, 40, 320)]
        .into_iter()
        .enumerate()
    {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4600 + case as u64);
        let random_point = |rng: &mut rand_chacha::ChaCha8Rng| BoxPoint {
            x: rng.random_range(0.0..1280.0),
            y: rng.random_range(0.0..720.0),
            // Sizes within the compatible ratio of each other, so that class and distance
            // decide.
            size: rng.random_range(14.0..20.0),
            class: rng.random_range(0..2),
            weight: rng.random_range(0.05..1.0),
        };
        let dst: Vec<BoxPoint> = (0..n).map(|_| random_point(&mut rng)).collect();
        let src: Vec<BoxPoint> = (0..voters).map(|_| random_point(&mut rng)).collect();
        let search = 0.2 * 1280f64.hypot(720.0);
        let hypotheses: Vec<(f64, f64)> = (0..hyps)
            .map(|k| match k % 2 {
                // A displacement to a detection, nudged within a pixel.
                0 => {
                    // To a detection within reach of the voter (the nearest of a few tries).
                    let s = &src[k % voters];
                    let d = (0..8)
                        .map(|_| &dst[rng.random_range(0..n)])
                        .min_by(|a, b| {
                            let da = (a.x - s.x).hypot(a.y - s.y);
                            da.total_cmp(&(b.x - s.x).hypot(b.y - s.y))
                        })
                        .unwrap();
                    (
                        d.x - s.x + rng.random_range(-1.0..1.0),
                        d.y - s.y + rng.random_range(-1.0..1.0),
                    )
                }
                _ => (
                    rng.random_range(-search..search),
                    rng.random_range(-search..search),
                ),
            })
            .filter(|t: &(f64, f64)| t.0.hypot(t.1) <= search)
            .collect();
        let median = {
            let mut s: Vec<f64> = dst.iter().map(|d| d.size).collect();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        };
        let grid = Grid::new(&dst, 2.0 * median);
        for class_aware in [false, true] {
            let fast = first_round(&src, &dst, &grid, &hypotheses, search, class_aware);
            let mut hit_any = 0;
            for (k, &(tx, ty)) in hypotheses.iter().enumerate() {
                let mut score = 0.0;
                for s in &src {
                    let (x, y) = (s.x + tx, s.y + ty);
                    let r = TOLERANCE * s.size;
                    if dst.iter().any(|d| {
                        (d.x - x).powi(2) + (d.y - y).powi(2) <= r * r
                            && compatible(s, d, class_aware)
                    }) {
                        score += s.weight;
                    }
                }
                hit_any += (score > 0.0) as usize;
                assert_eq!(
                    fast[k].to_bits(),
                    score.to_bits(),
                    "case {case}, translation {k}"
                );
            }
            assert_eq!(fast.len(), hypotheses.len());
            // Not a vacuous comparison: many translations are voted for.
            assert!(
                hit_any > hypotheses.len() / 5,
                "case {case}: {hit_any} of {} voted",
                hypotheses.len()
            );
        }
    }
}
