//! The traffic scene (`homview synth --traffic`): roads with two lanes per direction, queues at
//! traffic lights (stop and go), lane changes to overtake, speeds up to 15 m/s, vehicles of
//! near-identical colours, and groups of pedestrians walking through each other. The objects
//! are [`Object`]s; vehicles move as [`Motion::Traffic`] in [`step_traffic`], pedestrians as
//! [`Motion::Walk`] in [`super::objects::step`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::objects::{road_line, vehicle_kind, Motion, Object, PEDESTRIAN};
use super::render::Canopy;
use super::texture::RoadGrid;

/// Distance of lane `lane` (0 inner, 1 outer) from the road's centre line, metres.
fn lane_offset(lane: u8) -> f64 {
    1.25 + 2.5 * lane as f64
}

/// Cars and vans in near-identical whites, greys and blacks, as most of a real car park is.
const SIMILAR_COLOURS: [[f32; 3]; 5] = [
    [228.0, 228.0, 226.0],
    [196.0, 198.0, 200.0],
    [150.0, 152.0, 156.0],
    [95.0, 96.0, 100.0],
    [32.0, 32.0, 35.0],
];

/// Trees of the traffic scene over `[x0, x1] x [y0, y1]`: about one crown per 900 m^2
/// (at least 4, at most 4,000), 2.5 to 5.5 m in radius, 5 to 9 m up, on the roadside and over
/// the roads, from their own seeded draws.
pub fn place_trees(seed: u64, area: [f64; 4]) -> Vec<Canopy> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7472_6565);
    let [x0, x1, y0, y1] = area;
    let n = ((x1 - x0) * (y1 - y0) / 900.0).clamp(4.0, 4000.0) as usize;
    (0..n)
        .map(|_| Canopy {
            x: rng.random_range(x0..x1),
            y: rng.random_range(y0..y1),
            radius: rng.random_range(2.5..5.5),
            height: rng.random_range(5.0..9.0),
        })
        .collect()
}

/// The traffic scene over `[x0, x1] x [y0, y1]`, about `count` objects: roads with two lanes
/// per direction, dense enough for queues, traffic lights that stop and release them (so
/// vehicles stop and go), faster drivers overtaking slower ones (up to 15 m/s), similar
/// colours, and groups of pedestrians walking through each other.
pub fn spawn_traffic(seed: u64, roads: &RoadGrid, area: [f64; 4], count: usize) -> Vec<Object> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7472_6166_6963);
    let [x0, x1, y0, y1] = area;
    let mut out: Vec<Object> = Vec::with_capacity(count);
    let vehicles = (count as f64 * 0.7) as usize;
    let mut tries = 0;
    while out.len() < vehicles && tries < 50 * count {
        tries += 1;
        let k: f64 = rng.random();
        let (class, l, w, h) = vehicle_kind(k, [0.8, 0.93, 0.98]);
        let sz = rng.random_range(0.95..1.05);
        let axis = rng.random_range(0..2u8);
        let dir = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let lane = rng.random_range(0..2u8);
        let road = if axis == 0 {
            road_line(roads, 0, rng.random_range(x0..x1))
        } else {
            road_line(roads, 1, rng.random_range(y0..y1))
        };
        let along = if axis == 0 {
            rng.random_range(y0..y1)
        } else {
            rng.random_range(x0..x1)
        };
        let offset = lane_offset(lane);
        let (x, y, heading) = if axis == 0 {
            let hd = if dir > 0.0 {
                -std::f64::consts::FRAC_PI_2
            } else {
                std::f64::consts::FRAC_PI_2
            };
            // Heading -pi/2 drives towards -y: "dir" +1 means along -y for axis 0, as `spawn`.
            (road + dir * offset, along, hd)
        } else {
            let hd = if dir > 0.0 { 0.0 } else { std::f64::consts::PI };
            (along, road - dir * offset, hd)
        };
        // Keep vehicles apart, by a queue's gap at least, and off the intersections.
        let clear = out.iter().all(|o| {
            ((o.x - x).powi(2) + (o.y - y).powi(2)).sqrt() > (o.length + l * sz) / 2.0 + 1.2
        });
        let in_crossing =
            (x - road_line(roads, 0, x)).abs() < 6.0 && (y - road_line(roads, 1, y)).abs() < 6.0;
        if !clear || in_crossing {
            continue;
        }
        let desired = rng.random_range(6.0..15.0);
        let c = SIMILAR_COLOURS[rng.random_range(0..SIMILAR_COLOURS.len())];
        let j = rng.random_range(0.95..1.05f32);
        out.push(Object {
            class,
            x,
            y,
            heading,
            length: l * sz,
            width: w * sz,
            height: h * sz,
            speed: rng.random_range(0.0..desired),
            motion: Motion::Traffic {
                axis,
                dir,
                road,
                desired,
                lane,
                offset,
            },
            colour: [
                (c[0] * j).min(255.0),
                (c[1] * j).min(255.0),
                (c[2] * j).min(255.0),
            ],
        });
    }
    // Pedestrians in groups, two groups at a time walking through each other.
    while out.len() < count {
        let (px, py) = (rng.random_range(x0..x1), rng.random_range(y0..y1));
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        // The second group comes from the opposite side or across.
        let b = a + std::f64::consts::PI + rng.random_range(-0.8..0.8);
        let shade = rng.random_range(40.0..200.0f32);
        for heading in [a, b] {
            let speed = rng.random_range(1.1..1.6);
            let n = rng.random_range(3..7);
            // Start 2-4 s before the meeting point.
            let back = speed * rng.random_range(2.0..4.0);
            let (cx, cy) = (px - back * heading.cos(), py - back * heading.sin());
            for m in 0..n {
                let side = (m as f64 - (n - 1) as f64 / 2.0) * 0.75;
                let behind = rng.random_range(-0.5..0.5);
                let (s, c) = heading.sin_cos();
                let shirt = [
                    shade * rng.random_range(0.9..1.1),
                    shade * rng.random_range(0.9..1.1),
                    shade * rng.random_range(0.9..1.1),
                ];
                out.push(Object {
                    class: PEDESTRIAN,
                    x: cx + behind * c - side * s,
                    y: cy + behind * s + side * c,
                    heading,
                    length: 0.5,
                    width: 0.55,
                    height: 1.72 * rng.random_range(0.92..1.08),
                    speed,
                    motion: Motion::Walk { speed, turn: 0.03 },
                    colour: shirt.map(|v| v.min(255.0)),
                });
            }
        }
    }
    out
}

/// Whether vehicles along `axis` have a green light at `time` seconds (one cycle of 18 s:
/// 8 s green for each axis in turn with 1 s all-red between).
fn green(axis: u8, time: f64, phase: f64) -> bool {
    let t = (time + phase).rem_euclid(18.0);
    if axis == 0 {
        t < 8.0
    } else {
        (9.0..17.0).contains(&t)
    }
}

/// Advances the traffic-scene vehicles ([`Motion::Traffic`]) by `dt` seconds at `time`: car
/// following per lane, red lights stopping the first car of each queue, lane changes to
/// overtake a slower leader. Other objects are left to [`super::objects::step`].
pub fn step_traffic(objects: &mut [Object], roads: &RoadGrid, time: f64, dt: f64, phase: f64) {
    let along = |o: &Object| o.x * o.heading.cos() + o.y * o.heading.sin();
    // Vehicles per road and direction, front-most first.
    let mut roads_of: std::collections::HashMap<(u8, i64, i8), Vec<usize>> = Default::default();
    for (i, o) in objects.iter().enumerate() {
        if let Motion::Traffic {
            axis, dir, road, ..
        } = o.motion
        {
            roads_of
                .entry((axis, (road * 2.0).round() as i64, dir as i8))
                .or_default()
                .push(i);
        }
    }
    let mut keys: Vec<_> = roads_of.keys().copied().collect();
    keys.sort();
    for key in keys {
        let mut idx = roads_of.remove(&key).unwrap_or_default();
        idx.sort_by(|&a, &b| along(&objects[b]).total_cmp(&along(&objects[a])));
        for w in 0..idx.len() {
            let me = idx[w];
            let Motion::Traffic {
                axis,
                dir,
                road,
                desired,
                lane,
                offset,
            } = objects[me].motion
            else {
                continue;
            };
            let s_me = along(&objects[me]);
            let len_me = objects[me].length;
            // Nearest vehicle ahead within the lane (by its current lateral position).
            let in_lane = |j: usize, l: u8| match objects[j].motion {
                Motion::Traffic {
                    offset, lane: lj, ..
                } => lj == l || (offset - lane_offset(l)).abs() < 1.3,
                _ => false,
            };
            let ahead = |l: u8| {
                idx[..w]
                    .iter()
                    .rev()
                    .copied()
                    .find(|&j| in_lane(j, l))
                    .map(|j| {
                        let gap = along(&objects[j]) - s_me - (objects[j].length + len_me) / 2.0;
                        (j, gap)
                    })
            };
            let free = |l: u8| {
                idx.iter().all(|&j| {
                    j == me || !in_lane(j, l) || {
                        let d = along(&objects[j]) - s_me;
                        !(-10.0..=15.0).contains(&d)
                    }
                })
            };
            let mut target = desired;
            let mut new_lane = lane;
            if let Some((j, gap)) = ahead(lane) {
                let lead_speed = objects[j].speed;
                // Overtake a slower leader when the other lane is free; return to the outer
                // lane after passing.
                if lane == 1 && gap < 15.0 && lead_speed < desired - 2.0 && free(0) {
                    new_lane = 0;
                } else if gap < 4.0 {
                    target = (lead_speed * 0.8).min(desired);
                } else if gap < 12.0 {
                    target = lead_speed.min(desired);
                }
            } else if lane == 0 && free(1) {
                new_lane = 1;
            }
            // Red light: stop before the next crossing road.
            if !green(axis, time, phase) {
                let (pos, origin) = if axis == 0 {
                    (objects[me].y, roads.y0)
                } else {
                    (objects[me].x, roads.x0)
                };
                // Travel direction along the coordinate: heading's cos/sin sign.
                let sign = if axis == 0 {
                    objects[me].heading.sin().signum()
                } else {
                    objects[me].heading.cos().signum()
                };
                let k = ((pos - origin) / roads.spacing).floor();
                let next = if sign > 0.0 {
                    origin + (k + 1.0) * roads.spacing
                } else {
                    origin + k * roads.spacing
                };
                let d =
                    (next - pos) * sign - (super::texture::ROAD_HALF_WIDTH + 1.5) - len_me / 2.0;
                if d > 0.0 && d < 30.0 {
                    target = target.min((2.0 * 3.0 * (d - 0.5).max(0.0)).sqrt());
                }
            }
            let o = &mut objects[me];
            o.speed += (target - o.speed).clamp(-6.0 * dt, 2.5 * dt);
            o.speed = o.speed.max(0.0);
            // Lateral motion towards the lane, 1.2 m/s.
            let want = lane_offset(new_lane);
            let offset = offset + (want - offset).clamp(-1.2 * dt, 1.2 * dt);
            o.motion = Motion::Traffic {
                axis,
                dir,
                road,
                desired,
                lane: new_lane,
                offset,
            };
            o.x += o.speed * o.heading.cos() * dt;
            o.y += o.speed * o.heading.sin() * dt;
            if axis == 0 {
                o.x = road + dir * offset;
            } else {
                o.y = road - dir * offset;
            }
        }
    }
}
