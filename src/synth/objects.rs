//! Objects on the ground: vehicles driving along road lanes (some parked) and pedestrians on
//! the pavements or wandering, each a 3D box with a heading.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::texture::{RoadGrid, ROAD_HALF_WIDTH};

/// VisDrone class numbers.
pub const PEDESTRIAN: i32 = 1;
/// VisDrone class number of a car.
pub const CAR: i32 = 4;
/// VisDrone class number of a van.
pub const VAN: i32 = 5;
/// VisDrone class number of a truck.
pub const TRUCK: i32 = 6;
/// VisDrone class number of a bus.
pub const BUS: i32 = 9;

/// How an object moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Driving along a road: axis 0 = road along Y (X const), 1 = along X; `dir` is +1 or -1.
    Lane {
        /// 0: the road runs along Y; 1: along X.
        axis: u8,
        /// +1 or -1 along the road.
        dir: f64,
        /// Speed the driver aims for, m/s.
        desired: f64,
    },
    /// Walking with a slowly wandering heading.
    Walk {
        /// Walking speed, m/s.
        speed: f64,
        /// Heading change rate, radians per second.
        turn: f64,
    },
    /// Standing still.
    Parked,
    /// Driving in one of two lanes of its direction (the traffic scene, [`spawn_traffic`]):
    /// stopping at red lights, queueing, changing lanes to overtake.
    Traffic {
        /// 0: the road runs along Y; 1: along X.
        axis: u8,
        /// +1 or -1 along the road.
        dir: f64,
        /// The road's centre line (x for axis 0, y for axis 1), metres.
        road: f64,
        /// Speed the driver aims for, m/s.
        desired: f64,
        /// The lane it is in or changing into: 0 inner (overtaking), 1 outer.
        lane: u8,
        /// Current distance of its centre from the road's centre line, metres.
        offset: f64,
    },
}

/// A simulated object: a 3D box on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// VisDrone class.
    pub class: i32,
    /// Centre of the footprint on the ground, metres.
    pub x: f64,
    /// Centre of the footprint on the ground, metres (y).
    pub y: f64,
    /// Heading, radians from +X.
    pub heading: f64,
    /// Length, metres.
    pub length: f64,
    /// Width, metres.
    pub width: f64,
    /// Height, metres.
    pub height: f64,
    /// Current speed, m/s.
    pub speed: f64,
    /// How it moves.
    pub motion: Motion,
    /// Body colour, linear RGB.
    pub colour: [f32; 3],
}

impl Object {
    /// The 8 corners of the box, bottom 4 first (counter-clockwise), then the top 4.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        let (s, c) = self.heading.sin_cos();
        let (hl, hw) = (self.length / 2.0, self.width / 2.0);
        let base = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)];
        let mut out = [Vector3::zeros(); 8];
        for (k, (a, b)) in base.iter().enumerate() {
            let x = self.x + a * c - b * s;
            let y = self.y + a * s + b * c;
            out[k] = Vector3::new(x, y, 0.0);
            out[k + 4] = Vector3::new(x, y, self.height);
        }
        out
    }
}

const VEHICLE_COLOURS: [[f32; 3]; 8] = [
    [235.0, 235.0, 232.0],
    [25.0, 25.0, 28.0],
    [120.0, 122.0, 126.0],
    [180.0, 182.0, 186.0],
    [150.0, 30.0, 30.0],
    [30.0, 60.0, 140.0],
    [200.0, 170.0, 40.0],
    [60.0, 110.0, 70.0],
];

/// Spawns objects over the rectangle `[x0, x1] x [y0, y1]`, about `count` of them.
pub fn spawn(seed: u64, roads: &RoadGrid, area: [f64; 4], count: usize) -> Vec<Object> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6f62_6a65_6374);
    let [x0, x1, y0, y1] = area;
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let r: f64 = rng.random();
        let colour_jitter = rng.random_range(0.85..1.15f32);
        let mut colour = VEHICLE_COLOURS[rng.random_range(0..VEHICLE_COLOURS.len())];
        for c in colour.iter_mut() {
            *c = (*c * colour_jitter).min(255.0);
        }
        if r < 0.62 {
            // Vehicle: pick class and dimensions.
            let k: f64 = rng.random();
            let (class, l, w, h) = if k < 0.78 {
                (CAR, 4.5, 1.8, 1.5)
            } else if k < 0.9 {
                (VAN, 5.2, 2.0, 2.1)
            } else if k < 0.96 {
                (TRUCK, 7.5, 2.5, 3.0)
            } else {
                (BUS, 11.0, 2.6, 3.2)
            };
            let s = rng.random_range(0.92..1.08);
            let axis = rng.random_range(0..2u8);
            let along = if axis == 0 {
                rng.random_range(y0..y1)
            } else {
                rng.random_range(x0..x1)
            };
            let (lo, hi) = if axis == 0 { (x0, x1) } else { (y0, y1) };
            // Snap a random position across the roads to the nearest road axis.
            let across_road = if axis == 0 {
                let (_, k) = roads.nearest_x(rng.random_range(lo..hi));
                roads.x0 + k as f64 * roads.spacing
            } else {
                let (_, k) = roads.nearest_y(rng.random_range(lo..hi));
                roads.y0 + k as f64 * roads.spacing
            };
            let parked = rng.random_bool(0.3);
            let dir = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            // Right-hand traffic: lane centre 2.3 m to the right of the road axis; parked cars
            // stand on the kerb side, outside the lanes.
            let offset = if parked {
                dir * (ROAD_HALF_WIDTH + 1.2)
            } else {
                dir * 2.3
            };
            let (x, y, heading) = if axis == 0 {
                (
                    across_road + offset,
                    along,
                    if dir > 0.0 {
                        -std::f64::consts::FRAC_PI_2
                    } else {
                        std::f64::consts::FRAC_PI_2
                    },
                )
            } else {
                (
                    along,
                    across_road - offset,
                    if dir > 0.0 { 0.0 } else { std::f64::consts::PI },
                )
            };
            let desired = rng.random_range(4.0..13.0);
            // No two vehicles may start overlapping.
            let clear = out.iter().all(|o: &Object| {
                o.class == PEDESTRIAN
                    || ((o.x - x).powi(2) + (o.y - y).powi(2)).sqrt()
                        > (o.length + l * s) / 2.0 + 1.5
            });
            if !clear {
                continue;
            }
            out.push(Object {
                class,
                x,
                y,
                heading,
                length: l * s,
                width: w * s,
                height: h * s,
                speed: if parked { 0.0 } else { desired },
                motion: if parked {
                    Motion::Parked
                } else {
                    Motion::Lane { axis, dir, desired }
                },
                colour,
            });
        } else {
            let s = rng.random_range(0.9..1.1);
            let on_pavement = rng.random_bool(0.6);
            let (x, y, heading) = if on_pavement {
                let axis = rng.random_range(0..2u8);
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let off = side * (ROAD_HALF_WIDTH + rng.random_range(2.0..3.5));
                if axis == 0 {
                    let (_, k) = roads.nearest_x(rng.random_range(x0..x1));
                    let rx = roads.x0 + k as f64 * roads.spacing;
                    (
                        rx + off,
                        rng.random_range(y0..y1),
                        if rng.random_bool(0.5) {
                            std::f64::consts::FRAC_PI_2
                        } else {
                            -std::f64::consts::FRAC_PI_2
                        },
                    )
                } else {
                    let (_, k) = roads.nearest_y(rng.random_range(y0..y1));
                    let ry = roads.y0 + k as f64 * roads.spacing;
                    (
                        rng.random_range(x0..x1),
                        ry + off,
                        if rng.random_bool(0.5) {
                            0.0
                        } else {
                            std::f64::consts::PI
                        },
                    )
                }
            } else {
                (
                    rng.random_range(x0..x1),
                    rng.random_range(y0..y1),
                    rng.random_range(0.0..std::f64::consts::TAU),
                )
            };
            let standing = rng.random_bool(0.2);
            let speed = if standing {
                0.0
            } else {
                rng.random_range(0.7..1.8)
            };
            let shirt = [
                rng.random_range(20.0..240.0f32),
                rng.random_range(20.0..240.0f32),
                rng.random_range(20.0..240.0f32),
            ];
            out.push(Object {
                class: PEDESTRIAN,
                x,
                y,
                heading,
                length: 0.5 * s,
                width: 0.55 * s,
                height: 1.72 * s,
                speed,
                motion: Motion::Walk {
                    speed,
                    turn: if on_pavement { 0.05 } else { 0.4 },
                },
                colour: shirt,
            });
        }
    }
    out
}

/// Advances every object by `dt` seconds. Vehicles keep a gap to the one ahead in their lane.
pub fn step(objects: &mut [Object], dt: f64, rng: &mut ChaCha8Rng) {
    // Car following: for each lane (axis, road position rounded, direction), sort by position
    // along the lane and slow a car that is too close to its leader.
    let mut lanes: std::collections::HashMap<(u8, i64, i8), Vec<usize>> = Default::default();
    for (i, o) in objects.iter().enumerate() {
        if let Motion::Lane { axis, dir, .. } = o.motion {
            let across = if axis == 0 { o.x } else { o.y };
            lanes
                .entry((axis, (across * 2.0).round() as i64, dir as i8))
                .or_default()
                .push(i);
        }
    }
    for (_, mut idx) in lanes {
        // Position along the direction of travel (all cars of a lane share a heading).
        let along = |o: &Object| o.x * o.heading.cos() + o.y * o.heading.sin();
        idx.sort_by(|&a, &b| along(&objects[b]).total_cmp(&along(&objects[a])));
        // idx[0] is the front-most car.
        for w in 1..idx.len() {
            let (lead, me) = (idx[w - 1], idx[w]);
            let gap = along(&objects[lead])
                - along(&objects[me])
                - (objects[lead].length + objects[me].length) / 2.0;
            if let Motion::Lane { desired, .. } = objects[me].motion {
                let target = if gap < 4.0 {
                    (objects[lead].speed * 0.8).min(desired)
                } else if gap < 12.0 {
                    objects[lead].speed.min(desired)
                } else {
                    desired
                };
                let o = &mut objects[me];
                o.speed += (target - o.speed).clamp(-4.0 * dt, 2.0 * dt);
                o.speed = o.speed.max(0.0);
            }
        }
        if let Some(&front) = idx.first() {
            if let Motion::Lane { desired, .. } = objects[front].motion {
                let o = &mut objects[front];
                o.speed += (desired - o.speed).clamp(-4.0 * dt, 2.0 * dt);
            }
        }
    }
    for o in objects.iter_mut() {
        match o.motion {
            Motion::Lane { .. } => {
                o.x += o.speed * o.heading.cos() * dt;
                o.y += o.speed * o.heading.sin() * dt;
            }
            Motion::Walk { speed, turn } => {
                o.heading += rng.random_range(-1.0..1.0) * turn * dt.sqrt();
                o.x += speed * o.heading.cos() * dt;
                o.y += speed * o.heading.sin() * dt;
            }
            Motion::Parked | Motion::Traffic { .. } => {}
        }
    }
}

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
        let (class, l, w, h) = if k < 0.8 {
            (CAR, 4.5, 1.8, 1.5)
        } else if k < 0.93 {
            (VAN, 5.2, 2.0, 2.1)
        } else if k < 0.98 {
            (TRUCK, 7.5, 2.5, 3.0)
        } else {
            (BUS, 11.0, 2.6, 3.2)
        };
        let sz = rng.random_range(0.95..1.05);
        let axis = rng.random_range(0..2u8);
        let dir = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let lane = rng.random_range(0..2u8);
        let road = if axis == 0 {
            let (_, k) = roads.nearest_x(rng.random_range(x0..x1));
            roads.x0 + k as f64 * roads.spacing
        } else {
            let (_, k) = roads.nearest_y(rng.random_range(y0..y1));
            roads.y0 + k as f64 * roads.spacing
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
        let (_, kx) = roads.nearest_x(x);
        let (_, ky) = roads.nearest_y(y);
        let in_crossing = (x - (roads.x0 + kx as f64 * roads.spacing)).abs() < 6.0
            && (y - (roads.y0 + ky as f64 * roads.spacing)).abs() < 6.0;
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
/// overtake a slower leader. Other objects are left to [`step`].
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
