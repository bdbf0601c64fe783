//! The traffic scene of `homview synth --traffic`: what it promises (stop and go, overtaking,
//! realistic speeds, pedestrian groups, trees that hide objects) checked on the simulation.

use homview::synth::buildings::Building;
use homview::synth::camera::{Camera, Pose};
use homview::synth::objects::{step, Motion, Object, PEDESTRIAN};
use homview::synth::render::{render, Canopy};
use homview::synth::texture::{GroundTexture, RoadGrid};
use homview::synth::traffic::{spawn_traffic, step_traffic};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const ROADS: RoadGrid = RoadGrid {
    spacing: 60.0,
    x0: 0.0,
    y0: 0.0,
};

fn lane(o: &Object) -> Option<u8> {
    match o.motion {
        Motion::Traffic { lane, .. } => Some(lane),
        _ => None,
    }
}

#[test]
fn vehicles_stop_and_go_overtake_and_keep_realistic_speeds() {
    let area = [-150.0, 150.0, -150.0, 150.0];
    let mut objects = spawn_traffic(7, &ROADS, area, 600);
    let start: Vec<Object> = objects.clone();
    let vehicles: Vec<usize> = (0..objects.len())
        .filter(|&i| lane(&objects[i]).is_some())
        .collect();
    assert!(vehicles.len() > 300, "{} vehicles", vehicles.len());
    let dt = 0.1;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // Per vehicle: was it moving, then stopped, then moving again; did it change lane.
    let mut phase = vec![0u8; objects.len()];
    let mut changed_lane = vec![false; objects.len()];
    let mut top_speed: f64 = 0.0;
    for k in 0..600 {
        step(&mut objects, dt, &mut rng);
        step_traffic(&mut objects, &ROADS, k as f64 * dt, dt, 0.0);
        for &i in &vehicles {
            let v = objects[i].speed;
            top_speed = top_speed.max(v);
            phase[i] = match (phase[i], v) {
                (0, v) if v > 3.0 => 1,
                (1, v) if v < 0.2 => 2,
                (2, v) if v > 3.0 => 3,
                (p, _) => p,
            };
            changed_lane[i] |= lane(&objects[i]) != lane(&start[i]);
        }
    }
    let stop_and_go = phase.iter().filter(|&&p| p == 3).count();
    let lane_changes = changed_lane.iter().filter(|&&c| c).count();
    assert!(
        stop_and_go >= 20,
        "{stop_and_go} vehicles stopped and went on"
    );
    assert!(lane_changes >= 20, "{lane_changes} vehicles changed lane");
    assert!(
        top_speed > 12.0 && top_speed <= 15.0,
        "top speed {top_speed}"
    );
    assert!(objects
        .iter()
        .all(|o| o.x.is_finite() && o.y.is_finite() && o.speed.is_finite()));
}

#[test]
fn pedestrians_walk_in_groups_that_cross() {
    let objects = spawn_traffic(3, &ROADS, [-100.0, 100.0, -100.0, 100.0], 300);
    let peds: Vec<&Object> = objects.iter().filter(|o| o.class == PEDESTRIAN).collect();
    assert!(peds.len() >= 60, "{} pedestrians", peds.len());
    // Every pedestrian has a companion walking the same way within 2 m.
    let alone = peds
        .iter()
        .filter(|p| {
            !peds.iter().any(|q| {
                !std::ptr::eq(**p, *q)
                    && (p.x - q.x).hypot(p.y - q.y) < 2.0
                    && (p.heading - q.heading).abs() < 1e-9
            })
        })
        .count();
    assert_eq!(alone, 0, "pedestrians walking alone");
    // And some group walks against another: headings differ by more than 2.3 rad.
    let opposed = peds.iter().any(|p| {
        peds.iter().any(|q| {
            let d = (p.heading - q.heading).rem_euclid(std::f64::consts::TAU);
            (p.x - q.x).hypot(p.y - q.y) < 12.0 && d > 2.3 && d < std::f64::consts::TAU - 2.3
        })
    });
    assert!(opposed, "no two groups walk towards each other");
}

#[test]
fn a_tree_crown_hides_the_car_under_it() {
    let camera = Camera::with_hfov(320, 240, 60.0);
    let pose = Pose {
        position: Vector3::new(0.0, 0.0, 40.0),
        yaw: 0.0,
        tilt: 0.0,
        roll: 0.0,
    };
    let texture = GroundTexture::new(1, ROADS, homview::synth::Ground::Photo);
    let car = spawn_traffic(5, &ROADS, [-30.0, 30.0, -30.0, 30.0], 10)
        .into_iter()
        .filter(|o| o.class != PEDESTRIAN)
        .take(1)
        .map(|mut o| {
            o.x = 0.5;
            o.y = 0.5;
            o
        })
        .collect::<Vec<_>>();
    let open = render(&camera, &pose, &texture, &car, (&[], &[]), 1);
    let v_open = open.visible.first().map_or(0.0, |v| v.visibility);
    assert!(v_open > 0.9, "visible without the tree: {v_open}");
    let tree = Canopy {
        x: 0.5,
        y: 0.5,
        radius: 4.0,
        height: 7.0,
    };
    let hidden = render(&camera, &pose, &texture, &car, (&[tree], &[]), 1);
    let v_hidden = hidden.visible.first().map_or(0.0, |v| v.visibility);
    assert!(v_hidden < 0.1, "under the crown: {v_hidden}");
    // The crown is drawn: the frame changed where the car was.
    assert_ne!(open.rgb, hidden.rgb);
}

#[test]
fn a_building_hides_the_car_behind_it_and_not_the_car_in_front() {
    // An oblique camera south of a building, looking north: a car just north of the building
    // is behind its wall; a car just south of it is in front.
    let camera = Camera::with_hfov(480, 320, 60.0);
    let pose = Pose {
        position: Vector3::new(0.0, -40.0, 30.0),
        yaw: std::f64::consts::FRAC_PI_2,
        tilt: 0.9,
        roll: 0.0,
    };
    let texture = GroundTexture::new(1, ROADS, homview::synth::Ground::Photo);
    let building = Building {
        x0: -6.0,
        x1: 6.0,
        y0: -4.0,
        y1: 4.0,
        height: 15.0,
    };
    let car_at = |y: f64| {
        spawn_traffic(5, &ROADS, [-30.0, 30.0, -30.0, 30.0], 10)
            .into_iter()
            .find(|o| o.class != PEDESTRIAN)
            .map(|mut o| {
                o.x = 0.0;
                o.y = y;
                o.heading = 0.0;
                o
            })
            .unwrap()
    };
    let cars = [car_at(-8.0), car_at(7.0)];
    let seen = |bs: &[Building]| {
        let f = render(&camera, &pose, &texture, &cars, (&[], bs), 1);
        let mut v = [0.0f32; 2];
        for s in &f.visible {
            v[s.object] = s.visibility;
        }
        (v, f.rgb)
    };
    let (open, rgb_open) = seen(&[]);
    assert!(
        open[0] > 0.9 && open[1] > 0.9,
        "without the building: {open:?}"
    );
    let (with, rgb_with) = seen(&[building]);
    assert!(with[0] > 0.9, "in front of the wall: {:?}", with);
    assert!(with[1] < 0.1, "behind the wall: {:?}", with);
    assert_ne!(rgb_open, rgb_with);
}
