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
    let dst: Vec<BoxPoint> = src
        .iter()
        .map(|p| BoxPoint {
            x: p.x + 6.0,
            y: p.y + 4.0,
            ..*p
        })
        .collect();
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
    let dst: Vec<BoxPoint> = src
        .iter()
        .map(|p| BoxPoint {
            x: p.x + 6.0,
            y: p.y + 4.0,
            ..*p
        })
        .collect();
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
