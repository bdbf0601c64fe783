//! A simulated detector: the true boxes with jitter proportional to their size, misses that
//! depend on size and visibility, a share of true hits with low scores (so two-stage association
//! matters) and false positives, some of them recurring at fixed places like real false alarms.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::detection::Detection;
use crate::geometry::BoxLTWH;
use crate::synth::config::WeakScores;

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller.
    let u1: f64 = rng.random_range(1e-12..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Correlation from one frame to the next of the correlated detector noise (`--det-bias`).
pub const BIAS_RHO: f64 = 0.95;

/// A slowly drifting per-object bias of unit variance (cx, cy, w, h): AR(1) with rho
/// [`BIAS_RHO`], started from its stationary distribution.
pub fn drift_bias(rng: &mut ChaCha8Rng, bias: Option<[f64; 4]>) -> [f64; 4] {
    let innovation = (1.0 - BIAS_RHO * BIAS_RHO).sqrt();
    match bias {
        Some(b) => b.map(|v| BIAS_RHO * v + innovation * gauss(rng)),
        None => std::array::from_fn(|_| gauss(rng)),
    }
}

/// A true box as a detector reports it: the centre moved by (4% of the size + `extra` px) and
/// the size by 5%, Gaussian (four draws, in this order), each error `white` times the
/// per-frame draw plus the object's `bias` (the correlated part, already scaled).
fn jittered(rng: &mut ChaCha8Rng, b: &BoxLTWH, extra: f64, white: f64, bias: &[f64; 4]) -> BoxLTWH {
    jittered_by(|| gauss(rng), b, extra, white, bias)
}

/// [`jittered`] with its four unit normals (centre x, y, width, height, in that order) from
/// `normal`.
fn jittered_by(
    mut normal: impl FnMut() -> f64,
    b: &BoxLTWH,
    extra: f64,
    white: f64,
    bias: &[f64; 4],
) -> BoxLTWH {
    let (w, h) = (b.width, b.height);
    let cx = b.left + w / 2.0 + (0.04 * w + extra) * (white * normal() + bias[0]);
    let cy = b.top + h / 2.0 + (0.04 * h + extra) * (white * normal() + bias[1]);
    let nw = (w * (1.0 + 0.05 * (white * normal() + bias[2]))).max(1.0);
    let nh = (h * (1.0 + 0.05 * (white * normal() + bias[3]))).max(1.0);
    BoxLTWH {
        left: cx - nw / 2.0,
        top: cy - nh / 2.0,
        width: nw,
        height: nh,
    }
}

/// Misses correlated in time, as occlusion makes them: an object starts a run of missed frames
/// with a small probability per frame (higher when small), and the run lasts a geometric number
/// of frames (mean about 8). `state` maps an object to the frames of its run still to come.
pub fn occlusion_misses(
    rng: &mut ChaCha8Rng,
    state: &mut std::collections::HashMap<usize, u32>,
    object: usize,
    small: f64,
) -> bool {
    if let Some(left) = state.get_mut(&object) {
        if *left > 0 {
            *left -= 1;
            return true;
        }
    }
    let p = 0.02 + 0.04 * (1.0 - smoothstep(8.0, 30.0, small));
    if rng.random_bool(p) {
        let u: f64 = rng.random_range(1e-9..1.0);
        let run = 1 + (-u.ln() * 7.0) as u32;
        state.insert(object, run.min(40) - 1);
        return true;
    }
    false
}

/// A weak detector whose errors persist ([`SynthConfig::weak_persist`]): every draw it makes
/// about one object or clutter place (found or not, its duplicates and their kind, how loose
/// its box is, its jitter, its score) is a per-object latent drifting in time (AR(1) over a
/// unit normal, correlation `exp(-1 / frames)` from one of its draws to the next: found or not
/// every frame the object is in view, the others every frame it is found; uniforms and chances
/// read through the normal CDF) instead of a fresh draw: a real detector is a function of the
/// picture, and consecutive pictures are nearly the same, so it finds one person all along and
/// misses another, and repeats a box's error in the next frame. Each frame's distribution is
/// unchanged (its recall, looseness and scores).
///
/// [`SynthConfig::weak_persist`]: crate::synth::SynthConfig::weak_persist
pub struct Persistent {
    rho: f64,
    rng: ChaCha8Rng,
    latent: std::collections::HashMap<(usize, u8), f64>,
}

impl Persistent {
    /// Errors persisting over about `frames` frames, drawn from `seed`.
    pub fn new(frames: f64, seed: u64) -> Self {
        Self {
            rho: (-1.0 / frames.max(1e-9)).exp(),
            rng: rand::SeedableRng::seed_from_u64(seed),
            latent: Default::default(),
        }
    }

    /// The unit normal of `key`'s draw `slot` in this frame (the latent steps once a call).
    fn normal(&mut self, key: usize, slot: u8) -> f64 {
        let e = gauss(&mut self.rng);
        let z = match self.latent.get(&(key, slot)) {
            Some(&z) => self.rho * z + (1.0 - self.rho * self.rho).sqrt() * e,
            None => e,
        };
        self.latent.insert((key, slot), z);
        z
    }
}

/// Where a weak detector's draws come from: the frame's generator, or persistent latents.
struct Draws<'a> {
    rng: &'a mut ChaCha8Rng,
    persist: Option<&'a mut Persistent>,
}

impl Draws<'_> {
    fn normal(&mut self, key: usize, slot: u8) -> f64 {
        match self.persist.as_deref_mut() {
            Some(p) => p.normal(key, slot),
            None => gauss(self.rng),
        }
    }

    fn chance(&mut self, key: usize, slot: u8, p: f64) -> bool {
        match self.persist.as_deref_mut() {
            Some(l) => normal_cdf(l.normal(key, slot)) < p,
            None => self.rng.random_bool(p.clamp(0.0, 1.0)),
        }
    }

    fn uniform(&mut self, key: usize, slot: u8, range: std::ops::Range<f64>) -> f64 {
        match self.persist.as_deref_mut() {
            Some(l) => range.start + (range.end - range.start) * normal_cdf(l.normal(key, slot)),
            None => self.rng.random_range(range),
        }
    }
}

/// The standard normal CDF (Abramowitz and Stegun 7.1.26 for erf, error below 1.5e-7).
fn normal_cdf(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-x * x).exp();
    if z >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// Keys of clutter places among the persistent latents (objects are keyed by their index).
const PLACE_KEY: usize = 1 << 40;

/// A true object as the detector sees it in one frame.
pub struct Truth {
    /// Its object's index (a weak detector with ranked scores sees an object confidently or
    /// weakly throughout).
    pub object: usize,
    /// Its image box.
    pub bbox: BoxLTWH,
    /// Share of the box that is seen.
    pub visibility: f32,
    /// VisDrone class.
    pub class: i32,
    /// The correlated part of the detector's error for this object (unit variance times the
    /// square root of the share, see [`drift_bias`]); zeros for white noise.
    pub bias: [f64; 4],
}

/// Detections of one frame. `small_jitter` (px, 0 for the standard detector) adds position
/// and size noise that grows as boxes get smaller, as real detectors jitter on small objects;
/// `white` scales the per-frame part of the jitter (1 for white noise; each truth carries its
/// correlated part).
#[allow(clippy::too_many_arguments)]
pub fn detect(
    rng: &mut ChaCha8Rng,
    frame: u32,
    truths: &[Truth],
    recurring_fp: &[BoxLTWH],
    width: u32,
    height: u32,
    small_jitter: f64,
    white: f64,
) -> Vec<Detection> {
    let mut out = Vec::new();
    for t in truths {
        let b = t.bbox;
        let small = b.width.min(b.height);
        let v = t.visibility as f64;
        let p = 0.97 * smoothstep(0.08, 0.45, v) * smoothstep(3.0, 12.0, small);
        if !rng.random_bool(p.clamp(0.0, 1.0)) {
            continue;
        }
        let extra = small_jitter * (1.0 - smoothstep(8.0, 40.0, small));
        let bbox = jittered(rng, &b, extra, white, &t.bias);
        let p_low = 0.12 + 0.35 * (1.0 - v) + 0.2 * (1.0 - smoothstep(8.0, 30.0, small));
        let score = if rng.random_bool(p_low.clamp(0.0, 0.9)) {
            rng.random_range(0.1..0.5)
        } else {
            0.5 + 0.45 * rng.random::<f64>().sqrt()
        };
        out.push(Detection {
            frame,
            bbox,
            score: score as f32,
            class: t.class,
        });
    }
    // Random false positives: about 5% of the true objects, sized like them.
    let n_fp = {
        let lambda = 0.05 * truths.len() as f64 + 0.5;
        let mut k = 0;
        let mut p = (-lambda).exp();
        let mut s = p;
        let u: f64 = rng.random();
        while u > s && k < 100 {
            k += 1;
            p *= lambda / k as f64;
            s += p;
        }
        k
    };
    for _ in 0..n_fp {
        let (bw, bh, class) = match truths.get(rng.random_range(0..truths.len().max(1))) {
            Some(t) => (t.bbox.width, t.bbox.height, t.class),
            None => (30.0, 20.0, 4),
        };
        let s = rng.random_range(0.7..1.3);
        let (bw, bh) = ((bw * s).max(4.0), (bh * s).max(4.0));
        let left = rng.random_range(0.0..(width as f64 - bw).max(1.0));
        let top = rng.random_range(0.0..(height as f64 - bh).max(1.0));
        let score = if rng.random_bool(0.2) {
            rng.random_range(0.5..0.8)
        } else {
            rng.random_range(0.1..0.5)
        };
        out.push(Detection {
            frame,
            bbox: BoxLTWH {
                left,
                top,
                width: bw,
                height: bh,
            },
            score: score as f32,
            class,
        });
    }
    // Recurring false alarms at fixed ground places, seen 40% of the frames they are in view.
    for b in recurring_fp {
        if rng.random_bool(0.4) {
            out.push(Detection {
                frame,
                bbox: *b,
                score: rng.random_range(0.3..0.7),
                class: 4,
            });
        }
    }
    out
}

/// A Poisson draw of mean `lambda` (Knuth's method; small means only).
fn poisson(rng: &mut ChaCha8Rng, lambda: f64) -> usize {
    let mut k = 0;
    let mut p = (-lambda).exp();
    let mut s = p;
    let u: f64 = rng.random();
    while u > s && k < 200 {
        k += 1;
        p *= lambda / k as f64;
        s += p;
    }
    k
}

/// A weak detector's detections of one frame, shaped after real ones (issue 42: OpenCV's HOG
/// people detector and SSDLite on tiles, recall 0.25-0.49 and precision 0.2-0.48 with no score
/// threshold, a hit's mean IoU 0.67-0.71, 41-74% of false boxes recurring in the next frame,
/// 25-65% near a true object, true and false scores overlapping):
/// - a true object is found with a probability that falls with its size and occlusion (at most
///   0.85, for large unoccluded objects);
/// - its box is loose: 4-24% taller and 0-20% wider than the object, its centre off by 7% of
///   the size (and more on small boxes), so a hit's IoU is about 0.7;
/// - 40% of the found objects get a duplicate: a part (the upper half) or a box half as large
///   again around the whole, scored below the object's own;
/// - `clutter` places (ground-fixed boxes in view, with their index) fire in 85% of the frames,
///   each with a score of its own (0.2 to 0.7) plus noise: false boxes that persist and move
///   with the ground;
/// - random false boxes, about 3% of the objects in view, sized like them;
/// - scores: a true box 0.66 on average (spread 0.17), a false one mostly 0.1 to 0.7.
///
/// `white` scales the per-frame jitter as in [`detect`] (the truths carry the correlated part).
/// With [`WeakScores::Ranked`] it finds more (at most 0.95, falling later with size and
/// occlusion), scores six objects in ten about 0.80 and the rest about 0.36 every frame, its
/// clutter places fire in 80% of the frames (most of them scored 0.1 to 0.3, one in twelve
/// 0.76) nearly every found object has a duplicate (some two), and it adds more random false boxes
/// (0.1 per object in view, scored 0.1 to 0.45, most of them low), the duplicates scored
/// 0.3 to 0.75 of the object's. `shifted` of the found objects also get a shifted copy (see
/// [`SynthConfig::weak_shifted`](crate::synth::SynthConfig::weak_shifted)). With `persist`,
/// the draws about each object and clutter place
/// persist in time ([`Persistent`]); the random false boxes stay random. `loose` scales the
/// spread of a found object's box errors (how loose it is and its jitter; 1 as described,
/// see [`SynthConfig::weak_loose`](crate::synth::SynthConfig::weak_loose)).
#[allow(clippy::too_many_arguments)]
pub fn detect_weak(
    rng: &mut ChaCha8Rng,
    frame: u32,
    truths: &[Truth],
    clutter: &[(usize, BoxLTWH)],
    (width, height): (u32, u32),
    white: f64,
    scores: WeakScores,
    shifted: f64,
    loose: f64,
    persist: Option<&mut Persistent>,
) -> Vec<Detection> {
    let mut d = Draws { rng, persist };
    let ranked = scores == WeakScores::Ranked;
    let mut out = Vec::new();
    let push = |out: &mut Vec<Detection>, bbox: BoxLTWH, score: f64, class: i32| {
        out.push(Detection {
            frame,
            bbox,
            score: score.clamp(0.02, 0.99) as f32,
            class,
        })
    };
    for t in truths {
        let b = t.bbox;
        let small = b.width.min(b.height);
        let v = t.visibility as f64;
        let p = if ranked {
            0.95 * smoothstep(0.05, 0.5, v) * smoothstep(3.0, 18.0, small)
        } else {
            0.85 * smoothstep(0.1, 0.6, v) * smoothstep(4.0, 24.0, small)
        };
        let o = t.object;
        if !d.chance(o, 0, p) {
            continue;
        }
        // Loose: larger, taller more than wider, and off-centre.
        let grow_h = 1.14 + 0.05 * loose * d.normal(o, 1);
        let grow_w = 1.1 + 0.05 * loose * d.normal(o, 2);
        let extra = 2.0 * (1.0 - smoothstep(8.0, 40.0, small));
        let loose_box = BoxLTWH {
            left: b.left + b.width * (1.0 - grow_w) / 2.0,
            top: b.top + b.height * (1.0 - grow_h) / 2.0,
            width: b.width * grow_w,
            height: b.height * grow_h,
        };
        let mut bias = t.bias;
        bias.iter_mut().for_each(|x| *x *= 1.4);
        let mut slot = 2;
        let mut next = || {
            slot += 1;
            slot
        };
        let bbox = jittered_by(
            || d.normal(o, next()),
            &loose_box,
            extra,
            1.4 * loose * white,
            &bias,
        );
        let score = if ranked {
            // Six objects in ten seen confidently, the rest weakly, every frame alike.
            match unit_hash(t.object as u64 ^ 0x7363_6f72) < 0.6 {
                true => 0.80 + 0.10 * d.normal(o, 7),
                false => 0.36 + 0.14 * d.normal(o, 7),
            }
        } else {
            0.66 + 0.17 * d.normal(o, 7)
        };
        push(&mut out, bbox, score, t.class);
        // Duplicates: ranked (tiles overlapping) nearly every object has one, some two.
        let copies = match ranked {
            false => d.chance(o, 8, 0.4) as usize,
            true => d.chance(o, 8, 0.9) as usize + d.chance(o, 9, 0.4) as usize,
        };
        for c in 0..copies as u8 {
            let base = 10 + 3 * c;
            let dup = if d.chance(o, base, 0.5) {
                // A part: the upper half.
                BoxLTWH {
                    height: bbox.height * d.uniform(o, base + 1, 0.45..0.6),
                    ..bbox
                }
            } else {
                // The whole and its surroundings.
                let g = d.uniform(o, base + 1, 1.4..1.7);
                BoxLTWH {
                    left: bbox.left - bbox.width * (g - 1.0) / 2.0,
                    top: bbox.top - bbox.height * (g - 1.0) / 2.0,
                    width: bbox.width * g,
                    height: bbox.height * g,
                }
            };
            let below = if ranked { 0.3..0.75 } else { 0.5..0.9 };
            push(
                &mut out,
                dup,
                score * d.uniform(o, base + 2, below),
                t.class,
            );
        }
        // A shifted copy: a neighbouring window kept beside the object's (slots 20-24, drawn
        // only when asked for, so the other presets' draws are unchanged).
        if shifted > 0.0 && d.chance(o, 20, shifted) {
            let by = d.uniform(o, 21, 0.25..0.5);
            let size = d.uniform(o, 22, 0.85..1.15);
            let side = d.uniform(o, 23, 0.0..4.0) as u8;
            let (dx, dy) = match side {
                0 => (by, 0.0),
                1 => (-by, 0.0),
                2 => (0.0, by),
                _ => (0.0, -by),
            };
            let (w, h) = (bbox.width * size, bbox.height * size);
            // Inside the picture, as a detector's boxes are.
            let left = (bbox.left + bbox.width * dx + (bbox.width - w) / 2.0).max(0.0);
            let top = (bbox.top + bbox.height * dy + (bbox.height - h) / 2.0).max(0.0);
            let right = (left + w).min(width as f64);
            let bottom = (top + h).min(height as f64);
            let copy_score = score * d.uniform(o, 24, 0.6..1.05);
            if right - left >= 2.0 && bottom - top >= 2.0 {
                let copy = BoxLTWH {
                    left,
                    top,
                    width: right - left,
                    height: bottom - top,
                };
                push(&mut out, copy, copy_score, t.class);
            }
        }
    }
    for &(k, b) in clutter {
        let place = PLACE_KEY + k;
        if !d.chance(place, 0, if ranked { 0.8 } else { 0.85 }) {
            continue;
        }
        // Each place its own typical score (a function of its index, so it is the same every
        // frame), plus noise; ranked, most places low, one in twelve as confident as an object.
        let u = ((k as u64).wrapping_mul(0x9e37_79b9) % 1000) as f64 / 1000.0;
        let base = match ranked {
            false => 0.2 + 0.5 * u,
            true if u > 11.0 / 12.0 => 0.76,
            true => 0.1 + 0.45 * u * u,
        };
        let mut slot = 0;
        let mut next = || {
            slot += 1;
            slot
        };
        let bbox = jittered_by(|| d.normal(place, next()), &b, 0.0, 0.6, &[0.0; 4]);
        let class = truths.get(k % truths.len().max(1)).map_or(4, |t| t.class);
        push(&mut out, bbox, base + 0.08 * d.normal(place, 5), class);
    }
    let rng = d.rng;
    let random = if ranked { 0.1 } else { 0.03 };
    for _ in 0..poisson(rng, random * truths.len() as f64 + 0.5) {
        let (bw, bh, class) = match truths.get(rng.random_range(0..truths.len().max(1))) {
            Some(t) => (t.bbox.width, t.bbox.height, t.class),
            None => (30.0, 20.0, 4),
        };
        let s = rng.random_range(0.7..1.4);
        let (bw, bh) = ((bw * s).max(4.0), (bh * s).max(4.0));
        let left = rng.random_range(0.0..(width as f64 - bw).max(1.0));
        let top = rng.random_range(0.0..(height as f64 - bh).max(1.0));
        let bbox = BoxLTWH {
            left,
            top,
            width: bw,
            height: bh,
        };
        let score = match ranked {
            false => rng.random_range(0.1..0.6),
            true => 0.1 + 0.35 * rng.random::<f64>().powi(2),
        };
        push(&mut out, bbox, score, class);
    }
    out
}

/// A number in [0, 1) from `k`, the same every time (a per-object or per-place draw).
fn unit_hash(k: u64) -> f64 {
    let mut x = k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x ^= x >> 31;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 29;
    (x % 1_000_000) as f64 / 1_000_000.0
}

/// The crowd scene's detector: every true box in view, with the standard jitter (4% of the box
/// in position, 5% in size) and a confident score; no misses, no false alarms.
/// `white` as in [`detect`].
pub fn detect_every(
    rng: &mut ChaCha8Rng,
    frame: u32,
    truths: &[Truth],
    white: f64,
) -> Vec<Detection> {
    truths
        .iter()
        .filter(|t| t.visibility > 0.3)
        .map(|t| {
            let bbox = jittered(rng, &t.bbox, 0.0, white, &t.bias);
            Detection {
                frame,
                bbox,
                score: (0.6 + 0.35 * rng.random::<f64>()) as f32,
                class: t.class,
            }
        })
        .collect()
}
