//! The tracker for embedding (a ground station, a live feed): one frame and its detections in,
//! the frame's tracks out at once. Camera motion comes from online FHE (no look-ahead).

use crate::detection::Detection;
use crate::features::pyramid::pack_rgba;
use crate::fhe::FrameDiag;
use crate::geometry::Homography;
use crate::gpu::Compute;
use crate::track::config::TrackerConfig;
use crate::track::lifecycle::Track;
use crate::track::pipeline::{FrameTimes, TrackOptions};

/// The live tracker: [`Tracker::step`] takes one RGBA8 frame and its detections and returns the
/// frame's tracks.
///
/// ```no_run
/// use homview::geometry::BoxLTWH;
/// use homview::gpu::{Backend, Compute};
/// use homview::run::Tracker;
/// use homview::track::TrackerConfig;
/// use homview::Detection;
///
/// let compute = Compute::open(Backend::Auto, None).unwrap();
/// let (w, h) = (1280, 720);
/// let mut tracker = Tracker::new(&compute, TrackerConfig::default(), w, h);
/// let frame = vec![0u8; w * h * 4]; // RGBA8, from your camera
/// let dets = vec![Detection {
///     frame: 1,
///     bbox: BoxLTWH { left: 100.0, top: 80.0, width: 40.0, height: 24.0 },
///     score: 0.9,
///     class: 4,
/// }];
/// for track in tracker.step(&frame, &dets).unwrap() {
///     // The filtered box (`track.bbox` is the detection matched).
///     println!("id {} at {:?}", track.id, track.reported);
/// }
/// ```
pub struct Tracker<'a> {
    /// The pipeline, the output policy (as tracked, or late by a latency) and the last frame's
    /// cost.
    run: super::driver::Run<'a>,
    /// The longest gap a late decision fills (the settings' `interpolate_gaps`) and the
    /// smoothers' noise, for a latency set later ([`Self::with_latency`]).
    fill_gaps: usize,
    placement: Option<crate::track::kalman::Noise>,
}

impl<'a> Tracker<'a> {
    /// A live tracker for `width` x `height` frames with the given tracker settings (FHE and
    /// everything else at their defaults).
    pub fn new(compute: &'a Compute, config: TrackerConfig, width: usize, height: usize) -> Self {
        let opts = TrackOptions {
            tracker: config,
            ..TrackOptions::default()
        };
        Self::with_options(compute, &opts, width, height)
    }

    /// A live tracker with every option (FHE settings, external embeddings); FHE runs online
    /// whatever `opts.fhe.mode` says.
    pub fn with_options(
        compute: &'a Compute,
        opts: &TrackOptions,
        width: usize,
        height: usize,
    ) -> Self {
        Self {
            run: super::driver::Run::online(compute, opts, width, height),
            fill_gaps: opts.tracker.interpolate_gaps,
            placement: opts.tracker.smoother_noise(),
        }
    }

    /// The same tracker deciding each frame `frames` frames late (see [`Self::delayed`]);
    /// 0 is the live tracker as it is.
    pub fn with_latency(mut self, frames: usize) -> Self {
        let size = self.run.pipeline().size();
        self.run.set_outputs(super::outputs::Outputs::online(
            frames,
            self.fill_gaps,
            self.placement,
            size,
        ));
        self
    }

    /// With a latency of N frames: the rows of the frame tracked N steps ago, decided with the
    /// N frames since (a track missed there and found again within them is filled in by
    /// interpolation instead of its prediction); empty during the first N steps. Without a
    /// latency: the rows of the frame just tracked.
    pub fn delayed(&self) -> &[crate::detection::TrackRow] {
        self.run.outputs().last()
    }

    /// At the end of the stream: the frames still held back, decided with what is known.
    pub fn finish_delayed(&mut self) -> Vec<Vec<crate::detection::TrackRow>> {
        self.run.outputs_mut().flush()
    }

    /// Tracks one RGBA8 frame (`width * height * 4` bytes) with its detections (their `frame`
    /// field is not used: frames are numbered in the order they are stepped). An empty `rgba`
    /// is accepted when nothing looks at the pixels (HMF and the built-in VCIL both off).
    pub fn step(&mut self, rgba: &[u8], detections: &[Detection]) -> crate::Result<&[Track]> {
        self.check(rgba.len(), 4, detections)?;
        let packed = if rgba.is_empty() {
            Vec::new()
        } else {
            pack_rgba(rgba)
        };
        self.push(packed, detections)
    }

    /// As [`Self::step`], with the frame already packed one RGBA pixel per `u32` (R in the low
    /// byte, as [`pack_rgba`] makes it): no second copy of the frame.
    pub fn step_packed(
        &mut self,
        packed: Vec<u32>,
        detections: &[Detection],
    ) -> crate::Result<&[Track]> {
        self.check(packed.len(), 1, detections)?;
        self.push(packed, detections)
    }

    /// One frame through the pipeline (which leaves no trace when it fails), keeping its cost.
    fn push(&mut self, packed: Vec<u32>, detections: &[Detection]) -> crate::Result<&[Track]> {
        self.run.push(packed, detections.to_vec())?;
        Ok(self.run.last_tracks())
    }

    /// The next `frames` frames will not come (a live source dropped them, `--max-lag`): the
    /// next [`Self::step`] is that many frames further on, and FHE's prediction and the motion
    /// model take the gap as a longer step (lost tracks age by it too). Not with a latency (a
    /// late decision needs every frame): an error there.
    pub fn skip(&mut self, frames: usize) -> crate::Result<()> {
        if self.run.outputs().holds_frames() {
            return Err(crate::Error::Input(
                "frames cannot be skipped with a latency: a late decision needs every frame".into(),
            ));
        }
        self.run.pipeline_mut().skip(frames)
    }

    /// What each stage of the last frame cost, milliseconds.
    pub fn last_times(&self) -> FrameTimes {
        self.run.last().0
    }

    /// Where the last frame's homography came from (`None` without homographies): its source
    /// (a key estimate, derived, a fallback) and the points it rests on.
    pub fn last_diag(&self) -> Option<FrameDiag> {
        self.run.last().1
    }

    /// The detector's share of duplicate boxes when they are being left out
    /// (`track.duplicates`: `on`, or `auto` once measured to be made); `None` when not.
    pub fn duplicates_left_out(&self) -> Option<f64> {
        self.run.pipeline().duplicates_left_out()
    }

    /// The detector's share of distinct boxes with a shifted copy beside them, when births
    /// beside matched boxes are being held back (`track.birth_overlap_weak`, once measured);
    /// `None` when not.
    pub fn shifted_copies_held_back(&self) -> Option<f64> {
        self.run.pipeline().shifted_copies_held_back()
    }

    /// Whether [`Self::step`] looks at the pixels (homographies, or the built-in appearance
    /// descriptor); when not, an empty frame is accepted and nothing needs decoding.
    pub fn needs_frames(&self) -> bool {
        self.run.pipeline().needs_frames()
    }

    /// The score a detection needs to start a track now: `new_track_score`, or higher once the
    /// calibration to the detector raised it (`track.birth = "auto"`).
    pub fn birth_score(&self) -> f32 {
        self.run.pipeline().birth_score()
    }

    /// Checks a frame of `len` elements (`per_pixel` per pixel) and the detections.
    fn check(&self, len: usize, per_pixel: usize, detections: &[Detection]) -> crate::Result<()> {
        let pipeline = self.run.pipeline();
        let (w, h) = pipeline.size();
        let frame = pipeline.frames_pushed() + 1;
        let empty_allowed = len == 0 && !pipeline.needs_frames();
        if len != w * h * per_pixel && !empty_allowed {
            return Err(crate::Error::Input(format!(
                "frame {frame}: {len} elements, expected {w} x {h} x {per_pixel} = {} (RGBA8)",
                w * h * per_pixel
            )));
        }
        for (k, d) in detections.iter().enumerate() {
            if let Some(why) = d.problem() {
                return Err(crate::Error::Input(format!(
                    "frame {frame}, detection {k}: {why}"
                )));
            }
        }
        Ok(())
    }

    /// H(t-1 -> t) of the last frame stepped (the identity before the first, or without HMF).
    pub fn homography(&self) -> Homography {
        self.run.pipeline().last_homography()
    }
}
