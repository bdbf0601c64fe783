//! A simulated detector: the true boxes with jitter proportional to their size, misses that
//! depend on size and visibility, a share of true hits with low scores (so two-stage association
//! matters) and false positives, some of them recurring at fixed places like real false alarms.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::detection::Detection;
use crate::geometry::BoxLTWH;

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
    let (w, h) = (b.width, b.height);
    let cx = b.left + w / 2.0 + (0.04 * w + extra) * (white * gauss(rng) + bias[0]);
    let cy = b.top + h / 2.0 + (0.04 * h + extra) * (white * gauss(rng) + bias[1]);
    let nw = (w * (1.0 + 0.05 * (white * gauss(rng) + bias[2]))).max(1.0);
    let nh = (h * (1.0 + 0.05 * (white * gauss(rng) + bias[3]))).max(1.0);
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

/// A true object as the detector sees it in one frame.
pub struct Truth {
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
