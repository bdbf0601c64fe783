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
    /// Driving in one of two lanes of its direction (the traffic scene,
    /// [`super::traffic::spawn_traffic`]):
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

/// A vehicle's class and size (length, width, height, metres) for a uniform draw `k`: cars below
/// `cuts[0]`, vans below `cuts[1]`, trucks below `cuts[2]`, buses above.
pub(super) fn vehicle_kind(k: f64, cuts: [f64; 3]) -> (i32, f64, f64, f64) {
    if k < cuts[0] {
        (CAR, 4.5, 1.8, 1.5)
    } else if k < cuts[1] {
        (VAN, 5.2, 2.0, 2.1)
    } else if k < cuts[2] {
        (TRUCK, 7.5, 2.5, 3.0)
    } else {
        (BUS, 11.0, 2.6, 3.2)
    }
}

/// The centre line of the road nearest to `v`: an X for `axis` 0 (roads along Y), a Y for 1.
pub(super) fn road_line(roads: &RoadGrid, axis: u8, v: f64) -> f64 {
    if axis == 0 {
        let (_, k) = roads.nearest_x(v);
        roads.x0 + k as f64 * roads.spacing
    } else {
        let (_, k) = roads.nearest_y(v);
        roads.y0 + k as f64 * roads.spacing
    }
}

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
            let (class, l, w, h) = vehicle_kind(k, [0.78, 0.9, 0.96]);
            let s = rng.random_range(0.92..1.08);
            let axis = rng.random_range(0..2u8);
            let along = if axis == 0 {
                rng.random_range(y0..y1)
            } else {
                rng.random_range(x0..x1)
            };
            let (lo, hi) = if axis == 0 { (x0, x1) } else { (y0, y1) };
            // Snap a random position across the roads to the nearest road axis.
            let across_road = road_line(roads, axis, rng.random_range(lo..hi));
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
                    let rx = road_line(roads, 0, rng.random_range(x0..x1));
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
                    let ry = road_line(roads, 1, rng.random_range(y0..y1));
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
            out.push(pedestrian((x, y), heading, s, speed, on_pavement, shirt));
        }
    }
    out
}

/// A walker at `at` (metres) heading `heading`, of size `s` (1 = 0.5 x 0.55 x 1.72 m),
/// walking at `speed` (0: standing) and wandering slowly along a path (`on_path`) or freely.
fn pedestrian(
    at: (f64, f64),
    heading: f64,
    s: f64,
    speed: f64,
    on_path: bool,
    colour: [f32; 3],
) -> Object {
    Object {
        class: PEDESTRIAN,
        x: at.0,
        y: at.1,
        heading,
        length: 0.5 * s,
        width: 0.55 * s,
        height: 1.72 * s,
        speed,
        motion: Motion::Walk {
            speed,
            turn: if on_path { 0.05 } else { 0.4 },
        },
        colour,
    }
}

/// The walking camera's street ([`super::Preset::Walk`]): `count` people over `area`, three in
/// four walking along the street (heading `along` or against it, wandering slowly), the rest in
/// any direction and wandering more; one in five standing. 0.7-1.8 m/s. They wear what
/// people wear (mostly black, grey, navy and denim).
pub fn spawn_people(seed: u64, area: [f64; 4], count: usize, along: f64) -> Vec<Object> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7374_7265_6574);
    let [x0, x1, y0, y1] = area;
    (0..count)
        .map(|_| {
            let s = rng.random_range(0.9..1.1);
            let with_street = rng.random_bool(0.75);
            let heading = if with_street {
                along
                    + if rng.random_bool(0.5) {
                        0.0
                    } else {
                        std::f64::consts::PI
                    }
                    + rng.random_range(-0.15..0.15)
            } else {
                rng.random_range(0.0..std::f64::consts::TAU)
            };
            let speed = if rng.random_bool(0.2) {
                0.0
            } else {
                rng.random_range(0.7..1.8)
            };
            // (Drawn in this order: position, then clothes.)
            let at = (rng.random_range(x0..x1), rng.random_range(y0..y1));
            pedestrian(at, heading, s, speed, with_street, clothes(&mut rng))
        })
        .collect()
}

/// What people on a street wear, with how often (weights summing to 1): mostly black, grey,
/// navy and denim, so that many look alike, as real crowds do to an appearance descriptor
/// (the drone scenes' walkers each wear a colour of their own).
const CLOTHES: [([f32; 3], f64); 10] = [
    ([28.0, 28.0, 30.0], 0.28),
    ([60.0, 60.0, 64.0], 0.14),
    ([35.0, 45.0, 80.0], 0.14),
    ([120.0, 120.0, 124.0], 0.10),
    ([225.0, 225.0, 220.0], 0.08),
    ([170.0, 150.0, 120.0], 0.08),
    ([70.0, 90.0, 130.0], 0.08),
    ([90.0, 65.0, 45.0], 0.05),
    ([150.0, 35.0, 35.0], 0.03),
    ([60.0, 90.0, 60.0], 0.02),
];

/// One person's clothes: a colour of [`CLOTHES`] by its weight, 15% lighter or darker.
fn clothes(rng: &mut ChaCha8Rng) -> [f32; 3] {
    let mut u: f64 = rng.random();
    let mut colour = CLOTHES[CLOTHES.len() - 1].0;
    for (c, w) in CLOTHES {
        if u < w {
            colour = c;
            break;
        }
        u -= w;
    }
    let k = rng.random_range(0.85..1.15f32);
    colour.map(|v| (v * k).min(255.0))
}

/// The crowd scene: `count` small static objects (square, 60% of the lattice spacing and at most
/// 2 m, as tall as 0.6 of their side: parked cars or people seen from above) on a jittered
/// lattice over `area`, never overlapping. `moving`: each lattice row walks along X at its own
/// speed (0.8 to 1.6 m/s, rows in alternate directions), so they still never overlap.
pub fn spawn_crowd(seed: u64, area: [f64; 4], count: usize, moving: bool) -> Vec<Object> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0063_726f_7764);
    let [x0, x1, y0, y1] = area;
    let spacing = ((x1 - x0) * (y1 - y0) / count.max(1) as f64).sqrt();
    let side = (0.6 * spacing).min(2.0);
    // Room to move inside a lattice cell without touching a neighbour (a 10% gap kept).
    let play = ((spacing - 1.1 * side) / 2.0).max(0.0);
    let (nx, ny) = (
        ((x1 - x0) / spacing).ceil() as usize,
        ((y1 - y0) / spacing).ceil() as usize,
    );
    let mut out = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        // The row's walk; drawn from its own stream so the static crowd's lattice is unchanged.
        let mut row_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d6f_7665 ^ ((iy as u64) << 20));
        let (speed, heading) = if moving {
            let dir = if iy % 2 == 0 {
                0.0
            } else {
                std::f64::consts::PI
            };
            (row_rng.random_range(0.8..1.6), dir)
        } else {
            (0.0, 0.0)
        };
        let motion = if moving {
            Motion::Walk { speed, turn: 0.0 }
        } else {
            Motion::Parked
        };
        for ix in 0..nx {
            let jitter = |rng: &mut ChaCha8Rng| {
                if play > 0.0 {
                    rng.random_range(-play..play)
                } else {
                    0.0
                }
            };
            let x = x0 + (ix as f64 + 0.5) * spacing + jitter(&mut rng);
            let y = y0 + (iy as f64 + 0.5) * spacing + jitter(&mut rng);
            let colour = VEHICLE_COLOURS[rng.random_range(0..VEHICLE_COLOURS.len())];
            out.push(Object {
                class: CAR,
                x,
                y,
                heading,
                length: side,
                width: side,
                height: 0.6 * side,
                speed,
                motion,
                colour,
            });
        }
    }
    out
}

/// Advances every object by `dt` seconds. Vehicles keep a gap to the one ahead in their lane
/// (the traffic scene's vehicles move in [`super::traffic::step_traffic`]).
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

/// The erratic scene's changes of motion (`SynthConfig::erratic`): each moving object, with
/// probability `dt` per frame (about once a second), takes a new motion: a walker a heading
/// drawn afresh and a speed of 0-2 m/s, a driver a new speed to aim for of 0-13 m/s. Its own
/// random stream, so the other scenes' objects move as before.
pub fn change_at_random(objects: &mut [Object], dt: f64, rng: &mut ChaCha8Rng) {
    for o in objects.iter_mut() {
        // (The draw only for a moving object: the others draw nothing.)
        match &mut o.motion {
            Motion::Walk { speed, .. } if *speed > 0.0 && rng.random_bool(dt.min(1.0)) => {
                o.heading = rng.random_range(0.0..std::f64::consts::TAU);
                *speed = rng.random_range(0.05..2.0);
                o.speed = *speed;
            }
            Motion::Lane { desired, .. } if rng.random_bool(dt.min(1.0)) => {
                *desired = rng.random_range(0.0..13.0);
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The erratic scene's walkers take new headings and speeds and its drivers new speeds
    /// (about once a second: over ten seconds at 30 fps nearly all of them), and standing or
    /// parked objects stay as they were.
    #[test]
    fn erratic_objects_change_their_motion_and_the_still_ones_stay() {
        let walker = |speed: f64| Object {
            class: PEDESTRIAN,
            x: 0.0,
            y: 0.0,
            heading: 0.0,
            length: 0.5,
            width: 0.5,
            height: 1.7,
            speed,
            motion: Motion::Walk { speed, turn: 0.05 },
            colour: [100.0; 3],
        };
        let mut car = walker(8.0);
        car.motion = Motion::Lane {
            axis: 0,
            dir: 1.0,
            desired: 8.0,
        };
        let mut parked = walker(0.0);
        parked.motion = Motion::Parked;
        let start: Vec<Object> = (0..20)
            .map(|_| walker(1.2))
            .chain([car, walker(0.0), parked])
            .collect();
        let mut objects = start.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            change_at_random(&mut objects, 1.0 / 30.0, &mut rng);
        }
        let turned = objects[..20]
            .iter()
            .filter(|o| o.heading != 0.0 && o.speed != 1.2)
            .count();
        assert!(turned >= 18, "{turned} of 20 walkers changed");
        assert!(matches!(objects[20].motion, Motion::Lane { desired, .. } if desired != 8.0));
        assert_eq!(objects[21], start[21]);
        assert_eq!(objects[22], start[22]);
    }

    /// The moving crowd walks (rows in alternate directions) and, over many seconds, no two of
    /// its objects overlap; the static crowd keeps the same lattice and stands still.
    #[test]
    fn the_moving_crowd_walks_without_touching() {
        let area = [0.0, 60.0, 0.0, 60.0];
        let still = spawn_crowd(7, area, 400, false);
        let mut moving = spawn_crowd(7, area, 400, true);
        assert_eq!(still.len(), moving.len());
        for (a, b) in still.iter().zip(&moving) {
            assert_eq!((a.x, a.y), (b.x, b.y), "the same lattice");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..300 {
            step(&mut moving, 1.0 / 30.0, &mut rng);
        }
        let (mut east, mut west) = (0, 0);
        for (a, b) in still.iter().zip(&moving) {
            let dx = b.x - a.x;
            assert!((b.y - a.y).abs() < 1e-9, "rows walk along x");
            assert!(
                dx.abs() > 7.9 && dx.abs() < 16.1,
                "0.8 to 1.6 m/s for 10 s: {dx}"
            );
            if dx > 0.0 {
                east += 1;
            } else {
                west += 1;
            }
        }
        assert!(east > 100 && west > 100, "{east} east, {west} west");
        for (i, a) in moving.iter().enumerate() {
            for b in &moving[i + 1..] {
                let apart = (a.x - b.x).abs() >= a.length || (a.y - b.y).abs() >= a.width;
                assert!(
                    apart,
                    "overlap at ({}, {}) and ({}, {})",
                    a.x, a.y, b.x, b.y
                );
            }
        }
    }
}
