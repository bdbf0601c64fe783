//! Renders one frame: the textured ground through the inverse ground homography, the
//! buildings' visible faces, then the objects far to near (painter's algorithm; a pixel of an
//! object behind a building's face stays the building's) into colour and an object-id buffer,
//! from which each object's visibility is counted; tree crowns last.

use nalgebra::Vector3;

use super::buildings::{Building, Rays};
use super::camera::{Camera, Pose};
use super::objects::{Object, PEDESTRIAN};
use super::texture::GroundTexture;
use crate::geometry::BoxLTWH;

/// What the frame shows of one object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Visible {
    /// Index of the object.
    pub object: usize,
    /// VisDrone class.
    pub class: i32,
    /// Bounding box of the projected 3D box, clipped to the image.
    pub bbox: BoxLTWH,
    /// Share of the projected box (including any part outside the image) that is seen.
    pub visibility: f32,
}

/// One rendered frame.
pub struct Frame {
    /// RGB8 pixels.
    pub rgb: Vec<u8>,
    /// What it shows of each object in view.
    pub visible: Vec<Visible>,
}

/// Convex hull (counter-clockwise in image coordinates) of a few points, Andrew's monotone chain.
pub fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Area of a simple polygon (shoelace formula, absolute value).
pub fn polygon_area(poly: &[(f64, f64)]) -> f64 {
    let n = poly.len();
    let mut a = 0.0;
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        a += p.0 * q.1 - q.0 * p.1;
    }
    (a / 2.0).abs()
}

/// Calls `f(x, y)` for every pixel centre (integer coordinates) inside a convex polygon.
fn fill_convex(poly: &[(f64, f64)], width: usize, height: usize, mut f: impl FnMut(usize, usize)) {
    if poly.len() < 3 {
        return;
    }
    let ymin = poly
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .ceil()
        .max(0.0) as i64;
    let ymax = poly
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max)
        .floor()
        .min(height as f64 - 1.0) as i64;
    for y in ymin..=ymax {
        let yf = y as f64;
        let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if !((a.1 <= yf && b.1 >= yf) || (b.1 <= yf && a.1 >= yf)) {
                continue;
            }
            if (b.1 - a.1).abs() < 1e-12 {
                xl = xl.min(a.0.min(b.0));
                xr = xr.max(a.0.max(b.0));
            } else {
                let x = a.0 + (yf - a.1) / (b.1 - a.1) * (b.0 - a.0);
                xl = xl.min(x);
                xr = xr.max(x);
            }
        }
        let x0 = xl.ceil().max(0.0) as i64;
        let x1 = xr.floor().min(width as f64 - 1.0) as i64;
        for x in x0..=x1 {
            f(x as usize, y as usize);
        }
    }
}

fn shade(c: [f32; 3], k: f32) -> [f32; 3] {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// A tree's crown: a disc of radius `radius` metres at `height` metres above ground point
/// (`x`, `y`). Drawn over the objects, it hides what passes under it (and, standing above
/// the ground plane, it moves with parallax, as real trees do).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Canopy {
    /// Ground position of the trunk, metres.
    pub x: f64,
    /// Ground position of the trunk, metres (y).
    pub y: f64,
    /// Crown radius, metres.
    pub radius: f64,
    /// Crown height above ground, metres.
    pub height: f64,
}

/// Renders one frame of `objects` seen from `pose`, among `buildings`, tree crowns
/// `canopies` over them.
pub fn render(
    camera: &Camera,
    pose: &Pose,
    texture: &GroundTexture,
    objects: &[Object],
    (canopies, buildings): (&[Canopy], &[Building]),
    noise_seed: u64,
) -> Frame {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let g = camera.ground_to_image(pose);
    let ginv = g
        .inverse()
        .expect("ground homography of a camera above the ground is invertible");
    let det = ginv.0.determinant().abs();
    let mut rgb = vec![0f32; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let p = ginv.0 * Vector3::new(x as f64, y as f64, 1.0);
            let (gx, gy) = (p.x / p.z, p.y / p.z);
            // Ground area of one pixel: |det(H)| / |w|^3 for the map x -> Hx / w.
            let footprint = (det / p.z.abs().powi(3)).sqrt();
            let c = texture.sample(gx, gy, footprint, noise_seed);
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    // Which building's face each pixel shows (index + 1; 0: none).
    let faces = draw_buildings(camera, pose, texture, buildings, &mut rgb);
    let rays = Rays::new(camera, pose);
    // Objects far to near.
    let r = Camera::rotation(pose);
    let mut order: Vec<(f64, usize)> = objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            let c = r * (Vector3::new(o.x, o.y, o.height / 2.0) - pose.position);
            (c.z > 1.0).then_some((c.z, i))
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut ids = vec![0u32; w * h];
    let mut candidates: Vec<(usize, i32, BoxLTWH, f64)> = Vec::new();
    for &(depth, i) in &order {
        let o = &objects[i];
        // A pixel showing a building's face nearer than the object keeps the building.
        let hidden = |x: usize, y: usize| match faces.get(y * w + x).copied().unwrap_or(0) {
            0 => false,
            b => rays
                .entry(&buildings[b as usize - 1], x as f64, y as f64)
                .is_some_and(|t| t < depth),
        };
        let mut pts = [(0.0, 0.0); 8];
        let mut ok = true;
        for (k, c) in o.corners().iter().enumerate() {
            match camera.project(pose, c) {
                Some(p) => pts[k] = p,
                None => ok = false,
            }
        }
        if !ok {
            continue;
        }
        let (minx, maxx) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        let (miny, maxy) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.1), a.1.max(p.1))
        });
        if maxx < 0.0 || maxy < 0.0 || minx > w as f64 || miny > h as f64 {
            continue;
        }
        let hull = convex_hull(&pts);
        let area = polygon_area(&hull);
        let id = i as u32 + 1;
        let side = shade(o.colour, 0.62);
        fill_convex(&hull, w, h, |x, y| {
            if hidden(x, y) {
                return;
            }
            ids[y * w + x] = id;
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&side);
        });
        let top = convex_hull(&pts[4..8]);
        let roof = if o.class == PEDESTRIAN {
            [45.0, 35.0, 30.0]
        } else {
            o.colour
        };
        fill_convex(&top, w, h, |x, y| {
            if hidden(x, y) {
                return;
            }
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&roof);
        });
        if o.class != PEDESTRIAN {
            // Windscreen: a dark band across the front part of the roof.
            let lerp = |a: (f64, f64), b: (f64, f64), t: f64| {
                (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
            };
            // Top corners 4 (front-left), 5 (rear-left), 6 (rear-right), 7 (front-right).
            let band = [
                lerp(pts[4], pts[5], 0.12),
                lerp(pts[4], pts[5], 0.32),
                lerp(pts[7], pts[6], 0.32),
                lerp(pts[7], pts[6], 0.12),
            ];
            let glass = shade(o.colour, 0.25);
            fill_convex(&convex_hull(&band), w, h, |x, y| {
                if hidden(x, y) {
                    return;
                }
                rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&glass);
            });
        }
        let bbox = BoxLTWH {
            left: minx.max(0.0),
            top: miny.max(0.0),
            width: maxx.min(w as f64) - minx.max(0.0),
            height: maxy.min(h as f64) - miny.max(0.0),
        };
        candidates.push((i, o.class, bbox, area));
    }
    for c in canopies {
        let ring: Option<Vec<(f64, f64)>> = (0..16)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                let p = Vector3::new(c.x + c.radius * a.cos(), c.y + c.radius * a.sin(), c.height);
                camera.project(pose, &p)
            })
            .collect();
        let Some(ring) = ring else {
            continue;
        };
        let hull = convex_hull(&ring);
        // Leaves: dark green with a little texture from the ground position.
        let tone = 0.85 + 0.3 * ((c.x * 12.9898 + c.y * 78.233).sin() * 0.5 + 0.5) as f32;
        let leaf = [38.0 * tone, 72.0 * tone, 34.0 * tone];
        fill_convex(&hull, w, h, |x, y| {
            ids[y * w + x] = 0;
            let n = (((x * 7 + y * 13) % 9) as f32 - 4.0) * 3.0;
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[
                leaf[0] + n,
                leaf[1] + n,
                leaf[2] + n,
            ]);
        });
    }
    let mut seen = vec![0u32; objects.len() + 1];
    for &id in &ids {
        seen[id as usize] += 1;
    }
    let visible = candidates
        .into_iter()
        .filter_map(|(i, class, bbox, area)| {
            let n = seen[i + 1];
            (n > 0 && bbox.width >= 1.0 && bbox.height >= 1.0).then(|| Visible {
                object: i,
                class,
                bbox,
                visibility: ((n as f64 / area.max(1.0)) as f32).min(1.0),
            })
        })
        .collect();
    // Sensor noise, a cheap hash per pixel.
    let mut state = noise_seed | 1;
    let bytes = rgb
        .iter()
        .map(|&v| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let n = ((state >> 40) & 7) as f32 - 3.5;
            (v + n).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    Frame {
        rgb: bytes,
        visible,
    }
}

/// Draws the faces of `buildings` that face the camera, far buildings first: roofs textured
/// (a photograph tile, fixed to the roof so its features move with the roof's parallax), walls
/// a shaded concrete grey. Returns, per pixel, the index + 1 of the building shown (0: none).
fn draw_buildings(
    camera: &Camera,
    pose: &Pose,
    texture: &GroundTexture,
    buildings: &[Building],
    rgb: &mut [f32],
) -> Vec<u16> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut faces = vec![0u16; if buildings.is_empty() { 0 } else { w * h }];
    let c = pose.position;
    let mut order: Vec<(f64, usize)> = buildings
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let (x, y) = ((b.x0 + b.x1) / 2.0 - c.x, (b.y0 + b.y1) / 2.0 - c.y);
            (x * x + y * y, i)
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(_, i) in &order {
        let b = &buildings[i];
        let corners = b.corners();
        let pts: Option<Vec<(f64, f64)>> =
            corners.iter().map(|p| camera.project(pose, p)).collect();
        let Some(pts) = pts else {
            continue;
        };
        let (minx, maxx, miny, maxy) = pts.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |a, p| (a.0.min(p.0), a.1.max(p.0), a.2.min(p.1), a.3.max(p.1)),
        );
        if maxx < 0.0 || maxy < 0.0 || minx > w as f64 || miny > h as f64 {
            continue;
        }
        let id = i as u16 + 1;
        // Walls facing the camera: (corner indices, faces it, shade).
        let walls = [
            ([0, 1, 5, 4], c.y < b.y0, 0.78),
            ([1, 2, 6, 5], c.x > b.x1, 0.66),
            ([2, 3, 7, 6], c.y > b.y1, 0.84),
            ([3, 0, 4, 7], c.x < b.x0, 0.58),
        ];
        for (k, facing, tone) in walls {
            if !facing {
                continue;
            }
            let quad: Vec<(f64, f64)> = k.iter().map(|&j| pts[j]).collect();
            let wall = [168.0 * tone, 162.0 * tone, 152.0 * tone];
            fill_convex(&convex_hull(&quad), w, h, |x, y| {
                faces[y * w + x] = id;
                rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&wall);
            });
        }
        if c.z <= b.height {
            continue;
        }
        // The roof plane z = height seen from the pose lowered by the height is a ground plane.
        let mut lowered = *pose;
        lowered.position.z -= b.height;
        let Some(roof_inv) = camera.ground_to_image(&lowered).inverse() else {
            continue;
        };
        let det = roof_inv.0.determinant().abs();
        let roof: Vec<(f64, f64)> = pts[4..8].to_vec();
        fill_convex(&convex_hull(&roof), w, h, |x, y| {
            let p = roof_inv.0 * Vector3::new(x as f64, y as f64, 1.0);
            let footprint = (det / p.z.abs().powi(3)).sqrt();
            // Another part of the photographs than the ground under it, and greyer.
            let t = texture.photo(p.x / p.z + 7_013.0, p.y / p.z - 5_011.0, footprint);
            let g = (t[0] + t[1] + t[2]) / 3.0;
            faces[y * w + x] = id;
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[
                0.5 * t[0] + 0.4 * g,
                0.5 * t[1] + 0.4 * g,
                0.5 * t[2] + 0.4 * g,
            ]);
        });
    }
    faces
}

/// Night: every pixel dark (a fifth of its level) under sensor noise (uniform, +-12 levels,
/// new in every frame).
pub fn darken_with_noise(rgb: &mut [u8], noise_seed: u64) {
    let mut state = noise_seed | 1;
    for v in rgb.iter_mut() {
        // xorshift64
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let noise = (state % 25) as f32 - 12.0;
        *v = (*v as f32 * 0.2 + 8.0 + noise).clamp(0.0, 255.0) as u8;
    }
}

/// Camera-side degradations of a rendered frame: exposure gain and motion blur along the
/// image motion `blur` (pixels during the exposure), as real drone footage has.
pub fn degrade(rgb: &mut [u8], width: usize, height: usize, gain: f32, blur: (f64, f64)) {
    let len = (blur.0 * blur.0 + blur.1 * blur.1).sqrt();
    let taps = len.ceil().clamp(1.0, 24.0) as usize;
    let src = rgb.to_vec();
    for y in 0..height {
        for x in 0..width {
            let mut acc = [0f32; 3];
            for k in 0..taps {
                let s = if taps == 1 {
                    0.0
                } else {
                    k as f64 / (taps - 1) as f64 - 0.5
                };
                let sx = (x as f64 + s * blur.0)
                    .round()
                    .clamp(0.0, width as f64 - 1.0) as usize;
                let sy = (y as f64 + s * blur.1)
                    .round()
                    .clamp(0.0, height as f64 - 1.0) as usize;
                let i = (sy * width + sx) * 3;
                for c in 0..3 {
                    acc[c] += src[i + c] as f32;
                }
            }
            let o = (y * width + x) * 3;
            for c in 0..3 {
                rgb[o + c] = (acc[c] / taps as f32 * gain).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}
