//! The ground: tiles of real aerial photographs (`assets/aero1.jpg`, `assets/aero3.jpg`, from
//! OpenCV's samples; see `assets/README.md`), each tile flipped by a seeded hash so neighbours
//! differ, with a grid of asphalt roads and lane markings painted over them. Sampled bilinearly
//! from a mip level chosen by the pixel's ground footprint, so high views do not alias.

/// What the ground looks like: the aerial photographs, or a surface that says little to a
/// feature detector (the camera stage fails there and the boxes must carry the motion).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Ground {
    /// Tiles of aerial photographs with roads.
    #[default]
    Photo,
    /// Snow or sand: nearly uniform, with faint drifts metres wide.
    Snow,
    /// Open water: dark blue, its ripples new in every frame.
    Water,
    /// Night: the photographs dark, under heavy sensor noise (added to the whole frame).
    Night,
}

impl Ground {
    /// The sequence name's suffix (empty for the photographs).
    pub fn suffix(&self) -> &'static str {
        match self {
            Ground::Photo => "",
            Ground::Snow => "-snow",
            Ground::Water => "-water",
            Ground::Night => "-night",
        }
    }
}

/// Smooth value noise in [0, 1] at (x, y) in cells, from `seed` (bilinear between hashed
/// corners, smoothstep-weighted).
fn value_noise(seed: u64, x: f64, y: f64) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let corner = |i: f64, j: f64| -> f64 {
        let h = hash64(seed ^ hash64((i as i64 as u64) ^ ((j as i64 as u64) << 32)));
        (h >> 11) as f64 / (1u64 << 53) as f64
    };
    let top = corner(x0, y0) * (1.0 - sx) + corner(x0 + 1.0, y0) * sx;
    let bot = corner(x0, y0 + 1.0) * (1.0 - sx) + corner(x0 + 1.0, y0 + 1.0) * sx;
    (top * (1.0 - sy) + bot * sy) as f32
}

/// Metres per texel of the photographs at full resolution.
pub const TEXEL_M: f64 = 0.05;
/// Half width of a road, metres.
pub const ROAD_HALF_WIDTH: f64 = 5.0;

struct Mip {
    width: usize,
    height: usize,
    rgb: Vec<[f32; 3]>,
}

impl Mip {
    fn down(&self) -> Mip {
        let (w, h) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut rgb = vec![[0f32; 3]; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = [0f32; 3];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let sx = (2 * x + dx).min(self.width - 1);
                    let sy = (2 * y + dy).min(self.height - 1);
                    let p = self.rgb[sy * self.width + sx];
                    for c in 0..3 {
                        s[c] += p[c] * 0.25;
                    }
                }
                rgb[y * w + x] = s;
            }
        }
        Mip {
            width: w,
            height: h,
            rgb,
        }
    }

    /// Bilinear sample at texel coordinates, clamped to the edge.
    fn sample(&self, u: f64, v: f64) -> [f32; 3] {
        let u = (u - 0.5).clamp(0.0, (self.width - 1) as f64);
        let v = (v - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (u.floor() as usize, v.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
        let p = |x: usize, y: usize| self.rgb[y * self.width + x];
        let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
        let mut out = [0f32; 3];
        for k in 0..3 {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bot = c[k] + (d[k] - c[k]) * fx;
            out[k] = top + (bot - top) * fy;
        }
        out
    }
}

/// One photograph with its mip chain.
struct Photo {
    mips: Vec<Mip>,
}

impl Photo {
    fn decode(bytes: &[u8]) -> Photo {
        let img = image::load_from_memory(bytes)
            .expect("bundled aerial photograph decodes")
            .to_rgb8();
        let (w, h) = img.dimensions();
        let rgb = img
            .pixels()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        let mut mips = vec![Mip {
            width: w as usize,
            height: h as usize,
            rgb,
        }];
        while mips.len() < 6 {
            let next = mips.last().expect("level 0").down();
            mips.push(next);
        }
        Photo { mips }
    }
}

/// Grid of roads: lines X = x0 + k * spacing and Y = y0 + k * spacing.
#[derive(Clone, Copy, Debug)]
pub struct RoadGrid {
    /// Distance between neighbouring roads, metres.
    pub spacing: f64,
    /// X of road 0, metres.
    pub x0: f64,
    /// Y of road 0, metres.
    pub y0: f64,
}

impl RoadGrid {
    /// Signed distance from X to the nearest road along X, and that road's index.
    pub fn nearest_x(&self, x: f64) -> (f64, i64) {
        let k = ((x - self.x0) / self.spacing).round();
        (x - (self.x0 + k * self.spacing), k as i64)
    }
    /// Signed distance from Y to the nearest road along Y, and that road's index.
    pub fn nearest_y(&self, y: f64) -> (f64, i64) {
        let k = ((y - self.y0) / self.spacing).round();
        (y - (self.y0 + k * self.spacing), k as i64)
    }
}

/// The ground's appearance: tiles of aerial photographs and a grid of roads.
pub struct GroundTexture {
    photos: Vec<Photo>,
    seed: u64,
    /// What the ground is.
    pub ground: Ground,
    /// The roads objects drive on.
    pub roads: RoadGrid,
}

fn hash64(mut x: u64) -> u64 {
    // splitmix64 finalizer
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

impl GroundTexture {
    /// A ground for `seed` with roads `roads`.
    pub fn new(seed: u64, roads: RoadGrid, ground: Ground) -> Self {
        let photos = vec![
            Photo::decode(include_bytes!("../../assets/aero1.jpg")),
            Photo::decode(include_bytes!("../../assets/aero3.jpg")),
        ];
        Self {
            photos,
            seed,
            ground,
            roads,
        }
    }

    /// Colour of the photographs alone (no roads) at (X, Y) metres, for a pixel whose
    /// footprint is `footprint_m`.
    pub fn photo(&self, x: f64, y: f64, footprint_m: f64) -> [f32; 3] {
        let level_f = (footprint_m / TEXEL_M).max(1.0).log2();
        let level = (level_f.round() as usize).min(5);
        let scale = (1usize << level) as f64;
        let base = &self.photos[0].mips[0];
        let (tw, th) = (base.width as f64 * TEXEL_M, base.height as f64 * TEXEL_M);
        let (ti, tj) = ((x / tw).floor(), (y / th).floor());
        let h = hash64(self.seed ^ hash64((ti as i64 as u64) ^ ((tj as i64 as u64) << 32)));
        let photo = &self.photos[(h & 1) as usize];
        let mip = &photo.mips[level];
        let mut u = (x - ti * tw) / TEXEL_M;
        let mut v = (y - tj * th) / TEXEL_M;
        if h & 2 != 0 {
            u = base.width as f64 - u;
        }
        if h & 4 != 0 {
            v = base.height as f64 - v;
        }
        mip.sample(u / scale, v / scale)
    }

    /// Colour of the ground at (X, Y) metres, for a pixel whose footprint is `footprint_m`, in
    /// the frame whose noise seed is `frame_seed` (water changes from frame to frame).
    pub fn sample(&self, x: f64, y: f64, footprint_m: f64, frame_seed: u64) -> [f32; 3] {
        match self.ground {
            Ground::Snow => {
                // Drifts 25 m wide of a few grey levels, nothing a corner detector sees.
                let v = 228.0 + 6.0 * value_noise(self.seed, x / 25.0, y / 25.0);
                return [v, v, v + 4.0];
            }
            Ground::Water => {
                // Slow colour changes 40 m wide, ripples 1.5 m wide drawn anew every frame.
                let base = 5.0 * value_noise(self.seed, x / 40.0, y / 40.0);
                let ripple = 6.0 * value_noise(frame_seed, x / 1.5, y / 1.5);
                return [26.0 + base, 58.0 + base + ripple, 80.0 + base + ripple];
            }
            Ground::Photo | Ground::Night => {}
        }
        let mut c = self.photo(x, y, footprint_m);
        // Roads: darkened photograph (so asphalt keeps texture) with painted markings.
        let (dx, kx) = self.roads.nearest_x(x);
        let (dy, ky) = self.roads.nearest_y(y);
        let on_x = dx.abs() < ROAD_HALF_WIDTH;
        let on_y = dy.abs() < ROAD_HALF_WIDTH;
        if on_x || on_y {
            let g = (c[0] + c[1] + c[2]) / 3.0;
            let asphalt = 48.0 + 0.25 * g;
            c = [asphalt, asphalt, asphalt * 1.03];
            let paint = |d: f64, along: f64| -> bool {
                let edge = (d.abs() - (ROAD_HALF_WIDTH - 0.4)).abs() < 0.1;
                let centre = d.abs() < 0.1 && along.rem_euclid(6.0) < 3.0;
                edge || centre
            };
            // Markings only away from the crossing, where one road's paint would cross another.
            let mark = if on_x && !on_y {
                paint(dx, y + kx as f64 * 1.7)
            } else if on_y && !on_x {
                paint(dy, x + ky as f64 * 2.3)
            } else {
                false
            };
            if mark {
                // A painted line thinner than the pixel footprint blends in partially.
                let cover = (0.2 / footprint_m).min(1.0) as f32;
                for ch in c.iter_mut() {
                    *ch = *ch * (1.0 - cover) + 225.0 * cover;
                }
            }
        }
        c
    }
}
