//! FHE over a sequence: key frames every `h` frames get a full estimate (HE); every other frame
//! gets H(t <- k1) derived from the key homography and the measured displacement of the key
//! frame's inlier points (guided matching), and the tracker's H(t-1 -> t) follows by composition.
//!
//! How the displacement is measured: k1's RANSAC inliers (ground points, detections masked) are
//! predicted in t by interpolating H(k2 <- k1) in time (offline) or by extrapolating the last
//! interval's per-frame motion (online); a 7x7 template of each around its k1 position is
//! searched within +-4 pixels of the prediction on pyramid level 1 (`shaders/guided.wgsl`), with a
//! sub-pixel parabola. From those positions either the paper's scale factors alpha1, alpha2 are
//! computed (`Interp::Alpha`), or H(t <- k1) is fitted directly (`Interp::Fit`). `Interp::Time`
//! and `Interp::Geodesic` use no measurement at all.
//!
//! Offline and online share this code: offline holds the frames of an interval until its closing
//! key frame is estimated; online derives each frame as it arrives and re-anchors at each key.
//! A failed key estimate is re-keyed at the next frame; if that fails too, a similarity fitted to
//! the matches (else the identity) stands in, and the frame is marked as a fallback.

use std::time::Instant;

use super::guided::{guided_cpu, GpuGuided, GuidedPoint};
use super::interp::{geodesic, paper_alphas, scale_rows};
use super::keyframe::{Estimate, HeConfig, KeyframeEstimator};
use crate::features::pyramid::{pyramid_cpu, Pyramid};
use crate::features::Features;
use crate::geometry::dlt::Point;
use crate::geometry::ransac::{ransac, RansacConfig};
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuError};
use crate::io::mot::BoxLTWH;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum Interp {
    /// alpha = (t - k1) / h on both axes: free, no measurement.
    Time,
    /// exp(s log H) of the determinant-normalized key homography: free.
    Geodesic,
    /// The paper's scale factors from the measured displacement of k1's inliers.
    Alpha,
    /// H(t <- k1) fitted to the measured positions of k1's inliers.
    Fit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Mode {
    /// Look ahead to the next key frame (files).
    #[default]
    Offline,
    /// No look-ahead: extrapolate from the last interval, re-anchor at each key frame.
    Online,
}

#[derive(Clone, Debug)]
pub struct FheConfig {
    pub h: usize,
    pub mode: Mode,
    pub interp: Interp,
    pub he: HeConfig,
    /// Key points tracked per derived frame.
    pub max_points: usize,
    /// Largest mean absolute difference per template pixel of an accepted guided match.
    pub max_mean_abs: f64,
    /// Pyramid level of the guided search.
    pub level: usize,
}

impl Default for FheConfig {
    fn default() -> Self {
        Self {
            h: 10,
            mode: Mode::Offline,
            interp: Interp::Fit,
            he: HeConfig::default(),
            max_points: 128,
            max_mean_abs: 14.0,
            level: 1,
        }
    }
}

/// Where a frame's homography came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Source {
    /// The first frame: the identity.
    First,
    /// A key frame with its own estimate.
    Key,
    /// A key frame estimated one frame late because the planned one failed.
    Rekey,
    /// Derived between key frames by the configured interpolation.
    Derived,
    /// Derived, but with too few guided matches for `Fit`/`Alpha`: time interpolation stood in.
    DerivedUnmeasured,
    /// Both key estimates failed: a similarity fitted to the matches stands in.
    FallbackSimilarity,
    /// Both key estimates failed and no similarity could be fitted: the identity.
    FallbackIdentity,
}

impl Source {
    pub fn is_fallback(&self) -> bool {
        matches!(
            self,
            Source::FallbackSimilarity | Source::FallbackIdentity | Source::DerivedUnmeasured
        )
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameDiag {
    /// 1-based frame number.
    pub frame: u32,
    pub source: Source,
    /// Guided matches used (derived frames) or RANSAC inliers (key frames).
    pub points: usize,
    /// Milliseconds spent on this frame's homography.
    pub ms: f64,
}

/// A frame whose homography is known: H(t-1 -> t) and what it came with.
pub struct Emitted {
    pub index: usize,
    pub to_prev: Homography,
    pub diag: FrameDiag,
    pub rgba: Vec<u32>,
    pub boxes: Vec<BoxLTWH>,
}

struct Key {
    index: usize,
    features: Features,
    /// CPU pyramid (CPU backend only; on the GPU it lives in `GpuGuided`).
    pyramid: Option<Pyramid>,
    /// Points of this key frame to track: inliers of its last estimate, else its keypoints.
    points: Vec<Point>,
    /// Per-frame motion of the last interval (online extrapolation).
    step: Homography,
}

struct Pending {
    index: usize,
    rgba: Vec<u32>,
    boxes: Vec<BoxLTWH>,
}

/// Frame-by-frame FHE. Push frames in order; frames come out (in order) once their homography
/// is known: at once online, at the next key frame offline.
pub struct FheEngine<'a> {
    pub cfg: FheConfig,
    compute: &'a Compute,
    he: KeyframeEstimator<'a>,
    guided: Option<GpuGuided>,
    width: usize,
    height: usize,
    key: Option<Key>,
    pending: Vec<Pending>,
    /// H(t <- k1) of the last emitted frame (online and for composing).
    last_from_key: Homography,
    /// H(t-2 <- k1), for the constant-velocity prediction online.
    prev_from_key: Homography,
    /// Offline: the planned key failed once; the next frame is tried.
    retry: bool,
    /// The last guided search landed within 2 px of its prediction.
    prediction_good: bool,
}

fn subset(points: &[Point], n: usize) -> Vec<Point> {
    if points.len() <= n {
        return points.to_vec();
    }
    let step = points.len() as f64 / n as f64;
    (0..n).map(|i| points[(i as f64 * step) as usize]).collect()
}

/// Least-squares similarity (scale, rotation, translation) with two rounds of outlier removal.
pub fn fit_similarity(src: &[Point], dst: &[Point]) -> Option<Homography> {
    let mut idx: Vec<usize> = (0..src.len()).collect();
    let mut h = None;
    for _ in 0..3 {
        if idx.len() < 3 {
            return h;
        }
        let n = idx.len() as f64;
        let (mut sx, mut sy, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
        for &i in &idx {
            sx += src[i].0 / n;
            sy += src[i].1 / n;
            dx += dst[i].0 / n;
            dy += dst[i].1 / n;
        }
        let (mut a, mut b, mut den) = (0.0, 0.0, 0.0);
        for &i in &idx {
            let (px, py) = (src[i].0 - sx, src[i].1 - sy);
            let (qx, qy) = (dst[i].0 - dx, dst[i].1 - dy);
            a += px * qx + py * qy;
            b += px * qy - py * qx;
            den += px * px + py * py;
        }
        if den <= 1e-9 {
            return h;
        }
        let (a, b) = (a / den, b / den);
        let m = Homography::from_row_major(&[
            a,
            -b,
            dx - a * sx + b * sy,
            b,
            a,
            dy - b * sx - a * sy,
            0.0,
            0.0,
            1.0,
        ]);
        let mut res: Vec<(f64, usize)> = idx
            .iter()
            .map(|&i| {
                let p = m.apply(src[i].0, src[i].1).unwrap_or((f64::MAX, f64::MAX));
                (
                    ((p.0 - dst[i].0).powi(2) + (p.1 - dst[i].1).powi(2)).sqrt(),
                    i,
                )
            })
            .collect();
        res.sort_by(|x, y| x.0.total_cmp(&y.0));
        let cut = (3.0 * res[res.len() / 2].0).max(2.0);
        idx = res.iter().filter(|r| r.0 <= cut).map(|r| r.1).collect();
        h = Some(m);
    }
    h
}

impl<'a> FheEngine<'a> {
    pub fn new(compute: &'a Compute, cfg: FheConfig, width: usize, height: usize) -> Self {
        let he = KeyframeEstimator::new(compute, cfg.he.clone());
        Self {
            cfg,
            compute,
            he,
            guided: None,
            width,
            height,
            key: None,
            pending: Vec::new(),
            last_from_key: Homography::identity(),
            prev_from_key: Homography::identity(),
            retry: false,
            prediction_good: false,
        }
    }

    fn level(&self) -> usize {
        let mut l = self.cfg.level;
        while l > 0 && (self.width >> l < 64 || self.height >> l < 64) {
            l -= 1;
        }
        l
    }

    /// Features of a frame; on the GPU this also leaves its pyramid in the pyramid buffer.
    fn features(&mut self, rgba: &[u32], boxes: &[BoxLTWH]) -> Result<Features, GpuError> {
        let f = self.he.features(rgba, self.width, self.height)?;
        if let (Compute::Gpu(ctx), None) = (self.compute, &self.guided) {
            let gf = self
                .he
                .gpu_features()
                .expect("GPU features after a GPU run");
            self.guided = Some(GpuGuided::new(
                ctx,
                &gf.pyramid.layout,
                &gf.pyramid.buffer.buffer,
                self.cfg.max_points,
            ));
        }
        Ok(crate::fhe::keyframe::mask_boxes(
            &f,
            boxes,
            self.cfg.he.box_dilation,
        ))
    }

    /// Makes frame `index` the key frame (its pyramid must be current on the GPU, or is built).
    fn set_key(
        &mut self,
        index: usize,
        rgba: &[u32],
        features: Features,
        points: Vec<Point>,
        step: Homography,
    ) -> Result<(), GpuError> {
        let pyramid = match self.compute {
            Compute::Cpu => Some(pyramid_cpu(rgba, self.width, self.height, self.level() + 3)),
            Compute::Gpu(ctx) => {
                let gf = self.he.gpu_features().expect("GPU features");
                let g = self
                    .guided
                    .as_ref()
                    .expect("guided built with the features");
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                gf.pyramid.encode(ctx, &mut enc, rgba);
                g.store_key(&mut enc, &gf.pyramid.buffer.buffer);
                ctx.queue.submit([enc.finish()]);
                None
            }
        };
        let points = if points.len() >= 12 {
            points
        } else {
            features
                .keypoints
                .iter()
                .map(|k| (k.x as f64, k.y as f64))
                .collect()
        };
        self.key = Some(Key {
            index,
            features,
            pyramid,
            points: subset(&points, self.cfg.max_points),
            step,
        });
        self.last_from_key = Homography::identity();
        self.prev_from_key = Homography::identity();
        self.prediction_good = false;
        Ok(())
    }

    /// Levels above the tracking level for the coarse-to-fine search, coarsest first.
    fn coarse_levels(&self) -> Vec<usize> {
        let l = self.level();
        let have = match self.he.gpu_features() {
            Some(gf) => gf.pyramid.layout.levels.len(),
            None => l + 3,
        };
        (l + 1..(l + 3).min(have))
            .rev()
            .filter(|&c| self.width >> c >= 40 && self.height >> c >= 40)
            .collect()
    }

    /// Runs the guided search on one level for points given in that level's pixels.
    fn search(
        &mut self,
        rgba: &[u32],
        pts: &[GuidedPoint],
        level: usize,
        radius: i32,
        cur: &mut Option<Pyramid>,
    ) -> Result<Vec<super::guided::GuidedRaw>, GpuError> {
        let key = self.key.as_ref().expect("a key frame");
        match self.compute {
            Compute::Cpu => {
                let levels = self.level() + 3;
                let cur =
                    cur.get_or_insert_with(|| pyramid_cpu(rgba, self.width, self.height, levels));
                let kp = key.pyramid.as_ref().expect("CPU key pyramid");
                Ok(guided_cpu(
                    &kp.levels[level],
                    &cur.levels[level],
                    pts,
                    radius,
                ))
            }
            Compute::Gpu(ctx) => {
                let gf = self.he.gpu_features().expect("GPU features");
                let g = self.guided.as_ref().expect("guided");
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                if cur.is_none() {
                    gf.pyramid.encode(ctx, &mut enc, rgba);
                    // Marks the pyramid of this frame as uploaded (no CPU copy on the GPU path).
                    *cur = Some(Pyramid { levels: Vec::new() });
                }
                g.encode(ctx, &mut enc, pts, level, radius);
                ctx.queue.submit([enc.finish()]);
                g.read(ctx, pts.len())
            }
        }
    }

    /// Where the key points went in frame `rgba`, predicted by `pred` (H(t <- k1)):
    /// (key positions, measured positions), full-resolution pixels. Coarse to fine: a search on
    /// the level above widens the reach to +-4 of its pixels, then the tracking level refines.
    fn measure(
        &mut self,
        rgba: &[u32],
        pred: &Homography,
        full: bool,
    ) -> Result<(Vec<Point>, Vec<Point>), GpuError> {
        let key_points = self.key.as_ref().expect("a key frame").points.clone();
        let l = self.level();
        let scale = |lv: usize| (1usize << lv) as f64;
        let to_level = |v: f64, lv: usize| ((v + 0.5) / scale(lv) - 0.5).round() as i32;
        let from_level = |v: f64, lv: usize| (v + 0.5) * scale(lv) - 0.5;
        let mut key = Vec::new();
        let mut predicted = Vec::new();
        for &(x, y) in &key_points {
            if let Some((px, py)) = pred.apply(x, y) {
                if px.is_finite() && py.is_finite() && px.abs() < 1e6 && py.abs() < 1e6 {
                    key.push((x, y));
                    predicted.push((px, py));
                }
            }
        }
        let mut cur = None;
        // When the last prediction was good, the fine level alone (radius 4) reaches far enough.
        let coarse = if full || !self.prediction_good {
            self.coarse_levels()
        } else {
            Vec::new()
        };
        // Key and predicted positions in pixels of level `lv`.
        let on_level = |predicted: &[Point], lv: usize| -> Vec<GuidedPoint> {
            key.iter()
                .zip(predicted)
                .map(|(k, p)| GuidedPoint {
                    key: (to_level(k.0, lv), to_level(k.1, lv)),
                    predicted: (to_level(p.0, lv), to_level(p.1, lv)),
                })
                .collect()
        };
        for &c in &coarse {
            let pts = on_level(&predicted, c);
            // The coarsest level searches wide; the levels below only refine by a pixel or two.
            let radius = if c == coarse.first().copied().unwrap_or(c) {
                4
            } else {
                2
            };
            let raw = self.search(rgba, &pts, c, radius, &mut cur)?;
            // Where the coarse search is sure, move the prediction; else keep it.
            for ((p, g), r) in predicted.iter_mut().zip(&pts).zip(&raw) {
                if let Some((dx, dy)) = r.displacement(self.cfg.max_mean_abs) {
                    *p = (
                        from_level(g.predicted.0 as f64 + dx, c),
                        from_level(g.predicted.1 as f64 + dy, c),
                    );
                }
            }
        }
        let pts = on_level(&predicted, l);
        let raw = self.search(
            rgba,
            &pts,
            l,
            if coarse.is_empty() { 4 } else { 2 },
            &mut cur,
        )?;
        let mut src = Vec::new();
        let mut dst = Vec::new();
        for (p, r) in pts.iter().zip(&raw) {
            if let Some((dx, dy)) = r.displacement(self.cfg.max_mean_abs) {
                src.push((from_level(p.key.0 as f64, l), from_level(p.key.1 as f64, l)));
                dst.push((
                    from_level(p.predicted.0 as f64 + dx, l),
                    from_level(p.predicted.1 as f64 + dy, l),
                ));
            }
        }
        Ok((src, dst))
    }

    /// H(t <- k1) for a frame between key frames, from the key motion `hk` (H(k2 <- k1), or the
    /// extrapolated one online) at time fraction `s`, predicted by `pred`.
    fn derive(
        &mut self,
        rgba: &[u32],
        hk: &Homography,
        s: f64,
        pred: &Homography,
        fallback: &Homography,
    ) -> Result<(Homography, Source, usize), GpuError> {
        match self.cfg.interp {
            Interp::Time => Ok((scale_rows(hk, s, s), Source::Derived, 0)),
            Interp::Geodesic => Ok((
                geodesic(hk, s).unwrap_or_else(|| scale_rows(hk, s, s)),
                Source::Derived,
                0,
            )),
            Interp::Alpha | Interp::Fit => {
                let was_full = !self.prediction_good;
                let first = self.measure_and_fit(rgba, hk, pred, false)?;
                if first.1 == Source::Derived {
                    return Ok(first);
                }
                // A quick (fine-level only) search that failed is repeated in full.
                if !was_full {
                    let again = self.measure_and_fit(rgba, hk, pred, true)?;
                    if again.1 == Source::Derived {
                        return Ok(again);
                    }
                }
                // A second try from the fallback's prediction (offline: the time-interpolated
                // key homography, which cannot drift), then the fallback itself.
                if fallback != pred {
                    let second = self.measure_and_fit(rgba, hk, fallback, true)?;
                    if second.1 == Source::Derived {
                        return Ok(second);
                    }
                }
                Ok((*fallback, Source::DerivedUnmeasured, first.2))
            }
        }
    }

    /// Guided matching from `pred`, then the configured use of the measurement.
    fn measure_and_fit(
        &mut self,
        rgba: &[u32],
        hk: &Homography,
        pred: &Homography,
        full: bool,
    ) -> Result<(Homography, Source, usize), GpuError> {
        let (src, dst) = self.measure(rgba, pred, full)?;
        // How far the points were from the prediction: under 2 px, the next frame can skip
        // the coarse levels.
        let moved: f64 = src
            .iter()
            .zip(&dst)
            .map(|(k, m)| {
                pred.apply(k.0, k.1)
                    .map(|p| ((p.0 - m.0).powi(2) + (p.1 - m.1).powi(2)).sqrt())
                    .unwrap_or(1e9)
            })
            .sum::<f64>()
            / src.len().max(1) as f64;
        self.prediction_good = src.len() >= 12 && moved < 2.0;
        if src.len() < 12 {
            return Ok((*pred, Source::DerivedUnmeasured, src.len()));
        }
        if self.cfg.interp == Interp::Alpha {
            let target: Vec<Point> = src
                .iter()
                .map(|p| hk.apply(p.0, p.1).unwrap_or(*p))
                .collect();
            return Ok(match paper_alphas(&src, &dst, &target) {
                Some((a1, a2)) => (scale_rows(hk, a1, a2), Source::Derived, src.len()),
                None => (*pred, Source::DerivedUnmeasured, src.len()),
            });
        }
        let rc = RansacConfig {
            threshold: 1.5,
            max_iterations: 200,
            min_iterations: 20,
            // Guided matches are nearly all inliers: one polished hypothesis is enough.
            local_optimizations: 2,
            ..RansacConfig::default()
        };
        match ransac(&src, &dst, &rc) {
            Some(r)
                if r.count >= 12
                    && self
                        .cfg
                        .he
                        .gates
                        .check(
                            &r.h,
                            self.width as f64,
                            self.height as f64,
                            r.count,
                            src.len(),
                        )
                        .is_ok() =>
            {
                Ok((r.h, Source::Derived, r.count))
            }
            _ => Ok((*pred, Source::DerivedUnmeasured, src.len())),
        }
    }

    fn estimate_key(&mut self, features: &Features) -> Result<Estimate, GpuError> {
        let key = self.key.as_ref().expect("a key frame");
        let kf = key.features.clone();
        // Features are already masked by their boxes.
        self.he
            .estimate(&kf, features, &[], &[], self.width, self.height)
    }

    fn emit(
        &mut self,
        index: usize,
        from_key: Homography,
        source: Source,
        points: usize,
        ms: f64,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
    ) -> Emitted {
        let to_prev = match self.last_from_key.inverse() {
            Some(inv) => from_key.after(&inv),
            None => from_key,
        };
        self.prev_from_key = self.last_from_key;
        self.last_from_key = from_key;
        Emitted {
            index,
            to_prev,
            diag: FrameDiag {
                frame: index as u32 + 1,
                source,
                points,
                ms,
            },
            rgba,
            boxes,
        }
    }

    /// Pushes frame `index` (0-based, in order) with its detection boxes (masked out of the
    /// features). Returns the frames whose homography became known.
    pub fn push(
        &mut self,
        index: usize,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
    ) -> Result<Vec<Emitted>, GpuError> {
        let t0 = Instant::now();
        if self.key.is_none() {
            let f = self.features(&rgba, &boxes)?;
            self.set_key(index, &rgba, f, Vec::new(), Homography::identity())?;
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            return Ok(vec![self.emit(
                index,
                Homography::identity(),
                Source::First,
                0,
                ms,
                rgba,
                boxes,
            )]);
        }
        match self.cfg.mode {
            Mode::Offline => self.push_offline(index, rgba, boxes, t0),
            Mode::Online => self.push_online(index, rgba, boxes, t0),
        }
    }

    /// Ends the sequence: offline, the held frames are closed by a last key frame.
    pub fn finish(&mut self) -> Result<Vec<Emitted>, GpuError> {
        if self.pending.is_empty() {
            return Ok(Vec::new());
        }
        let t0 = Instant::now();
        self.close_interval(t0, true)
    }

    fn push_offline(
        &mut self,
        index: usize,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
        t0: Instant,
    ) -> Result<Vec<Emitted>, GpuError> {
        self.pending.push(Pending { index, rgba, boxes });
        let k1 = self.key.as_ref().expect("key").index;
        if index - k1 < self.cfg.h {
            return Ok(Vec::new());
        }
        let last_chance = self.retry;
        self.close_interval(t0, last_chance)
    }

    /// Estimates the newest pending frame against the key; on success (or when `force`, with a
    /// fallback) derives and emits every pending frame.
    fn close_interval(&mut self, t0: Instant, force: bool) -> Result<Vec<Emitted>, GpuError> {
        let last = self.pending.pop().expect("a pending frame");
        let f = self.features(&last.rgba, &last.boxes)?;
        let e = self.estimate_key(&f)?;
        let (hk, source, key_points) = if e.ok() {
            let src: Vec<Point> = e
                .correspondences
                .iter()
                .zip(&e.inlier_mask)
                .filter(|(_, &m)| m)
                .map(|(c, _)| c.0)
                .collect();
            (
                e.h,
                if self.retry {
                    Source::Rekey
                } else {
                    Source::Key
                },
                src,
            )
        } else if !force {
            // Re-key at the next frame.
            self.pending.push(last);
            self.retry = true;
            return Ok(Vec::new());
        } else {
            let src: Vec<Point> = e.correspondences.iter().map(|c| c.0).collect();
            let dst: Vec<Point> = e.correspondences.iter().map(|c| c.1).collect();
            match fit_similarity(&src, &dst) {
                Some(s) if s.is_finite() => (s, Source::FallbackSimilarity, Vec::new()),
                _ => (Homography::identity(), Source::FallbackIdentity, Vec::new()),
            }
        };
        self.retry = false;
        let key_ms = t0.elapsed().as_secs_f64() * 1e3;
        let k1 = self.key.as_ref().expect("key").index;
        // Key points for this interval: the estimate's inliers in k1.
        if key_points.len() >= 12 {
            let n = self.cfg.max_points;
            self.key.as_mut().expect("key").points = subset(&key_points, n);
        }
        let span = (last.index - k1) as f64;
        let mut out = Vec::new();
        let pending = std::mem::take(&mut self.pending);
        // Predictions: the last two derived frames' motion continued (constant velocity), which
        // follows shake that a straight line to k2 misses; the first frame starts from time
        // interpolation.
        let mut prev: Option<(Homography, Homography)> = None;
        for p in pending {
            let t1 = Instant::now();
            let s = (p.index - k1) as f64 / span;
            let pred = match prev {
                Some((a, b)) => match a.inverse() {
                    Some(ai) => b.after(&ai).after(&b),
                    None => scale_rows(&hk, s, s),
                },
                None => scale_rows(&hk, s, s),
            };
            let (h, src, n) = if source.is_fallback() {
                (pred, source, 0)
            } else {
                self.derive(&p.rgba, &hk, s, &pred, &scale_rows(&hk, s, s))?
            };
            let ms = t1.elapsed().as_secs_f64() * 1e3;
            let before = prev.map(|x| x.1).unwrap_or_else(Homography::identity);
            prev = Some((before, h));
            out.push(self.emit(p.index, h, src, n, ms, p.rgba, p.boxes));
        }
        let step = geodesic(&hk, 1.0 / span).unwrap_or_else(Homography::identity);
        let inliers_in_new_key: Vec<Point> = e
            .correspondences
            .iter()
            .zip(&e.inlier_mask)
            .filter(|(_, &m)| m)
            .map(|(c, _)| c.1)
            .collect();
        let emitted = self.emit(
            last.index, hk, source, e.inliers, key_ms, last.rgba, last.boxes,
        );
        let rgba = emitted.rgba.clone();
        self.set_key(last.index, &rgba, f, inliers_in_new_key, step)?;
        out.push(emitted);
        Ok(out)
    }

    fn push_online(
        &mut self,
        index: usize,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
        t0: Instant,
    ) -> Result<Vec<Emitted>, GpuError> {
        let (k1, step) = {
            let k = self.key.as_ref().expect("key");
            (k.index, k.step)
        };
        let n = index - k1;
        // Predict by continuing the last measured per-frame motion (the key interval's mean
        // motion for the first frame after a key).
        let pred = if n <= 1 {
            step
        } else {
            match self.prev_from_key.inverse() {
                Some(inv) => self.last_from_key.after(&inv).after(&self.last_from_key),
                None => geodesic(&step, n as f64).unwrap_or(step),
            }
        };
        let hk = geodesic(&step, self.cfg.h as f64).unwrap_or(step);
        if n >= self.cfg.h {
            let f = self.features(&rgba, &boxes)?;
            let e = self.estimate_key(&f)?;
            if e.ok() || self.retry {
                let (h, source) = if e.ok() {
                    (
                        e.h,
                        if self.retry {
                            Source::Rekey
                        } else {
                            Source::Key
                        },
                    )
                } else {
                    let src: Vec<Point> = e.correspondences.iter().map(|c| c.0).collect();
                    let dst: Vec<Point> = e.correspondences.iter().map(|c| c.1).collect();
                    match fit_similarity(&src, &dst) {
                        Some(s) if s.is_finite() => (s, Source::FallbackSimilarity),
                        _ => (Homography::identity(), Source::FallbackIdentity),
                    }
                };
                self.retry = false;
                let ms = t0.elapsed().as_secs_f64() * 1e3;
                let new_step = if source.is_fallback() {
                    step
                } else {
                    geodesic(&h, 1.0 / n as f64).unwrap_or(step)
                };
                let inl: Vec<Point> = e
                    .correspondences
                    .iter()
                    .zip(&e.inlier_mask)
                    .filter(|(_, &m)| m)
                    .map(|(c, _)| c.1)
                    .collect();
                let emitted = self.emit(index, h, source, e.inliers, ms, rgba, boxes);
                let rgba_copy = emitted.rgba.clone();
                self.set_key(index, &rgba_copy, f, inl, new_step)?;
                return Ok(vec![emitted]);
            }
            self.retry = true;
            // Fall through: derive this frame, try again at the next.
            let s = n as f64 / self.cfg.h as f64;
            let (h, src, np) = self.derive(&rgba, &hk, s, &pred, &pred)?;
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            return Ok(vec![self.emit(index, h, src, np, ms, rgba, boxes)]);
        }
        let s = n as f64 / self.cfg.h as f64;
        let (h, src, np) = self.derive(&rgba, &hk, s, &pred, &pred)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        Ok(vec![self.emit(index, h, src, np, ms, rgba, boxes)])
    }
}

/// Per-frame homographies of a whole sequence.
pub struct SequenceFhe {
    /// H(t-1 -> t) for every frame (the identity for the first).
    pub to_prev: Vec<Homography>,
    pub diags: Vec<FrameDiag>,
}

impl SequenceFhe {
    pub fn fallbacks(&self) -> usize {
        self.diags.iter().filter(|d| d.source.is_fallback()).count()
    }

    /// Lines of `homography.txt`: `frame,h00,...,h22`.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for (i, h) in self.to_prev.iter().enumerate() {
            s.push_str(&(i + 1).to_string());
            for v in h.normalized().to_row_major() {
                s.push_str(&format!(",{v:.12e}"));
            }
            s.push('\n');
        }
        s
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FheError {
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// Runs FHE over a sequence folder: frames decoded on a prefetch thread, detections (when the
/// sequence has them) masked out of the features.
pub fn run_sequence(
    compute: &Compute,
    seq: &crate::io::Sequence,
    cfg: &FheConfig,
    progress: bool,
) -> Result<SequenceFhe, FheError> {
    let n = seq.len();
    let mut boxes: Vec<Vec<BoxLTWH>> = vec![Vec::new(); n];
    if let Some(p) = &seq.det_path {
        for d in crate::io::read_detections(p, Some(n as u32))?.rows {
            boxes[d.frame as usize - 1].push(d.bbox);
        }
    }
    let (w, h) = (seq.width as usize, seq.height as usize);
    let mut engine = FheEngine::new(compute, cfg.clone(), w, h);
    let bar = if progress {
        indicatif::ProgressBar::new(n as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_message(format!("fhe {}", seq.name));
    let mut to_prev = vec![Homography::identity(); n];
    let mut diags = Vec::with_capacity(n);
    let frames =
        crate::io::FramePrefetcher::new(seq.frames.clone(), Some((seq.width, seq.height)), 4);
    for (i, frame) in frames.enumerate() {
        let frame = frame?;
        let rgba = crate::features::pyramid::pack_rgba(&frame.rgba);
        for e in engine.push(i, rgba, std::mem::take(&mut boxes[i]))? {
            to_prev[e.index] = e.to_prev;
            diags.push(e.diag);
            bar.inc(1);
        }
    }
    for e in engine.finish()? {
        to_prev[e.index] = e.to_prev;
        diags.push(e.diag);
        bar.inc(1);
    }
    bar.finish_and_clear();
    diags.sort_by_key(|d| d.frame);
    Ok(SequenceFhe { to_prev, diags })
}
