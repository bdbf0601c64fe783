//! The per-frame pipeline, the one path every entry point takes: camera motion (FHE), the
//! camera's view for VCIL, appearance descriptors (the built-in VCIL kernel or the user's own
//! embeddings), then association. [`crate::run::track_sequence`] (offline, look-ahead) and
//! [`crate::run::Tracker`] (online, live) differ only in FHE's mode and in what they do with the
//! frames that come out.

mod camera_choice;

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use super::config::TrackerConfig;
use super::core::TrackerCore;
use super::frame_input::FrameAppearance;
use super::lifecycle::Track;
use super::motion_choice::{BoxesShare, ImageRecord};
use crate::appearance::embeddings::Embeddings;
use crate::appearance::{view_change, Describer};
use crate::detection::Detection;
use crate::fhe::{FheConfig, FheEngine, FrameDiag, Interp, Mode, Source};
use crate::geometry::{Homography, Ltrb};
use crate::gpu::Batch;
use crate::gpu::Compute;

/// Everything a tracking run needs to know besides its input.
#[derive(Clone, Debug)]
pub struct TrackOptions {
    /// Association and lifecycle settings.
    pub tracker: TrackerConfig,
    /// Camera-motion settings (the mode is set by the entry point: offline for files, online
    /// for [`crate::run::Tracker`]).
    pub fhe: FheConfig,
    /// false: the paper's "w/o FHE": frames between key frames take the time-interpolated
    /// key homography, no measurement.
    pub use_fhe: bool,
    /// External embeddings replacing the built-in VCIL descriptor.
    pub embeddings: Option<Arc<Embeddings>>,
    /// Offline tracklet linking across gaps (not used by the live path).
    pub link: super::LinkConfig,
    /// Live path only: frames each frame's tracks are held back to be decided late (0: given
    /// out as tracked).
    pub latency: usize,
    /// No pixels at all (detections re-tracked from a log): no camera stage on images, no
    /// built-in appearance; with `hmf` and `box_motion` the camera motion comes from the boxes.
    pub frameless: bool,
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self {
            tracker: TrackerConfig::default(),
            fhe: FheConfig::default(),
            use_fhe: true,
            embeddings: None,
            link: Default::default(),
            latency: 0,
            frameless: false,
        }
    }
}

/// Milliseconds one frame spent in each stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTimes {
    /// Homography (HE on key frames, FHE between).
    pub homography: f64,
    /// Appearance descriptors (VCIL).
    pub appearance: f64,
    /// Similarity matrix (HMF) and appearance fusion.
    pub hmf: f64,
    /// Assignment and track updates.
    pub assign: f64,
    /// The camera motion from the boxes (on the association's thread, before it).
    pub boxes: f64,
}

/// One frame through the pipeline.
pub struct FrameResult<'a> {
    /// 0-based frame index.
    pub index: usize,
    /// H(t-1 -> t) used for this frame (the identity without homographies).
    pub to_prev: Homography,
    /// Where the homography came from (`None` without homographies, `--no-hmf`).
    pub diag: Option<FrameDiag>,
    /// The tracks reported for this frame.
    pub tracks: &'a [Track],
    /// What each stage cost.
    pub times: FrameTimes,
}

/// An accumulated camera rotation re-based into [-pi, pi] (views are compared modulo a turn),
/// so hours of yaw never grow the angle into float precision loss; angles already in range
/// are returned unchanged.
fn rebase_turn(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    if a.abs() > PI {
        a - TAU * (a / TAU).round()
    } else {
        a
    }
}

/// The per-frame pipeline for one frame size.
pub struct Pipeline<'a> {
    compute: &'a Compute,
    /// FHE; `None` when HMF is off (plain IoU needs no homographies).
    camera: Option<FheEngine<'a>>,
    core: TrackerCore,
    describer: Describer,
    embeddings: Option<Arc<Embeddings>>,
    /// The camera's accumulated rotation and log zoom since the first frame.
    view: (f32, f32),
    size: (usize, usize),
    /// Detections of frames pushed whose homography is not known yet (offline), oldest first.
    waiting: VecDeque<Vec<Detection>>,
    pushed: usize,
    last_to_prev: Homography,
    /// Online: a frame whose work fails leaves no trace (see [`Self::push`]).
    atomic: bool,
    /// No pixels: the camera motion from the boxes alone (see [`TrackOptions::frameless`]).
    frameless: bool,
    /// Whether the last frame's motion was a stand-in (neither measured nor from the boxes).
    last_stand_in: bool,
    /// Online: how well the last key estimate explained the ground near the boxes (its
    /// frames' diagnostics carry it offline; see [`FrameDiag::key_support`]).
    last_key_support: Option<f64>,
    /// How the image's motion has fared against the boxes' over the latest frames.
    image_record: ImageRecord,
    /// How many of the latest frames took the boxes' motion (the half-way rule online).
    boxes_share: BoxesShare,
    /// A device error struck after a frame's tracks were updated but before FHE took its key
    /// frame: the state is inconsistent and no further frame is accepted.
    broken: Option<String>,
}

impl<'a> Pipeline<'a> {
    /// A pipeline for `width` x `height` frames; `mode` is FHE's (offline or online).
    pub fn new(
        compute: &'a Compute,
        opts: &TrackOptions,
        mode: Mode,
        width: usize,
        height: usize,
    ) -> Self {
        let mut fhe = opts.fhe.clone();
        fhe.mode = mode;
        if !opts.use_fhe {
            fhe.interp = Interp::Time;
        }
        let atomic = mode == Mode::Online;
        let camera = (opts.tracker.hmf && !opts.frameless).then(|| {
            let mut engine = FheEngine::new(compute, fhe, width, height);
            if atomic {
                engine.defer_anchors();
            }
            engine
        });
        // Offline, tracks coast as online; the runner replaces a coasted box by the
        // interpolation when the track is found again (both ends known).
        let mut cfg = opts.tracker.clone();
        // Without pixels the built-in descriptor has nothing to describe.
        if opts.frameless && opts.embeddings.is_none() {
            cfg.vcil = false;
        }
        let mut core = TrackerCore::new(cfg);
        core.set_frame_size(width, height);
        Self {
            compute,
            camera,
            core,
            describer: Describer::new(compute),
            embeddings: opts.embeddings.clone(),
            view: (0.0, 0.0),
            size: (width, height),
            waiting: VecDeque::new(),
            pushed: 0,
            last_to_prev: Homography::identity(),
            atomic,
            frameless: opts.frameless,
            last_stand_in: false,
            last_key_support: None,
            image_record: ImageRecord::default(),
            boxes_share: BoxesShare::default(),
            broken: None,
        }
    }

    /// Whether the image's record says its motion misses the boxes' pairs more than the boxes'
    /// own fit (`track::motion_choice::ImageRecord`), over the latest frames judged.
    pub fn image_record_favours_boxes(&self) -> bool {
        self.image_record.favours_boxes()
    }

    /// The share of the detector's boxes measured as duplicates, when they are being left out
    /// (`track.duplicates`: `on`, or `auto` and measured to be made); `None` when they are not.
    pub fn duplicates_left_out(&self) -> Option<f64> {
        self.core
            .duplicates_on()
            .then(|| self.core.duplicate_share())
    }

    /// The share of the detector's distinct boxes measured with a shifted copy beside them,
    /// when births beside matched boxes are being held back (`track.birth_overlap_weak`);
    /// `None` when they are not.
    pub fn shifted_copies_held_back(&self) -> Option<f64> {
        self.core
            .shifted_copies()
            .then(|| self.core.neighbour_share())
    }

    /// Offline, before the first frame: the detector measured on the sequence's first frames
    /// ([`TrackerCore::measure_detector`]).
    pub fn measure_detector<'d>(&mut self, frames: impl IntoIterator<Item = &'d [Detection]>) {
        self.core.measure_detector(frames);
    }

    /// The score a detection needs to start a track now (`track.birth`; see
    /// [`TrackerCore::birth_score`]).
    pub fn birth_score(&self) -> f32 {
        self.core.birth_score()
    }

    /// The birth threshold when the calibration to the detector raised it above
    /// `new_track_score` (`track.birth = "auto"`); `None` when it did not.
    pub fn births_raised_to(&self) -> Option<f32> {
        let t = self.core.birth_score();
        (t > self.core.cfg.new_track_score).then_some(t)
    }

    /// The lost age coasting stopped at when the evidence of the lost tracks found again cut
    /// it below `coast_frames` (`track.coast_evidence`); `None` when it did not.
    pub fn coasting_cut_to(&self) -> Option<usize> {
        self.core.coasting_cut_to()
    }

    /// Whether the pixels are looked at: for homographies, or for the built-in descriptor.
    /// When false, [`Self::push`] may be given an empty frame (no decoding needed).
    pub fn needs_frames(&self) -> bool {
        !self.frameless
            && (self.camera.is_some() || (self.core.cfg.vcil && self.embeddings.is_none()))
    }

    /// Whether the camera stage (FHE) is here: homographies are on and it was not taken out
    /// ([`Self::take_camera`]).
    pub fn has_camera(&self) -> bool {
        self.camera.is_some()
    }

    /// The frame size.
    pub fn size(&self) -> (usize, usize) {
        self.size
    }

    /// Online: the next `frames` frames will not be pushed (a live source dropped them); FHE
    /// and the motion model take the gap as a longer step (see [`TrackerCore::skip`]).
    pub fn skip(&mut self, frames: usize) -> crate::Result<()> {
        if !self.atomic || !self.waiting.is_empty() {
            return Err(crate::Error::Input(
                "frames can be skipped only on the live path".into(),
            ));
        }
        if frames == 0 {
            return Ok(());
        }
        self.pushed += frames;
        self.core.skip(frames);
        if let Some(c) = self.camera.as_mut() {
            c.skip(frames);
        }
        Ok(())
    }

    /// Frames pushed so far.
    pub fn frames_pushed(&self) -> usize {
        self.pushed
    }

    /// H(t-1 -> t) of the last frame that came out.
    pub fn last_homography(&self) -> Homography {
        self.last_to_prev
    }

    /// Whether matched tracks' reported boxes are placed by the placement filter
    /// ([`TrackerCore::set_place_reported`]; on by default).
    pub fn set_place_reported(&mut self, on: bool) {
        self.core.set_place_reported(on);
    }

    /// The tracks reported for the last frame that came out.
    pub fn last_tracks(&self) -> &[Track] {
        self.core.output()
    }

    /// Pushes the next frame (packed RGBA, see [`crate::features::pyramid::pack_rgba`]) with
    /// its detections. Every frame whose homography became known goes through association and
    /// is handed to `sink`, in order: at once online, at the next key frame offline.
    ///
    /// Online a push either succeeds or changes nothing: when any stage fails (the assignment's
    /// limits, a device error) the camera motion, the tracks and the frame count are as before,
    /// so the same frame can be pushed again.
    pub fn push(
        &mut self,
        rgba: Vec<u32>,
        detections: Vec<Detection>,
        sink: &mut dyn FnMut(FrameResult<'_>),
    ) -> crate::Result<()> {
        if let Some(why) = &self.broken {
            return Err(crate::Error::Input(why.clone()));
        }
        if !self.atomic {
            return self.push_unchecked(rgba, detections, sink);
        }
        let camera = self.camera.as_ref().map(FheEngine::checkpoint);
        let core = self.core.snapshot();
        let (view, pushed, last) = (self.view, self.pushed, self.last_to_prev);
        let (stand_in, key_support) = (self.last_stand_in, self.last_key_support);
        let record = self.image_record.clone();
        let result = self.push_unchecked(rgba, detections, sink);
        if result.is_err() && self.broken.is_none() {
            if let (Some(engine), Some(c)) = (self.camera.as_mut(), camera) {
                engine.rollback(c);
            }
            self.core.restore(core);
            (self.view, self.pushed, self.last_to_prev) = (view, pushed, last);
            (self.last_stand_in, self.last_key_support) = (stand_in, key_support);
            self.image_record = record;
            self.waiting.clear();
        }
        result
    }

    fn push_unchecked(
        &mut self,
        rgba: Vec<u32>,
        detections: Vec<Detection>,
        sink: &mut dyn FnMut(FrameResult<'_>),
    ) -> crate::Result<()> {
        let index = self.pushed;
        self.pushed += 1;
        match &mut self.camera {
            // Without frames the camera's motion is only what the boxes say (the first frame
            // is the reference, as FHE's is).
            None if self.frameless && self.core.cfg.hmf => {
                let diag = FrameDiag {
                    frame: index as u32 + 1,
                    source: if index == 0 {
                        Source::First
                    } else {
                        Source::FallbackIdentity
                    },
                    points: 0,
                    ms: 0.0,
                    footprint: None,
                    key_support: None,
                };
                let id = Homography::identity();
                self.associate(index, id, Some(diag), &rgba, detections, sink)
            }
            None => self.associate(index, Homography::identity(), None, &rgba, detections, sink),
            Some(engine) => {
                let boxes = detections.iter().map(|d| d.bbox).collect();
                self.waiting.push_back(detections);
                let emitted = engine.push(index, rgba, boxes)?;
                self.drain(emitted, sink)
            }
        }
    }

    /// Ends the sequence: offline, the frames still held come out.
    pub fn finish(&mut self, sink: &mut dyn FnMut(FrameResult<'_>)) -> crate::Result<()> {
        let emitted = match &mut self.camera {
            Some(engine) => engine.finish()?,
            None => Vec::new(),
        };
        self.drain(emitted, sink)
    }

    /// Takes FHE out of the pipeline, so it can run on its own thread while this one
    /// associates ([`crate::run::track_sequence`] does). Frames then come in through
    /// [`Self::associate_emitted`] instead of [`Self::push`].
    /// Online too: the engine anchors its key frames at once, so a frame whose association
    /// fails is not rolled back (the file and stream paths end the run on an error).
    pub fn take_camera(&mut self) -> Option<FheEngine<'a>> {
        let mut engine = self.camera.take()?;
        engine.anchor_at_once();
        Some(engine)
    }

    /// Association for one frame that came out of a camera taken with [`Self::take_camera`],
    /// with that frame's detections; frames must come in order.
    pub fn associate_emitted(
        &mut self,
        e: crate::fhe::Emitted,
        detections: Vec<Detection>,
        sink: &mut dyn FnMut(FrameResult<'_>),
    ) -> crate::Result<()> {
        self.associate(e.index, e.to_prev, Some(e.diag), &e.rgba, detections, sink)
    }

    fn drain(
        &mut self,
        emitted: Vec<crate::fhe::Emitted>,
        sink: &mut dyn FnMut(FrameResult<'_>),
    ) -> crate::Result<()> {
        for e in emitted {
            let detections = self.waiting.pop_front().ok_or_else(|| {
                crate::Error::Input(format!("frame {} came out of FHE twice", e.index + 1))
            })?;
            self.associate(e.index, e.to_prev, Some(e.diag), &e.rgba, detections, sink)?;
            // Online, FHE takes a new key frame only now that the frame's association succeeded.
            if let Some(engine) = self.camera.as_mut() {
                if let Err(err) = engine.commit(&e.rgba) {
                    let why = format!(
                        "frame {}: a device error after the frame's tracks were updated ({err}): \
                         this tracker cannot go on; make a new one",
                        e.index + 1
                    );
                    self.broken = Some(why.clone());
                    return Err(crate::Error::Input(why));
                }
            }
        }
        Ok(())
    }

    /// Appearance and association for one frame whose homography is known.
    fn associate(
        &mut self,
        index: usize,
        to_prev: Homography,
        diag: Option<FrameDiag>,
        rgba: &[u32],
        detections: Vec<Detection>,
        sink: &mut dyn FnMut(FrameResult<'_>),
    ) -> crate::Result<()> {
        let (w, h) = self.size;
        let (to_prev, diag, boxes_ms) =
            self.boxes_where_pixels_fail(index, to_prev, diag, &detections);
        self.last_stand_in = diag.is_some_and(|d| d.source.is_fallback());
        if let Some(d) = &diag {
            self.boxes_share.add(d.source);
        }
        // The camera's view of this frame, for VCIL's rectification and view slots.
        let (rot, zoom) = view_change(&to_prev, w, h);
        self.view = (rebase_turn(self.view.0 + rot), self.view.1 + zoom);
        let tv = Instant::now();
        // The frame's GPU work: descriptors recorded here, the HMF in the core; both come back
        // in one round trip.
        let mut batch = Batch::new(self.compute, "frame");
        let embedded: Option<Vec<Vec<f32>>> = match &self.embeddings {
            Some(emb) if self.core.cfg.vcil => {
                let f = index as u32 + 1;
                Some(
                    detections
                        .iter()
                        .map(|d| emb.get(f, &d.bbox).map(<[f32]>::to_vec).unwrap_or_default())
                        .collect(),
                )
            }
            _ => None,
        };
        let min_contrast = self.core.cfg.appearance_min_contrast;
        let appearance = if !self.core.cfg.vcil {
            FrameAppearance::Off
        } else if let Some(e) = &embedded {
            FrameAppearance::Ready(e)
        } else if min_contrast > 0.0
            && crate::appearance::contrast::luminance_spread(rgba, w, h) < min_contrast as f64
        {
            FrameAppearance::Off
        } else {
            let boxes: Vec<Ltrb> = detections.iter().map(|d| d.bbox.to_ltrb()).collect();
            let view = self.view.0;
            FrameAppearance::Pending(self.describer.begin(&mut batch, rgba, w, h, &boxes, view)?)
        };
        let appearance_ms = tv.elapsed().as_secs_f64() * 1e3;
        let ta = Instant::now();
        self.core.step_batched(
            self.compute,
            &mut batch,
            index,
            &to_prev,
            &detections,
            appearance,
            self.view,
        )?;
        let step_ms = ta.elapsed().as_secs_f64() * 1e3;
        let hmf_ms = self.core.times.hmf;
        self.last_to_prev = to_prev;
        let tracks = self.core.output();
        let times = FrameTimes {
            homography: diag.as_ref().map_or(0.0, |d| d.ms),
            appearance: appearance_ms,
            hmf: hmf_ms,
            assign: step_ms - hmf_ms,
            boxes: boxes_ms,
        };
        sink(FrameResult {
            index,
            to_prev,
            diag,
            tracks,
            times,
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::rebase_turn;

    #[test]
    fn a_camera_turning_for_hours_keeps_its_angle_within_one_turn() {
        // 0.01 rad a frame for 10 hours at 30 fps: 10,800 rad of yaw in all.
        let (mut view, mut exact) = (0.0f32, 0.0f64);
        for _ in 0..1_080_000 {
            view = rebase_turn(view + 0.01);
            exact += 0.01f32 as f64;
        }
        assert!(view.abs() <= std::f32::consts::PI + 1e-6, "{view}");
        // The same direction as the exact sum, to well within the slots' view radius.
        let d = (view as f64 - exact).rem_euclid(std::f64::consts::TAU);
        let d = d.min(std::f64::consts::TAU - d);
        assert!(d < 1e-2, "{d}");
        assert_eq!(rebase_turn(1.0), 1.0);
        assert_eq!(rebase_turn(-3.0), -3.0);
    }
}
