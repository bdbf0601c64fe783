use super::gain::within_groups;
use super::*;

/// Numbers uniform in [0, 1) from a xorshift generator started at `seed`.
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn sparse_maps_give_the_dense_products_to_the_bit() {
    let mut rnd = uniform(0x853c_49e6_748f_ea9bu64);
    let same = |a: &Cov, b: &Cov, what: &str| {
        for (x, y) in a.iter().zip(b.iter()) {
            assert_eq!(x.to_bits(), y.to_bits(), "{what}: {x} vs {y}");
        }
    };
    let mut checked = 0;
    for _ in 0..300 {
        // A filter as tracking makes them: started, predicted, updated, carried.
        let x = 1200.0 * rnd() as f32;
        let y = 700.0 * rnd() as f32;
        let b: Ltrb = [
            x,
            y,
            x + 5.0 + 60.0 * rnd() as f32,
            y + 5.0 + 60.0 * rnd() as f32,
        ];
        let mut kf = BoxKalman::new(&b);
        for step in 0..6 {
            let g = 1 + (rnd() * 4.0) as usize;
            let f = SparseMap::transition(g as f64);
            let dense = f.dense();
            assert_eq!(dense, BoxKalman::transition(g));
            same(
                &f.sandwich(&kf.cov),
                &(dense * kf.cov * dense.transpose()),
                "F P F'",
            );
            let m = f.apply(&kf.mean);
            let want = dense * kf.mean;
            assert!(m
                .iter()
                .zip(want.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            let j = [
                [0.9 + 0.2 * rnd(), 0.2 * rnd() - 0.1],
                [0.2 * rnd() - 0.1, 0.9 + 0.2 * rnd()],
            ];
            let local = SparseMap::local(j, 0.9 + 0.2 * rnd(), 0.9 + 0.2 * rnd());
            let a = local.dense();
            same(
                &local.sandwich(&kf.cov),
                &(a * kf.cov * a.transpose()),
                "A P A'",
            );
            kf.predict(g);
            let d = [
                (rnd() * 6.0 - 3.0) as f32,
                (rnd() * 6.0 - 3.0) as f32,
                (rnd() * 2.0) as f32,
            ];
            if step % 3 != 2 {
                let m = kf.ltrb();
                kf.update(&[m[0] + d[0], m[1] + d[1], m[2] + d[0] + d[2], m[3] + d[1]]);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 1800);
}

#[test]
fn filters_keep_their_groups_apart_and_grouped_smoother_gains_equal_dense_ones() {
    let mut rnd = uniform(0x2545_f491_4f6c_dd1du64);
    let (mut updates, mut gains) = (0, 0);
    for _ in 0..200 {
        let (x, y) = (1200.0 * rnd() as f32, 700.0 * rnd() as f32);
        let b: Ltrb = [
            x,
            y,
            x + 5.0 + 80.0 * rnd() as f32,
            y + 5.0 + 80.0 * rnd() as f32,
        ];
        let mut kf = BoxKalman::new(&b);
        for _ in 0..8 {
            // Carried through a random local map (rotation and zoom), predicted, updated.
            let (a, z) = (0.2 * rnd() - 0.1, 0.9 + 0.2 * rnd());
            let map = SparseMap::local(
                [[z * a.cos(), -z * a.sin()], [z * a.sin(), z * a.cos()]],
                z,
                z,
            );
            let before = kf.clone();
            kf.mean = map.apply(&kf.mean);
            kf.cov = map.sandwich(&kf.cov);
            let mut pred = kf.clone();
            pred.predict(1);
            let m = BoxKalman::transition(1) * map.dense();
            let dense = before.cov * m.transpose() * pred.cov.try_inverse().expect("pd");
            let grouped = smoother_gain(&before.cov, &m, &pred.cov).expect("finite");
            for (g, d) in grouped.iter().zip(dense.iter()) {
                assert!((g - d).abs() <= 1e-9 * (1.0 + d.abs()), "gain {g} vs {d}");
            }
            gains += 1;
            kf = pred;
            let mb = kf.ltrb();
            let d = [(rnd() * 8.0 - 4.0) as f32, (rnd() * 8.0 - 4.0) as f32];
            let obs = [mb[0] + d[0], mb[1] + d[1], mb[2] + 2.0 * d[0], mb[3] - d[1]];
            kf.update(&obs);
            // Started, carried, predicted and updated: still zero between groups.
            assert!(within_groups(&kf.cov), "the filter keeps its groups apart");
            updates += 1;
        }
    }
    assert_eq!((updates, gains), (1600, 1600));
    // A covariance coupling the groups takes the dense path, to the bit.
    let mut p = BoxKalman::new(&[10.0, 10.0, 50.0, 40.0]).cov;
    p[(0, 2)] = 3.0;
    p[(2, 0)] = 3.0;
    assert!(!within_groups(&p));
    let m = BoxKalman::transition(1);
    let pred = SparseMap::transition(1.0).sandwich(&p) + Cov::identity();
    let dense = p * m.transpose() * pred.try_inverse().expect("pd");
    assert_eq!(smoother_gain(&p, &m, &pred), Some(dense));
}

fn shifted(b: Ltrb, dx: f32, dy: f32) -> Ltrb {
    [b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy]
}

#[test]
fn learns_a_constant_velocity() {
    let b0: Ltrb = [100.0, 100.0, 140.0, 120.0];
    let mut kf = BoxKalman::new(&b0);
    for t in 1..40 {
        kf.predict(1);
        kf.update(&shifted(b0, 3.0 * t as f32, -(t as f32)));
    }
    let (vx, vy) = kf.velocity();
    assert!(
        (vx - 3.0).abs() < 0.05 && (vy + 1.0).abs() < 0.05,
        "{vx} {vy}"
    );
}

#[test]
fn closed_form_prediction_equals_single_steps_at_constant_size() {
    let b0: Ltrb = [10.0, 20.0, 50.0, 60.0];
    let mut a = BoxKalman::new(&b0);
    a.update(&shifted(b0, 2.0, 1.0));
    let mut b = a.clone();
    a.predict(5);
    for _ in 0..5 {
        b.predict(1);
    }
    for (x, y) in a.mean.iter().zip(b.mean.iter()) {
        assert!((x - y).abs() < 1e-9);
    }
    for (x, y) in a.cov.iter().zip(b.cov.iter()) {
        assert!((x - y).abs() < 1e-9 * x.abs().max(1.0), "{x} {y}");
    }
}

#[test]
fn gate_separates_near_from_far_and_grows_with_time() {
    let b0: Ltrb = [100.0, 100.0, 140.0, 140.0];
    let mut kf = BoxKalman::new(&b0);
    for _ in 0..10 {
        kf.predict(1);
        kf.update(&b0);
    }
    let mut one = kf.clone();
    one.predict(1);
    assert!(one.distance2(&shifted(b0, 1.0, 0.0)) < CHI2_95_4DOF);
    assert!(one.distance2(&shifted(b0, 40.0, 0.0)) > CHI2_95_4DOF);
    let mut many = kf.clone();
    many.predict(30);
    assert!(many.distance2(&shifted(b0, 20.0, 0.0)) < one.distance2(&shifted(b0, 20.0, 0.0)));
}

#[test]
fn carried_through_a_translation_and_zoom() {
    // Large enough that the noise is size-proportional (above the pixel floor).
    let b0: Ltrb = [100.0, 100.0, 500.0, 300.0];
    let mut kf = BoxKalman::new(&b0);
    for t in 1..20 {
        kf.predict(1);
        kf.update(&shifted(b0, 2.0 * t as f32, 0.0));
    }
    // Zoom 2 about the origin, then shift by (5, 7).
    let h = Homography::from_rows([[2.0, 0.0, 5.0], [0.0, 2.0, 7.0], [0.0, 0.0, 1.0]]);
    let c = kf.carried(&h).unwrap();
    let (b, cb) = (kf.ltrb(), c.ltrb());
    assert!((cb[0] - (2.0 * b[0] + 5.0)).abs() < 1e-3);
    assert!((cb[3] - (2.0 * b[3] + 7.0)).abs() < 1e-3);
    assert!((c.velocity().0 - 2.0 * kf.velocity().0).abs() < 1e-4);
    // The distance of the same box, carried, is unchanged (it is a change of coordinates).
    let probe = shifted(b0, 41.0, 2.0);
    let probe_c = crate::geometry::project_ltrb(&h, &probe).unwrap();
    assert!((kf.distance2(&probe) - c.distance2(&probe_c)).abs() < 0.05 * kf.distance2(&probe));
}

#[test]
fn degenerate_inputs_stay_finite() {
    let mut kf = BoxKalman::new(&[0.0, 0.0, 0.0, 0.0]);
    kf.predict(1000);
    kf.update(&[f32::MAX, 0.0, f32::MAX, 1.0]);
    assert!(kf.ltrb().iter().all(|v| v.is_finite()));
    assert!(kf.distance2(&[0.0, 0.0, 1.0, 1.0]).is_finite());
}
