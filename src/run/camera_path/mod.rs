//! Offline: the camera path the boxes gave, made right with what the whole sequence knows,
//! before the tracks' boxes are placed (`track.camera_path`).
//!
//! Frame to frame, the boxes' motion ([`crate::track::box_motion`]) is fitted to the tracks'
//! predictions and one frame's detections, so it carries that frame's detection noise: about
//! 1 px at the frame's corners on the frameless dev scene (seeds 21-22, against the true
//! homographies), where box placement with the true motion instead gains 3.4 HOTA. Two steps,
//! each on the frames whose motion came from the boxes (or a stand-in):
//! - [`refit_from_tracks`]: each detection placed in the stabilized view by its own track's
//!   detections around it (a local line in time, itself left out), and the frame's motion
//!   corrected so that its detections land where their tracks say; a few rounds;
//! - [`smooth_box_motion`]: each frame's motion averaged with its neighbours' over time,
//!   never across a jerky camera's kick: the camera moves smoothly between kicks, the noise
//!   of one frame's detections does not. How much it is averaged follows how much of the
//!   frame-to-frame change that noise explains: a crowd's hundreds of boxes a frame give a
//!   precise motion, and what changes there is the camera.
//!
//! Frames whose motion was measured in the image stay as measured: a run of them (with the
//! frame before the run) moves as one rigid block, the run that holds the first frame does
//! not move at all (it fixes the stabilized view), and a textured sequence whose every motion
//! is measured is left exactly as it was — unless the image's record judged its motion worse
//! than the boxes', or the image failed on many frames (see [`place_camera`]'s `every_frame`).

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::detection::TrackRow;
use crate::fhe::Source;
use crate::geometry::dlt::{four_point, Point};
use crate::geometry::Homography;

/// Frames either side of a detection whose detections of the same track place it.
const WINDOW: u32 = 8;
/// Fewest neighbouring detections (with at least one on each side) that place a detection.
const MIN_NEIGHBOURS: usize = 4;
/// Rounds of placing the detections and correcting the frames.
const ROUNDS: usize = 3;
/// Fewest placed detections for a rotation and scale in a correction; below it (and above
/// one) a shift only.
const MIN_FOR_SIMILARITY: usize = 4;
/// Robust weights: residuals beyond this many robust standard deviations weigh less (Huber).
const HUBER: f64 = 1.5;
/// Reweighting passes of one correction's fit.
const REWEIGHTS: usize = 4;

/// A detection's place in its block's first frame and where its track puts it there.
type Pair = ([f64; 2], [f64; 2]);

/// One detection of a track: its 0-based frame and its box centre in that frame's pixels.
#[derive(Clone, Copy, Debug)]
struct Seen {
    frame: usize,
    centre: [f64; 2],
}

/// Whether the frames whose motion came from the boxes are at least
/// [`crate::track::IMAGE_FAILED_SHARE`] of `sources` (one entry a frame) and the image measured some
/// frame's motion itself: without frames there is no image to have failed.
pub fn image_often_failed(sources: &[Option<Source>]) -> bool {
    let count = |pick: fn(&Source) -> bool| sources.iter().flatten().filter(|s| pick(s)).count();
    let boxes = count(Source::is_boxes);
    let measured = count(|s| s.is_key() || *s == Source::Derived);
    measured > 0 && boxes as f64 >= crate::track::IMAGE_FAILED_SHARE * sources.len() as f64
}

/// Maps a point through a 3x3 matrix; `None` at or behind the horizon.
fn project(m: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    let v = m * Vector3::new(p[0], p[1], 1.0);
    (v[2].abs() > 1e-9).then(|| [v[0] / v[2], v[1] / v[2]])
}

/// Refits, in place, `to_prev[t]` = H(t-1 -> t) of every frame with `refit[t]`, from the tracks'
/// detected rows (`detected` lines up with `rows`). Returns how many frames were corrected.
/// A correction that would not be a finite, invertible map is not made.
pub fn refit_from_tracks(
    rows: &[TrackRow],
    detected: &[bool],
    to_prev: &mut [Homography],
    refit: &[bool],
    noise: &mut [Option<f64>],
) -> usize {
    let n = to_prev.len();
    if n < 2 || !refit.iter().skip(1).any(|&r| r) || detected.len() != rows.len() {
        return 0;
    }
    // Blocks: a refit frame starts one; a measured frame belongs to the block before it.
    let mut block = vec![0usize; n];
    let mut starts = vec![0usize];
    for t in 1..n {
        if refit.get(t).copied().unwrap_or(false) {
            starts.push(t);
        }
        block[t] = starts.len() - 1;
    }
    // Frame -> the first frame's view (the stabilized view), from the chain as tracked.
    let mut to_ref: Vec<Matrix3<f64>> = Vec::with_capacity(n);
    to_ref.push(Matrix3::identity());
    for t in 1..n {
        let back = to_prev[t].0.try_inverse().unwrap_or_else(Matrix3::identity);
        to_ref.push(to_ref[t - 1] * back);
    }
    let tracks = detections_by_track(rows, detected);
    let mut pairs: Vec<Vec<Pair>> = vec![Vec::new(); starts.len()];
    for _ in 0..ROUNDS {
        pairs.iter_mut().for_each(Vec::clear);
        // Each block's first frame's view, and each frame's pixels in it.
        let inv0: Vec<Option<Matrix3<f64>>> =
            starts.iter().map(|&t0| to_ref[t0].try_inverse()).collect();
        let in_block: Vec<Option<Matrix3<f64>>> = (0..n)
            .map(|t| inv0[block[t]].map(|i| i * to_ref[t]))
            .collect();
        // Tracks placed in parallel, their pairs gathered in track order (the same sums as
        // one thread's).
        let placed: Vec<Vec<(usize, Pair)>> = tracks
            .par_iter()
            .map(|track| place_track(track, &to_ref, &block, &inv0, &in_block))
            .collect();
        for (b, pair) in placed.into_iter().flatten() {
            pairs[b].push(pair);
        }
        // Block 0 holds the first frame: the view itself, never moved.
        for (b, found) in pairs.iter().enumerate().skip(1) {
            let Some((d, spread)) = fit_similarity(found) else {
                continue;
            };
            // How far off one frame's motion is from its detections' noise alone: the
            // residuals' spread over the square root of their number, per coordinate.
            if let Some(slot) = noise.get_mut(starts[b]) {
                *slot = Some(spread / (2.0 * found.len() as f64).sqrt());
            }
            // The block's frames through its first frame's view: R'(t) = R(t0) D R(t0)^-1 R(t).
            let t0 = starts[b];
            let Some(inv0) = to_ref[t0].try_inverse() else {
                continue;
            };
            let change = to_ref[t0] * d * inv0;
            let end = starts.get(b + 1).copied().unwrap_or(n);
            for r in &mut to_ref[t0..end] {
                *r = change * *r;
            }
        }
    }
    let mut corrected = 0;
    for &t in starts.iter().skip(1) {
        let Some(inv) = to_ref[t].try_inverse() else {
            continue;
        };
        let h = Homography(inv * to_ref[t - 1]).normalized();
        if h.0.iter().all(|v| v.is_finite()) && h.0.determinant().abs() > 1e-12 {
            to_prev[t] = h;
            corrected += 1;
        }
    }
    corrected
}

/// Each track's detections in frame order (rows are in frame order within a track's id).
fn detections_by_track(rows: &[TrackRow], detected: &[bool]) -> Vec<Vec<Seen>> {
    let mut order: Vec<usize> = (0..rows.len()).filter(|&k| detected[k]).collect();
    order.sort_by_key(|&k| (rows[k].id, rows[k].frame));
    order
        .chunk_by(|&a, &b| rows[a].id == rows[b].id)
        .map(|track| {
            track
                .iter()
                .map(|&k| {
                    let b = &rows[k].bbox;
                    Seen {
                        frame: rows[k].frame as usize - 1,
                        centre: [b.left + b.width / 2.0, b.top + b.height / 2.0],
                    }
                })
                .collect()
        })
        .collect()
}

/// Each detection of `track` placed by its neighbours: a weighted line through their places in
/// the stabilized view, the detection itself left out. Each pair (the detection in its block's
/// first frame, where its neighbours put it there) with its block; `inv0` is each block's first
/// frame's view, `in_block` each frame's map into it.
fn place_track(
    track: &[Seen],
    to_ref: &[Matrix3<f64>],
    block: &[usize],
    inv0: &[Option<Matrix3<f64>>],
    in_block: &[Option<Matrix3<f64>>],
) -> Vec<(usize, Pair)> {
    let n = to_ref.len();
    let placed: Vec<Option<[f64; 2]>> = track
        .iter()
        .map(|s| {
            (s.frame < n)
                .then(|| project(&to_ref[s.frame], s.centre))
                .flatten()
        })
        .collect();
    let mut out = Vec::new();
    for (k, s) in track.iter().enumerate() {
        if s.frame >= n || block[s.frame] == 0 {
            continue;
        }
        let Some(line) = line_through_neighbours(track, &placed, k) else {
            continue;
        };
        // Both ends in the block's first frame's pixels.
        let (Some(inv0), Some(into)) = (inv0[block[s.frame]], in_block[s.frame]) else {
            continue;
        };
        let (Some(from), Some(to)) = (project(&into, s.centre), project(&inv0, line)) else {
            continue;
        };
        out.push((block[s.frame], (from, to)));
    }
    out
}

/// Where the neighbours of detection `k` (within `WINDOW` frames, tricube weights) put it: a
/// weighted least-squares line in time through their stabilized places, evaluated at its frame.
fn line_through_neighbours(
    track: &[Seen],
    placed: &[Option<[f64; 2]>],
    k: usize,
) -> Option<[f64; 2]> {
    let f = track[k].frame as f64;
    let (mut before, mut after) = (0, 0);
    let (mut sw, mut st, mut stt) = (0.0, 0.0, 0.0);
    let (mut sp, mut stp) = ([0.0; 2], [0.0; 2]);
    let lo = k.saturating_sub(WINDOW as usize);
    let hi = (k + WINDOW as usize + 1).min(track.len());
    for j in lo..hi {
        if j == k {
            continue;
        }
        let dt = track[j].frame as f64 - f;
        if dt.abs() > WINDOW as f64 {
            continue;
        }
        let Some(p) = placed[j] else {
            continue;
        };
        let u = dt.abs() / (WINDOW as f64 + 1.0);
        let w = (1.0 - u * u * u).powi(3);
        if dt < 0.0 {
            before += 1;
        } else {
            after += 1;
        }
        sw += w;
        st += w * dt;
        stt += w * dt * dt;
        for c in 0..2 {
            sp[c] += w * p[c];
            stp[c] += w * dt * p[c];
        }
    }
    if before == 0 || after == 0 || before + after < MIN_NEIGHBOURS {
        return None;
    }
    // p(dt) = a + b dt; the value at dt = 0 is a.
    let det = sw * stt - st * st;
    if det.abs() < 1e-9 {
        return None;
    }
    let a = |c: usize| (stt * sp[c] - st * stp[c]) / det;
    Some([a(0), a(1)])
}

/// The similarity (a shift only with fewer than `MIN_FOR_SIMILARITY` pairs) that takes each
/// pair's first point to its second, robustly (Huber weights from the residuals' median).
fn fit_similarity(pairs: &[Pair]) -> Option<(Matrix3<f64>, f64)> {
    if pairs.len() < 2 {
        return None;
    }
    let mut w = vec![1.0; pairs.len()];
    let mut m = Matrix3::identity();
    let mut spread = 0.0;
    for _ in 0..REWEIGHTS {
        m = weighted_similarity(pairs, &w, pairs.len() >= MIN_FOR_SIMILARITY)?;
        let r: Vec<f64> = pairs
            .iter()
            .map(|(a, b)| {
                let p = project(&m, *a).unwrap_or(*a);
                ((p[0] - b[0]).powi(2) + (p[1] - b[1]).powi(2)).sqrt()
            })
            .collect();
        let mut sorted = r.clone();
        sorted.sort_by(f64::total_cmp);
        let sigma = (1.4826 * sorted[sorted.len() / 2]).max(0.1);
        spread = sigma;
        for (wi, ri) in w.iter_mut().zip(&r) {
            *wi = if *ri <= HUBER * sigma {
                1.0
            } else {
                HUBER * sigma / ri
            };
        }
    }
    m.iter().all(|v| v.is_finite()).then_some((m, spread))
}

/// Weighted least squares: `y = s R x + t` (or `y = x + t`), as a 3x3 matrix.
fn weighted_similarity(pairs: &[Pair], w: &[f64], rotate: bool) -> Option<Matrix3<f64>> {
    let sw: f64 = w.iter().sum();
    if sw <= 0.0 {
        return None;
    }
    let mut mx = [0.0; 2];
    let mut my = [0.0; 2];
    for ((a, b), wi) in pairs.iter().zip(w) {
        for c in 0..2 {
            mx[c] += wi * a[c] / sw;
            my[c] += wi * b[c] / sw;
        }
    }
    let (mut sxx, mut dot, mut cross) = (0.0, 0.0, 0.0);
    for ((a, b), wi) in pairs.iter().zip(w) {
        let x = [a[0] - mx[0], a[1] - mx[1]];
        let y = [b[0] - my[0], b[1] - my[1]];
        sxx += wi * (x[0] * x[0] + x[1] * x[1]);
        dot += wi * (x[0] * y[0] + x[1] * y[1]);
        cross += wi * (x[0] * y[1] - x[1] * y[0]);
    }
    // Points bunched together say nothing of rotation or scale.
    let (ca, sb) = if rotate && sxx > 100.0 * sw {
        (dot / sxx, cross / sxx)
    } else {
        (1.0, 0.0)
    };
    let tx = my[0] - (ca * mx[0] - sb * mx[1]);
    let ty = my[1] - (sb * mx[0] + ca * mx[1]);
    Some(Matrix3::new(ca, -sb, tx, sb, ca, ty, 0.0, 0.0, 1.0))
}

/// Gaussian width, frames, of the camera path's smoothing.
const PATH_SIGMA: f64 = 2.0;
/// How many times a frame's noise exceeds what the refit's residuals say of it (its
/// detections are judged against lines through neighbouring detections, whose frames carry
/// errors of their own). Dev nopix (seeds 21-22) offline HOTA with 1 / 3 / 5: 83.69 / 83.99 /
/// 84.00 (83.98 smoothing every frame fully); the walking 2,000 crowd 88.76 / 88.76 / 88.75
/// (88.10 fully, 88.60 neither step).
const NOISE_UNDERSTATED: f64 = 4.0;
/// A frame-to-frame change of the path beyond this many times its typical change (robustly,
/// per coordinate) is a jump (a jerky camera's kick), which smoothing does not cross.
const JUMP: f64 = 6.0;

/// Smooths, in place, the motions `to_prev[t]` of the frames with `boxes[t]` over time: each
/// frame's motion (as where it takes the corners of a `width` x `height` frame) averaged with
/// its neighbours' within `PATH_SIGMA` frames, never across a frame whose motion was not from
/// the boxes, nor across a jump. Returns how many frames changed.
///
/// On the frameless dev scene's homographies (seeds 21-22) this takes the mean error at 45
/// points of the frame against the truth from 1.03 to 0.65 px, every flight better (jerky
/// 0.97 -> 0.72 and 1.19 -> 0.95); smoothing across the kicks as well made jerky worse (1.6).
pub fn smooth_box_motion(
    to_prev: &mut [Homography],
    boxes: &[bool],
    noise: &[Option<f64>],
    width: f64,
    height: f64,
) -> usize {
    let corners: [Point; 4] = [(0.0, 0.0), (width, 0.0), (0.0, height), (width, height)];
    let n = to_prev.len().min(boxes.len());
    let path: Vec<Option<[f64; 8]>> = (0..n)
        .map(|t| {
            if t == 0 || !boxes[t] {
                return None;
            }
            let mut c = [0.0; 8];
            for (k, p) in corners.iter().enumerate() {
                let (x, y) = to_prev[t].apply(p.0, p.1)?;
                c[2 * k] = x;
                c[2 * k + 1] = y;
            }
            Some(c)
        })
        .collect();
    // The typical frame-to-frame change per coordinate: 1.4826 median / sqrt(2) of the
    // changes' sizes (the noise of one frame's motion, kicks aside).
    let mut changes: Vec<[f64; 8]> = Vec::new();
    for t in 1..n {
        if let (Some(a), Some(b)) = (&path[t - 1], &path[t]) {
            changes.push(std::array::from_fn(|c| (b[c] - a[c]).abs()));
        }
    }
    if changes.len() < 8 {
        return 0;
    }
    let typical: [f64; 8] = std::array::from_fn(|c| {
        typical_change(changes.iter().map(|d| d[c]).collect()).unwrap_or(0.0) + 1e-6
    });
    // Segments: runs of box frames, cut at jumps.
    let mut segment = vec![usize::MAX; n];
    let mut next = 0;
    for t in 0..n {
        let Some(b) = &path[t] else {
            continue;
        };
        let joined = t > 0
            && path[t - 1]
                .as_ref()
                .is_some_and(|a| (0..8).all(|c| (b[c] - a[c]).abs() <= JUMP * typical[c]));
        if !joined {
            next += 1;
        }
        segment[t] = next;
    }
    // How much of the frame-to-frame change is noise: the typical change of where the motion
    // takes the frame's centre against the frame's own noise (from the refit). Many boxes
    // a frame (a crowd) make each frame's motion precise, and what changes is the camera.
    let centre: Vec<Option<[f64; 2]>> = (0..n)
        .map(|t| {
            let _ = path[t]?;
            let (x, y) = to_prev[t].apply(width / 2.0, height / 2.0)?;
            Some([x, y])
        })
        .collect();
    let mut moves: Vec<f64> = Vec::new();
    for t in 1..n {
        if let (Some(a), Some(b)) = (&centre[t - 1], &centre[t]) {
            moves.push((b[0] - a[0]).abs());
            moves.push((b[1] - a[1]).abs());
        }
    }
    let typical_move = typical_change(moves).unwrap_or(0.0) + 1e-9;
    let weight = |t: usize| match noise.get(t).copied().flatten() {
        Some(nz) => (NOISE_UNDERSTATED * 2.0 * nz * nz / (typical_move * typical_move)).min(1.0),
        _ => 1.0,
    };
    let reach = (3.0 * PATH_SIGMA).ceil() as usize;
    let mut changed = 0;
    let smoothed: Vec<Option<[f64; 8]>> = (0..n)
        .map(|t| {
            path[t]?;
            let (mut sum, mut sw) = ([0.0; 8], 0.0);
            for j in t.saturating_sub(reach)..(t + reach + 1).min(n) {
                let Some(c) = &path[j] else {
                    continue;
                };
                if segment[j] != segment[t] {
                    continue;
                }
                let d = (j as f64 - t as f64) / PATH_SIGMA;
                let w = (-0.5 * d * d).exp();
                sw += w;
                (0..8).for_each(|k| sum[k] += w * c[k]);
            }
            let (c, w) = (path[t]?, weight(t));
            Some(std::array::from_fn(|k| w * sum[k] / sw + (1.0 - w) * c[k]))
        })
        .collect();
    for t in 0..n {
        let Some(c) = &smoothed[t] else {
            continue;
        };
        let dst: [Point; 4] = std::array::from_fn(|k| (c[2 * k], c[2 * k + 1]));
        let Some(h) = four_point(&corners, &dst) else {
            continue;
        };
        if h.0.iter().all(|v| v.is_finite()) && h.0.determinant().abs() > 1e-12 && h != to_prev[t] {
            to_prev[t] = h;
            changed += 1;
        }
    }
    changed
}

/// The typical change between consecutive values of a noisy series from the sizes of its
/// changes: 1.4826 times their median (a standard deviation, robust to a few kicks) over
/// sqrt(2) (each change holds two frames' noise). `None` without changes.
fn typical_change(mut sizes: Vec<f64>) -> Option<f64> {
    sizes.sort_by(f64::total_cmp);
    let median = *sizes.get(sizes.len() / 2)?;
    Some(1.4826 * median / std::f64::consts::SQRT_2)
}

/// What [`place_camera`] changed, frames counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CameraPathChanges {
    /// Whether the image's measured frames were refit and smoothed too (the image's record
    /// said its motion misses the boxes more than theirs does, or the boxes gave the motion of
    /// a tenth of the frames: [`image_often_failed`]).
    pub every_frame: bool,
    /// Frames whose motion [`refit_from_tracks`] corrected.
    pub refit: usize,
    /// Frames whose motion [`smooth_box_motion`] changed.
    pub smoothed: usize,
}

/// Both steps over a sequence tracked offline: `sources[t]` says where frame `t`'s motion came
/// from (the boxes and the stand-ins are refit, the boxes' smoothed; `None`, no camera, and the
/// image's measurements stay, unless `every_frame`: then every frame but the first is refit
/// and smoothed); `size` is the frame's (width, height).
///
/// `every_frame` is for a sequence whose image motion the record judged worse than the
/// boxes' (`track::motion_choice::ImageRecord`, at its end): at night the image's motion is
/// kept on most frames, 1.55 px off the truth where the boxes' is 0.81, and refitting those
/// frames too gave dev night offline 81.92 -> 82.82 HOTA (snow 83.04 -> 83.29, water 82.86 ->
/// 83.19); the record never says so on a textured dev or held-out scene, whose rows stay. The
/// caller also sets it where [`image_often_failed`] (snow, water and night: held out 83.80 ->
/// 84.01, 83.78 -> 83.87, 82.41 -> 82.88 HOTA offline).
pub fn place_camera(
    rows: &[TrackRow],
    detected: &[bool],
    to_prev: &mut [Homography],
    sources: &[Option<Source>],
    (width, height): (f64, f64),
    every_frame: bool,
) -> CameraPathChanges {
    let from_boxes = |fallback_too: bool| -> Vec<bool> {
        sources
            .iter()
            .map(|s| {
                s.is_some_and(|s| {
                    s.is_boxes()
                        || fallback_too && s.is_fallback()
                        || every_frame && s != Source::First
                })
            })
            .collect()
    };
    let mut noise = vec![None; to_prev.len()];
    let refit = refit_from_tracks(rows, detected, to_prev, &from_boxes(true), &mut noise);
    let smoothed = smooth_box_motion(to_prev, &from_boxes(false), &noise, width, height);
    CameraPathChanges {
        every_frame,
        refit,
        smoothed,
    }
}

#[cfg(test)]
mod tests;
