//! Buildings (`homview synth --buildings`): boxes standing on the blocks between the roads.
//! Their roofs and walls are above the ground plane, so they move with parallax (features on
//! them do not follow the ground homography), and from an oblique or moving camera they hide
//! what passes behind them for seconds.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::camera::{Camera, Pose};
use super::texture::{RoadGrid, ROAD_HALF_WIDTH};

/// A building: an axis-aligned box on the ground, `[x0, x1] x [y0, y1]` metres, `height` tall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Building {
    /// West edge, metres.
    pub x0: f64,
    /// East edge, metres.
    pub x1: f64,
    /// South edge, metres.
    pub y0: f64,
    /// North edge, metres.
    pub y1: f64,
    /// Height of the roof above the ground, metres.
    pub height: f64,
}

impl Building {
    /// Whether ground point (x, y) lies within `margin` metres of the footprint.
    pub fn covers(&self, x: f64, y: f64, margin: f64) -> bool {
        x > self.x0 - margin && x < self.x1 + margin && y > self.y0 - margin && y < self.y1 + margin
    }

    /// The 8 corners, bottom 4 first (counter-clockwise seen from above), then the top 4.
    pub fn corners(&self) -> [Vector3<f64>; 8] {
        let b = [
            (self.x0, self.y0),
            (self.x1, self.y0),
            (self.x1, self.y1),
            (self.x0, self.y1),
        ];
        let mut out = [Vector3::zeros(); 8];
        for (k, &(x, y)) in b.iter().enumerate() {
            out[k] = Vector3::new(x, y, 0.0);
            out[k + 4] = Vector3::new(x, y, self.height);
        }
        out
    }

    /// Distance along the ray `origin + t * dir` at which it enters the box, if it does
    /// (slab test); `t` is in the units of `dir`.
    pub fn entry(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        let lo = [self.x0, self.y0, 0.0];
        let hi = [self.x1, self.y1, self.height];
        for a in 0..3 {
            if dir[a].abs() < 1e-12 {
                if origin[a] < lo[a] || origin[a] > hi[a] {
                    return None;
                }
                continue;
            }
            let (mut ta, mut tb) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
        (t0 <= t1).then_some(t0)
    }
}

/// About two buildings in three blocks of the road grid over `[x0, x1] x [y0, y1]`, each a
/// box `heights` (min, max: 6 to 20 m by default) tall set back at least 3 m from the roads.
/// `dense` (a town centre): every block built, each building filling 80 to 100% of it, so the
/// ground shows only in the streets and the largest plane in view is a roof.
pub fn place_buildings(
    seed: u64,
    roads: &RoadGrid,
    area: [f64; 4],
    heights: (f64, f64),
    dense: bool,
) -> Vec<Building> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0062_7569_6c64);
    let [x0, x1, y0, y1] = area;
    let s = roads.spacing;
    let kx = ((x0 - roads.x0) / s).floor() as i64..((x1 - roads.x0) / s).ceil() as i64;
    let ky = ((y0 - roads.y0) / s).floor() as i64..((y1 - roads.y0) / s).ceil() as i64;
    // Half the free width of a block: between two roads, less the road and a pavement.
    let free = s / 2.0 - ROAD_HALF_WIDTH - 3.0;
    let mut out = Vec::new();
    for i in kx {
        for j in ky.clone() {
            // The same draws in both modes, so the layout differs only by the rule.
            let built = rng.random_bool(0.65);
            if free < 4.0 || !(built || dense) {
                continue;
            }
            let cx = roads.x0 + (i as f64 + 0.5) * s;
            let cy = roads.y0 + (j as f64 + 0.5) * s;
            let fill = if dense { 0.8..1.0 } else { 0.3..0.75 };
            let hx = free * rng.random_range(fill.clone());
            let hy = free * rng.random_range(fill);
            let ox = rng.random_range(-(free - hx)..=(free - hx));
            let oy = rng.random_range(-(free - hy)..=(free - hy));
            out.push(Building {
                x0: cx + ox - hx,
                x1: cx + ox + hx,
                y0: cy + oy - hy,
                y1: cy + oy + hy,
                height: rng.random_range(heights.0..heights.1),
            });
        }
    }
    out
}

/// Ray geometry of a camera pose: origin and the world direction through each pixel, scaled so
/// that `t` along it is the depth in the camera (its z).
pub struct Rays {
    origin: Vector3<f64>,
    to_world: Matrix3<f64>,
}

impl Rays {
    /// Rays of `camera` at `pose`.
    pub fn new(camera: &Camera, pose: &Pose) -> Self {
        let k_inv = camera
            .k()
            .try_inverse()
            .expect("camera intrinsics are invertible");
        Self {
            origin: pose.position,
            to_world: Camera::rotation(pose).transpose() * k_inv,
        }
    }

    /// Depth in the camera at which the ray through pixel (x, y) enters `b`, if it does.
    pub fn entry(&self, b: &Building, x: f64, y: f64) -> Option<f64> {
        b.entry(&self.origin, &(self.to_world * Vector3::new(x, y, 1.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_from_above_enters_through_the_roof_and_one_beside_misses() {
        let b = Building {
            x0: 0.0,
            x1: 10.0,
            y0: 0.0,
            y1: 10.0,
            height: 12.0,
        };
        let down = Vector3::new(0.0, 0.0, -1.0);
        let t = b.entry(&Vector3::new(5.0, 5.0, 50.0), &down).unwrap();
        assert!((t - 38.0).abs() < 1e-9, "{t}");
        assert_eq!(b.entry(&Vector3::new(15.0, 5.0, 50.0), &down), None);
        // Slanting past the roof's edge into the wall.
        let slant = Vector3::new(-1.0, 0.0, -1.0);
        let t = b.entry(&Vector3::new(30.0, 5.0, 25.0), &slant).unwrap();
        assert!((t - 20.0).abs() < 1e-9, "{t}");
    }

    #[test]
    fn buildings_keep_off_the_roads() {
        let roads = RoadGrid {
            spacing: 60.0,
            x0: 3.0,
            y0: -7.0,
        };
        let bs = place_buildings(
            4,
            &roads,
            [-200.0, 200.0, -150.0, 150.0],
            (6.0, 20.0),
            false,
        );
        assert!(bs.len() > 10, "{}", bs.len());
        for b in &bs {
            for k in 0..=20 {
                let x = b.x0 + (b.x1 - b.x0) * k as f64 / 20.0;
                let y = b.y0 + (b.y1 - b.y0) * k as f64 / 20.0;
                assert!(roads.nearest_x(x).0.abs() > ROAD_HALF_WIDTH + 2.9, "{b:?}");
                assert!(roads.nearest_y(y).0.abs() > ROAD_HALF_WIDTH + 2.9, "{b:?}");
            }
            assert!(b.height >= 6.0 && b.height < 20.0);
        }
    }
}
