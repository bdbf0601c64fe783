//! Online FHE (live feeds, no look-ahead): each frame is derived as it arrives, predicted by
//! continuing the last measured per-frame motion; every `h` frames a key estimate re-anchors
//! (fewer after a key that fell back, see [`FheEngine::interval`]).

use std::time::Instant;

use super::engine::{fallback_for, key_source, ms_since, FheEngine, KeyState};
use super::frame::Emitted;
use super::interp::geodesic;
use crate::geometry::BoxLTWH;
use crate::gpu::{GpuError, GpuError::Internal};

impl FheEngine<'_> {
    pub(super) fn push_online(
        &mut self,
        index: usize,
        rgba: Vec<u32>,
        boxes: Vec<BoxLTWH>,
        t0: Instant,
    ) -> Result<Vec<Emitted>, GpuError> {
        let KeyState::Anchored { key, retry } = &mut self.state else {
            return Err(Internal("FHE key frame"));
        };
        let h_interval = self.interval;
        let (k1, step) = (key.index, key.step);
        let n = index - k1;
        // Predict by continuing the last measured per-frame motion (the key interval's mean
        // motion for the first frame after a key).
        // Over frames a live source dropped, the motion continues for each of them.
        let m = self.motion;
        let pred = if n <= 1 + m.skipped {
            if m.skipped == 0 {
                step
            } else {
                geodesic(&step, (1 + m.skipped) as f64).unwrap_or(step)
            }
        } else {
            match m.prev_from_key.inverse() {
                Some(inv) => {
                    let per_frame = m.last_from_key.after(&inv);
                    let mut p = per_frame.after(&m.last_from_key);
                    for _ in 0..m.skipped {
                        p = per_frame.after(&p);
                    }
                    p
                }
                None => geodesic(&step, n as f64).unwrap_or(step),
            }
        };
        let hk = geodesic(&step, h_interval as f64).unwrap_or(step);
        if n >= h_interval {
            let f = self.measurer.features(&rgba, &boxes)?;
            let (e, footprint) = self.measurer.estimate_key(key, &f.features, &boxes)?;
            if e.ok() || *retry {
                let (h, source) = if e.ok() {
                    (e.h, key_source(*retry))
                } else {
                    fallback_for(&self.measurer, &e)
                };
                let ms = ms_since(t0);
                let new_step = if source.is_fallback() {
                    step
                } else {
                    geodesic(&h, 1.0 / n as f64).unwrap_or(step)
                };
                let inliers = e.inlier_points(true);
                let mut emitted = self
                    .motion
                    .emit(index, h, source, e.inliers, ms, rgba, boxes);
                if !source.is_fallback() {
                    emitted.diag.key_support = footprint.as_ref().and_then(|f| f.inlier_ratio());
                    emitted.diag.footprint = footprint;
                }
                // A fallback here is most often motion the interval was too long for (a crowd
                // walking outvotes the ground over h frames): the intervals after it are half
                // as long (they do not grow back: the derived frames of the longer interval
                // were lost too).
                if source.is_fallback() {
                    self.interval = (self.interval / 2).max(1);
                }
                self.anchor_or_defer(index, &emitted.rgba, f, inliers, new_step)?;
                return Ok(vec![emitted]);
            }
            // Derive this frame; the key estimate is tried again at the next.
            *retry = true;
        }
        let s = n as f64 / h_interval as f64;
        let (h, src, np) = self.measurer.derive(key, &rgba, &hk, s, &pred, &pred)?;
        // A frame the key's points could not be found in: the interval is too long for this
        // scene's motion too, so later intervals are half as long (as after a fallback).
        if src == super::frame::Source::DerivedUnmeasured {
            self.interval = (self.interval / 2).max(1);
        }
        let ms = ms_since(t0);
        Ok(vec![self.motion.emit(index, h, src, np, ms, rgba, boxes)])
    }
}
