//! A track and its lifecycle: tentative (born from an unmatched confident detection) ->
//! tracked (matched this frame) -> lost (unmatched, kept for re-identification) -> removed.
//! Its box lives in the coordinates of the frame where it was last updated; the homography from
//! that frame carries it into any later one.

use super::config::TrackerConfig;
use super::kalman::{BoxKalman, Noise};
use crate::appearance::slots::{SlotConfig, ViewSlots};
use crate::detection::{Detection, TrackRow};
use crate::geometry::boxes::clipped;
use crate::geometry::{project_ltrb, BoxLTWH, Homography, Ltrb};

/// Where a track is in its lifecycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackState {
    /// Started, not yet confirmed by a second match; not reported.
    Tentative,
    /// Matched in the current frame.
    Tracked,
    /// Not matched lately; kept for `lost_buffer` frames.
    Lost,
    /// Dropped at the end of this frame (an unconfirmed tentative track, or lost too long).
    Removed,
}

/// A track. Its box lives in the coordinates of the frame where it was last updated.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// 1-based identity (0 while tentative).
    pub id: u32,
    /// The class of the detections it matches.
    pub class: i32,
    /// The box, in the coordinates of `frame`.
    pub bbox: Ltrb,
    /// Frame (0-based) of the last update.
    pub frame: usize,
    /// Score of the detection last matched.
    pub score: f32,
    /// Where it is in its lifecycle.
    pub state: TrackState,
    /// Detections matched so far.
    pub hits: u32,
    /// Frames lost while the projected box was in view.
    pub lost_in_view: u32,
    /// Centre velocity, pixels per frame in the coordinates of `frame`, camera motion removed.
    pub velocity: (f32, f32),
    /// The motion model's state as of the last update, in the coordinates of `frame` (used
    /// with `kalman`).
    pub kalman: BoxKalman,
    /// VCIL view slots.
    pub slots: ViewSlots,
    /// Index (in the frame's detection list) of the detection matched in the last frame
    /// stepped; `None` for a coasting (predicted) track.
    pub detection: Option<usize>,
    /// The last observation as the motion model saw it, in the coordinates of `frame`: the
    /// matched box, with a side cut by the frame border put back at the object's known extent
    /// (see [`border_extended`]). Equal to `bbox` away from the borders.
    pub observed: Ltrb,
    /// Which cue explains this track's motion, from its own matches in consecutive frames: a
    /// moving average of (IoU of the last box carried through the homography with the matched
    /// detection) minus (IoU of the last box left where it was). Below 0, the image explains
    /// it better than the homography (a scene that is not a plane, a camera that barely moves)
    /// and association falls back to image-space IoU for it (`track.image_fallback`).
    pub cue: f32,
    /// The box as reported for `frame`: the detection's, or with `filtered_boxes` the placement
    /// filter's (clipped to the image); a coasted track's predicted box.
    pub reported: Ltrb,
    /// With `filtered_boxes`: the placement filter, in the coordinates of `frame` (its own
    /// noise, `placement_*`; the association filter is `kalman`).
    pub placement: Option<BoxKalman>,
    /// Score of the detection that started the track.
    pub born_score: f32,
    /// Whether what became of its birth was counted (`track.birth = "auto"`).
    pub birth_counted: bool,
}

/// How near (pixels) a box side must be to the frame border to count as cut by it.
const BORDER_MARGIN: f32 = 1.0;

/// Box `b` (a detection in a `frame` = (width, height) image) with each side that the frame
/// border cut restored from `reference` (the same object's last full extent, carried into this
/// frame): along an axis where exactly one side touches the border and the box is narrower than
/// `reference`, that side moves out to the reference's extent, anchored on the inner side.
/// Why: a detector clips boxes to the image, so the centre of an object leaving the view moves
/// at about half its true speed; a motion model fed the clipped box learns a velocity the object
/// does not have and predicts it, after a gap, onto its neighbour.
pub fn border_extended(b: &Ltrb, reference: &Ltrb, frame: Option<(f32, f32)>) -> Ltrb {
    let Some((w, h)) = frame else {
        return *b;
    };
    let mut out = *b;
    for (lo, hi, size) in [(0, 2, w), (1, 3, h)] {
        let extent = reference[hi] - reference[lo];
        if !(extent.is_finite() && extent > b[hi] - b[lo]) {
            continue;
        }
        let (cut_lo, cut_hi) = (b[lo] <= BORDER_MARGIN, b[hi] >= size - BORDER_MARGIN);
        if cut_lo && !cut_hi {
            out[lo] = b[hi] - extent;
        } else if cut_hi && !cut_lo {
            out[hi] = b[lo] + extent;
        }
    }
    out
}

/// Centre of a box.
pub(super) fn centre(b: &Ltrb) -> (f32, f32) {
    (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]))
}

impl Track {
    /// A tentative track from detection `det` (box `bbox`) in frame `t`.
    pub fn tentative(det: &Detection, bbox: Ltrb, t: usize) -> Self {
        Self {
            id: 0,
            class: det.class,
            bbox,
            frame: t,
            score: det.score,
            state: TrackState::Tentative,
            hits: 1,
            lost_in_view: 0,
            velocity: (0.0, 0.0),
            kalman: BoxKalman::new(&bbox),
            slots: Default::default(),
            detection: None,
            observed: bbox,
            cue: 0.0,
            reported: bbox,
            placement: None,
            born_score: det.score,
            birth_counted: false,
        }
    }

    /// Gives the track its identity and makes it tracked (a confirmed track, or any track of
    /// the first frame).
    pub fn confirm(&mut self, next_id: &mut u32) {
        self.id = *next_id;
        *next_id += 1;
        self.state = TrackState::Tracked;
    }

    /// A tracked track that found no detection this frame.
    pub fn mark_lost(&mut self) {
        if self.state == TrackState::Tracked {
            self.state = TrackState::Lost;
        }
    }

    /// Drops the track at the end of this frame.
    pub fn mark_removed(&mut self) {
        self.state = TrackState::Removed;
    }

    /// The track's box predicted in frame `t`, still in its own frame's coordinates (before
    /// projection): moved by its velocity over the gap and grown with the time lost.
    pub fn predicted_own(&self, t: usize, cfg: &TrackerConfig) -> Ltrb {
        let gap = (t - self.frame) as f32;
        let mut b = self.bbox;
        if cfg.velocity {
            let moved = gap.min(cfg.velocity_horizon as f32);
            b[0] += self.velocity.0 * moved;
            b[2] += self.velocity.0 * moved;
            b[1] += self.velocity.1 * moved;
            b[3] += self.velocity.1 * moved;
        }
        if gap > 1.0 && cfg.lost_growth > 0.0 {
            let g = 1.0 + cfg.lost_growth * (gap - 1.0);
            let (cx, cy) = centre(&b);
            let (hw, hh) = (0.5 * (b[2] - b[0]) * g, 0.5 * (b[3] - b[1]) * g);
            b = [cx - hw, cy - hh, cx + hw, cy + hh];
        }
        b
    }

    /// The motion model's prediction for frame `t`, carried into its coordinates by `h`
    /// (H(self.frame -> t)); `None` when the state does not map.
    pub fn motion_prior(&self, t: usize, h: &Homography) -> Option<BoxKalman> {
        let mut kf = self.kalman.carried(h)?;
        kf.predict(t - self.frame);
        Some(kf)
    }

    /// The Kalman update for detection box `b` in frame `t`, from `last` (the last observation
    /// projected into frame t); returns the new velocity.
    fn kalman_update(
        &mut self,
        b: &Ltrb,
        last: &Ltrb,
        t: usize,
        h: &Homography,
        prior: Option<&BoxKalman>,
        cfg: &TrackerConfig,
    ) {
        let gap = t - self.frame;
        let reupdate = cfg.reupdate && gap > 1 && gap <= 60;
        // The prior is this very carry and prediction (`motion_prior`): taken as it is.
        if let (Some(p), false) = (prior, reupdate) {
            let mut kf = p.clone();
            kf.update(b);
            self.velocity = kf.velocity();
            self.kalman = kf;
            return;
        }
        let mut kf = self
            .kalman
            .carried(h)
            .unwrap_or_else(|| BoxKalman::new(last));
        // Observation-centric re-update: a virtual observation per missed frame on the straight
        // path between the two real ones (bounded: beyond 60 frames one long prediction).
        if reupdate {
            for k in 1..gap {
                let a = k as f32 / gap as f32;
                let mut v = *last;
                for i in 0..4 {
                    v[i] += a * (b[i] - last[i]);
                }
                kf.predict(1);
                kf.update(&v);
            }
            kf.predict(1);
        } else {
            kf.predict(gap.max(1));
        }
        kf.update(b);
        self.velocity = kf.velocity();
        self.kalman = kf;
    }

    /// The alpha-beta update (`kalman` off) for detection box `b` in frame `t` (`obs`: as the
    /// motion model sees it), from `old` (the last observation projected into frame t by `h`):
    /// velocity blended with `velocity_gain`, the box optionally smoothed towards the
    /// prediction (`box_smoothing`).
    fn alpha_beta_update(
        &mut self,
        b: Ltrb,
        obs: &Ltrb,
        old: &Ltrb,
        t: usize,
        h: &Homography,
        cfg: &TrackerConfig,
    ) {
        let gap = (t - self.frame).max(1) as f32;
        let (oc, nc) = (centre(old), centre(obs));
        let v = ((nc.0 - oc.0) / gap, (nc.1 - oc.1) / gap);
        // Carry the old velocity into frame t's coordinates (the homography's local map).
        let c0 = centre(&self.observed);
        let moved = h
            .apply(
                (c0.0 + self.velocity.0) as f64,
                (c0.1 + self.velocity.1) as f64,
            )
            .map(|p| (p.0 as f32 - oc.0, p.1 as f32 - oc.1))
            .unwrap_or(self.velocity);
        let g = if self.hits <= 1 {
            1.0
        } else {
            cfg.velocity_gain
        };
        self.velocity = (moved.0 + g * (v.0 - moved.0), moved.1 + g * (v.1 - moved.1));
        if cfg.box_smoothing > 0.0 {
            let s = cfg.box_smoothing;
            let pred = [
                old[0] + moved.0,
                old[1] + moved.1,
                old[2] + moved.0,
                old[3] + moved.1,
            ];
            let mut nb = b;
            for k in 0..4 {
                nb[k] = (1.0 - s) * b[k] + s * pred[k];
            }
            self.bbox = nb;
        } else {
            self.bbox = b;
        }
    }

    /// Matches the track to detection `det` (box `b`) in frame `t` of a `frame` = (width,
    /// height) image (`None`: size unknown); `h` is H(self.frame -> t). Updates the stabilized
    /// velocity, the box and the lifecycle (a tentative track is confirmed and takes the next
    /// identity). The motion model sees the box with its border-cut sides restored
    /// ([`border_extended`]); the reported box is the detection's.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        det: &Detection,
        b: Ltrb,
        t: usize,
        h: &Homography,
        frame: Option<(f32, f32)>,
        cfg: &TrackerConfig,
        next_id: &mut u32,
    ) {
        self.update_from_prior(det, b, t, h, None, frame, cfg, true, next_id);
    }

    /// [`Self::update`] where the caller already has `prior`, the Kalman state carried by `h`
    /// and predicted to frame `t` ([`Self::motion_prior`]): the update starts from it instead
    /// of carrying and predicting again (the same numbers). Without `place`, the placement
    /// filter is not run and the reported box is the detection's (for a caller whose outputs
    /// place boxes themselves and never read [`Self::reported`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn update_from_prior(
        &mut self,
        det: &Detection,
        b: Ltrb,
        t: usize,
        h: &Homography,
        prior: Option<&BoxKalman>,
        frame: Option<(f32, f32)>,
        cfg: &TrackerConfig,
        place: bool,
        next_id: &mut u32,
    ) {
        let previous = self.observed;
        // Where the old observation lands in frame t with camera motion only: the rest is
        // object motion.
        match project_ltrb(h, &self.observed) {
            Some(old) if cfg.kalman => {
                let obs = border_extended(&b, &old, frame);
                self.kalman_update(&obs, &old, t, h, prior, cfg);
                self.bbox = b;
                self.observed = obs;
            }
            Some(old) => {
                let obs = border_extended(&b, &old, frame);
                self.alpha_beta_update(b, &obs, &old, t, h, cfg);
                self.observed = if obs == b { self.bbox } else { obs };
            }
            None => {
                self.bbox = b;
                self.observed = b;
                self.velocity = (0.0, 0.0);
                self.kalman = BoxKalman::new(&b);
            }
        }
        self.reported = self.bbox;
        if let Some(noise) = cfg.placement_noise().filter(|_| place) {
            self.place(&previous, h, t, frame, noise);
        }
        self.frame = t;
        self.score = det.score;
        self.hits += 1;
        self.lost_in_view = 0;
        if self.state == TrackState::Tentative || self.id == 0 {
            self.confirm(next_id);
        }
        self.state = TrackState::Tracked;
    }

    /// The placement filter carried from `self.frame` to frame `t` by `h`, predicted and
    /// corrected by the observation just made (`self.observed`, in frame t); the reported box
    /// is its mean clipped to the image.
    /// A track without one starts it at `previous` (its last observation, in the coordinates
    /// of `self.frame`).
    fn place(
        &mut self,
        previous: &Ltrb,
        h: &Homography,
        t: usize,
        frame: Option<(f32, f32)>,
        noise: Noise,
    ) {
        let start = match &self.placement {
            Some(kf) => kf.carried(h),
            None => BoxKalman::with_noise(previous, noise).carried(h),
        };
        let kf = match start {
            Some(mut kf) => {
                kf.predict(t - self.frame);
                kf.update(&self.observed);
                kf
            }
            None => BoxKalman::with_noise(&self.observed, noise),
        };
        self.reported = match frame {
            Some(image) => clipped(&kf.ltrb(), image),
            None => kf.ltrb(),
        };
        self.placement = Some(kf);
    }

    /// Records how the homography `h` (H(self.frame -> t)) and the image explained detection
    /// box `b` in frame `t` (see [`Self::cue`]); only matches one frame apart count (longer gaps
    /// mix in the object's own motion).
    pub fn record_cue(&mut self, b: &Ltrb, t: usize, h: &Homography, rate: f32) {
        if t != self.frame + 1 {
            return;
        }
        let Some(carried) = project_ltrb(h, &self.bbox) else {
            return;
        };
        let margin = crate::hmf::iou(&carried, b) - crate::hmf::iou(&self.bbox, b);
        if margin.is_finite() {
            self.cue += rate * (margin - self.cue);
        }
    }

    /// The track's box in frame `frame` (0-based) as a results line: the detection's box (or a
    /// coasted track's prediction), as the late decisions and the offline smoother take it.
    pub fn row(&self, frame: usize) -> TrackRow {
        TrackRow {
            frame: frame as u32 + 1,
            id: self.id,
            bbox: BoxLTWH::from_ltrb(&self.bbox),
            score: self.score,
            class: self.class,
        }
    }

    /// The track's reported box in frame `frame` (0-based) as a results line: with
    /// `filtered_boxes`, a matched track's filtered box ([`Self::reported`]).
    pub fn reported_row(&self, frame: usize) -> TrackRow {
        TrackRow {
            bbox: BoxLTWH::from_ltrb(&self.reported),
            ..self.row(frame)
        }
    }

    /// Adds an appearance descriptor seen under `view` to the view slots (empty: none).
    pub fn observe(&mut self, descriptor: Option<&[f32]>, view: (f32, f32), cfg: &SlotConfig) {
        if let Some(d) = descriptor.filter(|d| !d.is_empty()) {
            self.slots.update(d, view, cfg);
        }
    }
}
