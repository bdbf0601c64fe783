//! Measuring a frame between key frames: the key frame's inlier points are searched for in the
//! new frame (guided matching, coarse to fine over the pyramid, `shaders/guided.wgsl` or its CPU
//! twin), and H(t <- k1) is derived from where they were found.
//!
//! The `Measurer` owns everything that does not change along a sequence (the key-frame
//! estimator, the GPU search, the frame size); the key frame it measures against is passed in.

use super::config::{FheConfig, Interp};
use super::frame::Source;
use super::ground::{choose_plane, FootprintSupport};
use super::guided::{GuidedPoint, GuidedRaw, GuidedSearch};
use super::interp::{geodesic, paper_alphas, scale_rows};
use super::keyframe::{mask_boxes, Estimate, KeyframeEstimator};
use crate::features::pyramid::Pyramid;
use crate::features::Features;
use crate::geometry::dlt::Point;
use crate::geometry::ransac::{ransac, RansacConfig};
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuError};

/// Fewest guided matches (or key points) that a fit is made from.
pub(super) const MIN_POINTS: usize = 12;
/// Mean miss of the prediction (px) under which the next frame skips the coarse levels.
const QUICK_SEARCH_PX: f64 = 2.0;
/// The quick search on the finest level counts only when it finds at least this share of
/// the points.
const QUICK_FOUND_SHARE: f64 = 0.8;
/// Search radius (level pixels) of the widest search, and of the refining levels below it.
const WIDE_RADIUS: i32 = 4;
const REFINE_RADIUS: i32 = 2;

/// The anchor of an interval: a key frame and what FHE keeps of it.
pub(super) struct Key {
    /// 0-based frame index.
    pub index: usize,
    /// Its features (detections masked), matched against the next key frame.
    pub features: Features,
    /// CPU pyramid (CPU backend only; on the GPU it lives in `GpuGuided`).
    pub pyramid: Option<Pyramid>,
    /// Points of this key frame to track: inliers of its last estimate, else its keypoints.
    pub points: Vec<Point>,
    /// Per-frame motion of the last interval (online extrapolation).
    pub step: Homography,
}

/// A frame's features (detections masked) and, on the CPU twins, the pyramid they were found
/// on: a frame that becomes a key frame keeps it for the guided search instead of building it
/// again.
pub(super) struct FrameFeatures {
    /// Features, detections masked.
    pub features: Features,
    /// The frame's CPU pyramid (CPU backend only).
    pub pyramid: Option<Pyramid>,
}

/// A homography derived for one frame: H(t <- k1), where it came from, and how many points.
pub(super) type Derived = (Homography, Source, usize);

/// Every `n`-th point, so the tracked points stay spread like the inliers.
pub(super) fn subset(points: &[Point], n: usize) -> Vec<Point> {
    if points.len() <= n {
        return points.to_vec();
    }
    let step = points.len() as f64 / n as f64;
    (0..n).map(|i| points[(i as f64 * step) as usize]).collect()
}

/// Key-frame estimation and guided search for one frame size.
pub(super) struct Measurer<'a> {
    pub cfg: FheConfig,
    he: KeyframeEstimator<'a>,
    search: GuidedSearch,
    width: usize,
    height: usize,
    /// The last guided search landed within `QUICK_SEARCH_PX` of its prediction.
    prediction_good: bool,
}

impl<'a> Measurer<'a> {
    pub fn new(compute: &'a Compute, cfg: FheConfig, width: usize, height: usize) -> Self {
        // Frames too large for this GPU's buffers go through the CPU twins (same results).
        let compute = compute.for_frame(width, height);
        let he = KeyframeEstimator::new(compute, cfg.he.clone());
        Self {
            cfg,
            he,
            search: GuidedSearch::new(compute),
            width,
            height,
            prediction_good: false,
        }
    }

    /// Whether the last guided search landed near its prediction (online state).
    pub fn prediction_good(&self) -> bool {
        self.prediction_good
    }

    /// Puts back [`Self::prediction_good`] (online rollback).
    pub fn set_prediction_good(&mut self, good: bool) {
        self.prediction_good = good;
    }

    /// The tracking level: the configured one, or a finer one on small frames.
    fn level(&self) -> usize {
        let mut l = self.cfg.level;
        while l > 0 && (self.width >> l < 64 || self.height >> l < 64) {
            l -= 1;
        }
        l
    }

    /// Features of a frame, detections masked; on the GPU this also leaves its pyramid in the
    /// pyramid buffer (and builds the guided search on first use).
    pub fn features(&mut self, rgba: &[u32], boxes: &[BoxLTWH]) -> Result<FrameFeatures, GpuError> {
        let (f, pyramid) =
            self.he
                .features_with_pyramid(rgba, self.width, self.height, self.key_levels())?;
        self.search
            .attach(self.he.gpu_features(), self.cfg.max_points);
        Ok(FrameFeatures {
            features: mask_boxes(&f, boxes, self.cfg.he.box_dilation),
            pyramid,
        })
    }

    /// Pyramid levels a key frame keeps for the search: the tracking level and three above.
    fn key_levels(&self) -> usize {
        self.level() + 3
    }

    /// Makes frame `index` a key frame (on the GPU its pyramid is built and stored for the
    /// search). `points` are the points to track: the estimate's inliers, or (when fewer than
    /// `MIN_POINTS`) the frame's keypoints.
    pub fn make_key(
        &mut self,
        index: usize,
        rgba: &[u32],
        frame: FrameFeatures,
        points: Vec<Point>,
        step: Homography,
    ) -> Result<Key, GpuError> {
        let FrameFeatures { features, pyramid } = frame;
        let pyramid = self.search.store_key(
            self.he.gpu_features(),
            rgba,
            (self.width, self.height),
            self.key_levels(),
            pyramid,
        )?;
        let points = if points.len() >= MIN_POINTS {
            points
        } else {
            features
                .keypoints
                .iter()
                .map(|k| (k.x as f64, k.y as f64))
                .collect()
        };
        self.prediction_good = false;
        Ok(Key {
            index,
            features,
            pyramid,
            points: subset(&points, self.cfg.max_points),
            step,
        })
    }

    /// A similarity standing in for the failed estimate `e`, when its matches support one.
    pub fn similarity_fallback(&self, e: &Estimate) -> Option<Homography> {
        let he = &self.cfg.he;
        let rc = RansacConfig::for_size(self.width, self.height, he.threshold_px_720p);
        e.similarity(&he.gates, rc.threshold, self.width, self.height)
    }

    /// The key-frame estimate of a new frame's (masked) features against the key's, with how
    /// well it explains the background around `boxes` (the new frame's detections). With
    /// `ground_plane`, an estimate that most footprint matches contradict is re-made from them
    /// (see [`super::ground`]).
    pub fn estimate_key(
        &mut self,
        key: &Key,
        features: &Features,
        boxes: &[BoxLTWH],
    ) -> Result<(Estimate, Option<FootprintSupport>), GpuError> {
        let e = self
            .he
            .estimate(&key.features, features, &[], &[], self.width, self.height)?;
        if !e.ok() || boxes.is_empty() {
            return Ok((e, None));
        }
        let he = &self.cfg.he;
        let rc = RansacConfig::for_size(self.width, self.height, he.threshold_px_720p);
        let switch = self.cfg.ground_plane.then_some(self.cfg.ground_switch);
        let (e, s) = choose_plane(e, boxes, &rc, &he.gates, (self.width, self.height), switch);
        Ok((e, Some(s)))
    }

    /// Levels above the tracking level for the coarse-to-fine search, coarsest first.
    fn coarse_levels(&self) -> Vec<usize> {
        let l = self.level();
        let have = self.search.levels(self.he.gpu_features(), l + 3);
        (l + 1..(l + 3).min(have))
            .rev()
            .filter(|&c| self.width >> c >= 40 && self.height >> c >= 40)
            .collect()
    }

    /// Runs the guided search on one level for points given in that level's pixels. `cur` is
    /// the current frame's pyramid, built on first use.
    fn search(
        &self,
        key: &Key,
        rgba: &[u32],
        pts: &[GuidedPoint],
        level: usize,
        radius: i32,
        cur: &mut Option<Pyramid>,
    ) -> Result<Vec<GuidedRaw>, GpuError> {
        self.search.search(
            self.he.gpu_features(),
            key.pyramid.as_ref(),
            rgba,
            (self.width, self.height, self.key_levels()),
            pts,
            level,
            radius,
            cur,
        )
    }

    /// Where the key points went in frame `rgba`, predicted by `pred` (H(t <- k1)):
    /// (key positions, measured positions), full-resolution pixels. Coarse to fine: a search on
    /// the level above widens the reach to +-4 of its pixels, then the tracking level refines.
    fn measure(
        &mut self,
        key_frame: &Key,
        rgba: &[u32],
        pred: &Homography,
        full: bool,
    ) -> Result<(Vec<Point>, Vec<Point>), GpuError> {
        let l = self.level();
        let scale = |lv: usize| (1usize << lv) as f64;
        let to_level = |v: f64, lv: usize| ((v + 0.5) / scale(lv) - 0.5).round() as i32;
        let from_level = |v: f64, lv: usize| (v + 0.5) * scale(lv) - 0.5;
        let mut key = Vec::new();
        let mut predicted = Vec::new();
        for &(x, y) in &key_frame.points {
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
                WIDE_RADIUS
            } else {
                REFINE_RADIUS
            };
            let raw = self.search(key_frame, rgba, &pts, c, radius, &mut cur)?;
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
        // A good prediction needs no reach: the quick search runs on the finest level.
        let finest = coarse.is_empty() && self.cfg.quick_search_level0;
        let l = if finest { 0 } else { l };
        let pts = on_level(&predicted, l);
        let radius = if coarse.is_empty() {
            WIDE_RADIUS
        } else {
            REFINE_RADIUS
        };
        let raw = self.search(key_frame, rgba, &pts, l, radius, &mut cur)?;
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
        // On the finest level the window reaches only a few pixels: a camera that changed its
        // motion leaves many points at the window's edge, and the few found may be wrong. Then
        // the search counts as failed, and the caller repeats it in full.
        if finest && (src.len() as f64) < QUICK_FOUND_SHARE * pts.len() as f64 {
            return Ok((Vec::new(), Vec::new()));
        }
        Ok((src, dst))
    }

    /// H(t <- k1) for a frame between key frames, from the key motion `hk` (H(k2 <- k1), or the
    /// extrapolated one online) at time fraction `s`, predicted by `pred`; `fallback` stands in
    /// when no measurement succeeds.
    pub fn derive(
        &mut self,
        key: &Key,
        rgba: &[u32],
        hk: &Homography,
        s: f64,
        pred: &Homography,
        fallback: &Homography,
    ) -> Result<Derived, GpuError> {
        match self.cfg.interp {
            Interp::Time => Ok((scale_rows(hk, s, s), Source::Derived, 0)),
            Interp::Geodesic => Ok((
                geodesic(hk, s).unwrap_or_else(|| scale_rows(hk, s, s)),
                Source::Derived,
                0,
            )),
            Interp::Alpha | Interp::Fit => {
                let was_full = !self.prediction_good;
                let first = self.measure_and_fit(key, rgba, hk, pred, false)?;
                if first.1 == Source::Derived {
                    return Ok(first);
                }
                // A quick (fine-level only) search that failed is repeated in full.
                if !was_full {
                    let again = self.measure_and_fit(key, rgba, hk, pred, true)?;
                    if again.1 == Source::Derived {
                        return Ok(again);
                    }
                }
                // A second try from the fallback's prediction (offline: the time-interpolated
                // key homography, which cannot drift), then the fallback itself.
                if fallback != pred {
                    let second = self.measure_and_fit(key, rgba, hk, fallback, true)?;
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
        key: &Key,
        rgba: &[u32],
        hk: &Homography,
        pred: &Homography,
        full: bool,
    ) -> Result<Derived, GpuError> {
        let (src, dst) = self.measure(key, rgba, pred, full)?;
        // How far the points were from the prediction: close, and the next frame can skip the
        // coarse levels.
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
        self.prediction_good = src.len() >= MIN_POINTS && moved < QUICK_SEARCH_PX;
        if src.len() < MIN_POINTS {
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
        let (w, h) = (self.width as f64, self.height as f64);
        match ransac(&src, &dst, &rc) {
            Some(r)
                if r.count >= MIN_POINTS
                    && self
                        .cfg
                        .he
                        .gates
                        .check(&r.h, w, h, r.count, src.len())
                        .is_ok() =>
            {
                Ok((r.h, Source::Derived, r.count))
            }
            _ => Ok((*pred, Source::DerivedUnmeasured, src.len())),
        }
    }
}
