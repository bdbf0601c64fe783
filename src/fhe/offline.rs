//! Offline FHE (files): the frames of an interval are held until its closing key frame k2 is
//! estimated, then each frame t between gets H(t <- k1) measured from k1's inliers, predicted by
//! the previous frames' motion (time interpolation of H(k2 <- k1) for the first).

use std::time::Instant;

use super::engine::{fallback_for, key_source, ms_since, FheEngine, KeyState, Pending};
use super::frame::Emitted;
use super::interp::{geodesic, scale_rows};
use super::measure::{subset, MIN_POINTS};
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::gpu::{GpuError, GpuError::Internal};

impl FheEngine<'_> {
    pub(super) fn push_offline(
        &mut self,
        index: usize,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
        t0: Instant,
    ) -> Result<Vec<Emitted>, GpuError> {
        let KeyState::Anchored { key, retry } = &self.state else {
            return Err(Internal("FHE key frame"));
        };
        let (k1, last_chance) = (key.index, *retry);
        self.pending.push(Pending { index, rgba, boxes });
        if index - k1 < self.interval {
            return Ok(Vec::new());
        }
        self.close_interval(t0, last_chance)
    }

    /// Estimates the newest pending frame against the key; on success (or when `force`, with a
    /// fallback) derives and emits every pending frame, and the newest becomes the key.
    pub(super) fn close_interval(
        &mut self,
        t0: Instant,
        force: bool,
    ) -> Result<Vec<Emitted>, GpuError> {
        let mut last = self.pending.pop().ok_or(Internal("FHE pending frame"))?;
        let KeyState::Anchored { key, retry } = &mut self.state else {
            return Err(Internal("FHE key frame"));
        };
        let mut f = self.measurer.features(&last.rgba, &last.boxes)?;
        let (mut e, mut footprint) = self.measurer.estimate_key(key, &f.features, &last.boxes)?;
        // Frames after an earlier key found below: they wait for the next interval.
        let mut later: Vec<Pending> = Vec::new();
        let mut earlier_key = false;
        if !e.ok() {
            // Over h frames, objects that move (a crowd walking) can outvote the ground, and
            // the ground's own look changes; a frame nearer the key often holds. Halve the
            // interval until one does (at most log2(h) more estimates, on failures only).
            later.push(last);
            let mut found = None;
            while !self.pending.is_empty() {
                let mid = (self.pending.len() - 1) / 2;
                let mut after = self.pending.split_off(mid + 1);
                let cand = self.pending.pop().ok_or(Internal("FHE pending frame"))?;
                after.append(&mut later);
                later = after;
                let fc = self.measurer.features(&cand.rgba, &cand.boxes)?;
                let (ec, fpc) = self.measurer.estimate_key(key, &fc.features, &cand.boxes)?;
                if ec.ok() {
                    found = Some((cand, fc, ec, fpc));
                    break;
                }
                later.insert(0, cand);
            }
            last = match found {
                Some((cand, fc, ec, fpc)) => {
                    (f, e, footprint, earlier_key) = (fc, ec, fpc, true);
                    cand
                }
                None => {
                    // None held: every frame back, in order, and the newest as before.
                    self.pending.append(&mut later);
                    self.pending.pop().ok_or(Internal("FHE pending frame"))?
                }
            };
        }
        let (hk, source, key_points) = if e.ok() {
            (
                e.h,
                key_source(*retry || earlier_key),
                e.inlier_points(false),
            )
        } else if !force {
            // Re-key at the next frame.
            self.pending.push(last);
            *retry = true;
            return Ok(Vec::new());
        } else {
            let (h, source) = fallback_for(&self.measurer, &e);
            (h, source, Vec::new())
        };
        let key_ms = ms_since(t0);
        let k1 = key.index;
        // The interval that held is the next one's length (a key that falls back halves it).
        // It does not grow back: here the frames between keys are derived from the key's
        // points, and over the longer interval that failed they are lost too.
        if earlier_key {
            self.interval = (last.index - k1).max(1);
        } else if source.is_fallback() {
            self.interval = (self.interval / 2).max(1);
        }
        // Key points for this interval: the estimate's inliers in k1.
        if key_points.len() >= MIN_POINTS {
            key.points = subset(&key_points, self.measurer.cfg.max_points);
        }
        let span = (last.index - k1) as f64;
        // How well the closing key explains the ground near the boxes, for every frame derived
        // towards it (the boxes may overrule a motion the ground does not support).
        let key_support = if source.is_fallback() {
            None
        } else {
            footprint.as_ref().and_then(|f| f.inlier_ratio())
        };
        let mut out = Vec::new();
        let pending = std::mem::take(&mut self.pending);
        // Predictions: the last two derived frames' motion continued (constant velocity), which
        // follows shake that a straight line to k2 misses; the first frame starts from time
        // interpolation.
        let mut prev: Option<(Homography, Homography)> = None;
        let mut unmeasured = false;
        for p in pending {
            let t1 = Instant::now();
            let s = (p.index - k1) as f64 / span;
            let timed = scale_rows(&hk, s, s);
            let pred = match prev {
                Some((a, b)) => match a.inverse() {
                    Some(ai) => b.after(&ai).after(&b),
                    None => timed,
                },
                None => timed,
            };
            let (h, src, n) = if source.is_fallback() {
                (pred, source, 0)
            } else {
                self.measurer.derive(key, &p.rgba, &hk, s, &pred, &timed)?
            };
            let ms = ms_since(t1);
            let before = prev.map(|x| x.1).unwrap_or_else(Homography::identity);
            prev = Some((before, h));
            // A frame the key's points could not be found in: this scene's motion is too much
            // for the interval, so later ones are half as long (as after a fallback).
            if src == super::frame::Source::DerivedUnmeasured {
                unmeasured = true;
            }
            let mut emitted = self.motion.emit(p.index, h, src, n, ms, p.rgba, p.boxes);
            emitted.diag.key_support = key_support;
            out.push(emitted);
        }
        let step = geodesic(&hk, 1.0 / span).unwrap_or_else(Homography::identity);
        let inliers_in_new_key = e.inlier_points(true);
        let mut emitted = self.motion.emit(
            last.index, hk, source, e.inliers, key_ms, last.rgba, last.boxes,
        );
        if !source.is_fallback() {
            emitted.diag.footprint = footprint;
        }
        emitted.diag.key_support = key_support;
        self.anchor(emitted.index, &emitted.rgba, f, inliers_in_new_key, step)?;
        out.push(emitted);
        if unmeasured {
            self.interval = (self.interval / 2).max(1);
        }
        // After an earlier key: the frames after it start the next interval.
        self.pending = later;
        Ok(out)
    }
}
