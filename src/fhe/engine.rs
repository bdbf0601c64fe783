//! The FHE engine: push frames in order, get each frame's H(t-1 -> t) back once it is known —
//! at once online, at the interval's closing key frame offline. The two state machines live in
//! `offline.rs` and `online.rs`; this file holds what they share.
//!
//! A failed key estimate is re-keyed at the next frame; if that fails too, a similarity fitted to
//! the matches (else the identity) stands in, and the frame is marked as a fallback.

use std::time::Instant;

use super::config::{FheConfig, Mode};
use super::frame::{Emitted, FrameDiag, Source};
use super::keyframe::Estimate;
use super::measure::{Key, Measurer};
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuError};

/// Where the engine stands in the sequence.
pub(super) enum KeyState {
    /// No frame pushed yet.
    Start,
    /// Anchored on a key frame. `retry`: the planned closing key estimate failed once and the
    /// next frame is tried (a second failure takes the fallback).
    Anchored { key: Key, retry: bool },
}

/// A frame held offline until its interval's closing key frame is estimated.
pub(super) struct Pending {
    pub index: usize,
    pub rgba: Vec<u32>,
    pub boxes: Vec<BoxLTWH>,
}

/// The motion of the last emitted frames relative to the key frame, from which H(t-1 -> t)
/// follows and the online prediction is made.
#[derive(Clone, Copy)]
pub(super) struct Motion {
    /// H(t <- k1) of the last emitted frame.
    pub last_from_key: Homography,
    /// H(t-2 <- k1), for the constant-velocity prediction online.
    pub prev_from_key: Homography,
    /// Frames skipped (dropped by a live source) since the last emitted one: the online
    /// prediction continues the motion over them too.
    pub skipped: usize,
}

impl Motion {
    pub fn reset() -> Self {
        Self {
            last_from_key: Homography::identity(),
            prev_from_key: Homography::identity(),
            skipped: 0,
        }
    }

    /// Emits frame `index` with H(t <- k1) = `from_key`: H(t-1 -> t) follows by composition.
    #[allow(clippy::too_many_arguments)]
    pub fn emit(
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
        self.skipped = 0;
        Emitted {
            index,
            to_prev,
            diag: FrameDiag {
                frame: index as u32 + 1,
                source,
                points,
                ms,
                footprint: None,
                key_support: None,
            },
            rgba,
            boxes,
        }
    }
}

/// The homography that stands in for a key estimate that failed twice, and its source: a
/// similarity when the matches support one (gated like a real estimate), else the identity.
pub(super) fn fallback_for(m: &Measurer<'_>, e: &Estimate) -> (Homography, Source) {
    match m.similarity_fallback(e) {
        Some(s) => (s, Source::FallbackSimilarity),
        None => (Homography::identity(), Source::FallbackIdentity),
    }
}

/// The source of a successful key estimate: late (`Rekey`) when it is a retry.
pub(super) fn key_source(retry: bool) -> Source {
    if retry {
        Source::Rekey
    } else {
        Source::Key
    }
}

/// Milliseconds since `t0`.
pub(super) fn ms_since(t0: Instant) -> f64 {
    t0.elapsed().as_secs_f64() * 1e3
}

/// A new key frame found online, made the anchor only by [`FheEngine::commit`] once the rest of
/// the frame's work succeeded (so a failed frame can be rolled back).
pub(super) struct DeferredAnchor {
    pub index: usize,
    pub features: super::measure::FrameFeatures,
    pub points: Vec<crate::geometry::dlt::Point>,
    pub step: Homography,
}

/// Online FHE's state before a frame, for [`FheEngine::rollback`].
#[derive(Clone, Copy)]
pub struct FheCheckpoint {
    motion: Motion,
    retry: Option<bool>,
    prediction_good: bool,
    interval: usize,
}

/// Frame-by-frame FHE. Push frames in order; frames come out (in order) once their homography
/// is known: at once online, at the next key frame offline.
pub struct FheEngine<'a> {
    pub(super) measurer: Measurer<'a>,
    pub(super) state: KeyState,
    /// Offline: the frames of the open interval, oldest first.
    pub(super) pending: Vec<Pending>,
    pub(super) motion: Motion,
    /// With [`Self::defer_anchors`]: the key frame of the last push, until [`Self::commit`].
    pub(super) deferred: Option<DeferredAnchor>,
    defer: bool,
    /// The key interval in use: `h` until a key estimate fails, then shorter for the rest of
    /// the sequence (offline: the nearer interval that held; both: halved at each fallback and
    /// after a derived frame whose points were not found).
    pub(super) interval: usize,
}

impl<'a> FheEngine<'a> {
    /// An engine for frames of `width` x `height` pixels.
    pub fn new(compute: &'a Compute, cfg: FheConfig, width: usize, height: usize) -> Self {
        Self {
            interval: cfg.h.max(1),
            measurer: Measurer::new(compute, cfg, width, height),
            state: KeyState::Start,
            pending: Vec::new(),
            motion: Motion::reset(),
            deferred: None,
            defer: false,
        }
    }

    /// From now on a new key frame becomes the anchor only at [`Self::commit`], so the caller
    /// can [`Self::rollback`] a frame whose later work failed (the live tracker does).
    pub fn defer_anchors(&mut self) {
        self.defer = true;
    }

    /// Undoes [`Self::defer_anchors`]: a new key frame becomes the anchor at once (an engine on
    /// a thread of its own, whose caller never rolls back). A key frame waiting for
    /// [`Self::commit`] stays waiting.
    pub fn anchor_at_once(&mut self) {
        self.defer = false;
    }

    /// Anchors the new key frame now, or leaves it for [`Self::commit`] (see
    /// [`Self::defer_anchors`]).
    pub(super) fn anchor_or_defer(
        &mut self,
        index: usize,
        rgba: &[u32],
        features: super::measure::FrameFeatures,
        points: Vec<crate::geometry::dlt::Point>,
        step: Homography,
    ) -> Result<(), GpuError> {
        if !self.defer {
            return self.anchor(index, rgba, features, points, step);
        }
        self.deferred = Some(DeferredAnchor {
            index,
            features,
            points,
            step,
        });
        Ok(())
    }

    /// The state before the next push, to go back to with [`Self::rollback`].
    pub fn checkpoint(&self) -> FheCheckpoint {
        FheCheckpoint {
            motion: self.motion,
            retry: match &self.state {
                KeyState::Start => None,
                KeyState::Anchored { retry, .. } => Some(*retry),
            },
            prediction_good: self.measurer.prediction_good(),
            interval: self.interval,
        }
    }

    /// Forgets the last online push (its key frame, if it found one, is not anchored); needs
    /// [`Self::defer_anchors`].
    pub fn rollback(&mut self, c: FheCheckpoint) {
        self.deferred = None;
        self.motion = c.motion;
        if let (KeyState::Anchored { retry, .. }, Some(r)) = (&mut self.state, c.retry) {
            *retry = r;
        }
        self.measurer.set_prediction_good(c.prediction_good);
        self.interval = c.interval;
    }

    /// Makes the key frame found by the last push (frame `rgba`) the anchor, with
    /// [`Self::defer_anchors`]; a no-op without a new key frame.
    pub fn commit(&mut self, rgba: &[u32]) -> Result<(), GpuError> {
        match self.deferred.take() {
            Some(d) => self.anchor(d.index, rgba, d.features, d.points, d.step),
            None => Ok(()),
        }
    }

    /// The settings in use.
    pub fn config(&self) -> &FheConfig {
        &self.measurer.cfg
    }

    /// Makes frame `index` the key frame of a new interval.
    pub(super) fn anchor(
        &mut self,
        index: usize,
        rgba: &[u32],
        features: super::measure::FrameFeatures,
        points: Vec<crate::geometry::dlt::Point>,
        step: Homography,
    ) -> Result<(), GpuError> {
        let key = self
            .measurer
            .make_key(index, rgba, features, points, step)?;
        self.state = KeyState::Anchored { key, retry: false };
        self.motion = Motion::reset();
        Ok(())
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
        if let KeyState::Start = self.state {
            let f = self.measurer.features(&rgba, &boxes)?;
            self.anchor_or_defer(index, &rgba, f, Vec::new(), Homography::identity())?;
            let ms = ms_since(t0);
            let first = Homography::identity();
            let e = self
                .motion
                .emit(index, first, Source::First, 0, ms, rgba, boxes);
            return Ok(vec![e]);
        }
        match self.measurer.cfg.mode {
            Mode::Offline => self.push_offline(index, rgba, boxes, t0),
            Mode::Online => self.push_online(index, rgba, boxes, t0),
        }
    }

    /// Online: the next `frames` frames will not come (a live source dropped them); the next
    /// frame pushed has an index that many further on, and its prediction continues the
    /// camera's motion over them.
    pub fn skip(&mut self, frames: usize) {
        self.motion.skipped += frames;
    }

    /// Ends the sequence: offline, the held frames are closed by a last key frame — again and
    /// again while a closing key found earlier than the last held frame leaves the frames after
    /// it held (each round emits at least its key, the last round a fallback if need be), so
    /// every frame pushed comes out.
    pub fn finish(&mut self) -> Result<Vec<Emitted>, GpuError> {
        let mut out = Vec::new();
        while !self.pending.is_empty() {
            out.extend(self.close_interval(Instant::now(), true)?);
        }
        Ok(out)
    }
}
