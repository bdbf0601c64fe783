//! Every threshold of the tracker, in one struct: the `[track]` table of the settings file
//! ([`crate::Config`]).

use serde::{Deserialize, Serialize};

/// Association, lifecycle and VCIL settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Detections at or above this score take part in the first association stage.
    #[serde(alias = "track_high_thresh")]
    pub high_score: f32,
    /// Detections below this score are ignored; those between it and `high_score` take part
    /// in the second stage.
    #[serde(alias = "track_low_thresh")]
    pub low_score: f32,
    /// An unmatched high-score detection starts a track only at or above this score.
    #[serde(alias = "new_track_thresh")]
    pub new_track_score: f32,
    /// Births calibrated to the detector: `auto` raises the birth threshold above
    /// `new_track_score` to the lowest score at which the tracks started so far became real (5
    /// matches) at least half the time, measured as births resolve (from 40 outcomes, final at
    /// 1000; see `track::calibrate`); `fixed`: `new_track_score` as it is.
    pub birth: Birth,
    /// First stage: smallest HMF (IoU) of an accepted match.
    pub match_high: f32,
    /// Second stage (low-score detections): smallest HMF of an accepted match.
    pub match_low: f32,
    /// Tentative tracks: smallest HMF of an accepted match.
    pub match_tentative: f32,
    /// Frames a lost track is kept for re-identification, counting only frames in which its
    /// projected box is inside the view ...
    #[serde(alias = "track_buffer")]
    pub lost_buffer: usize,
    /// ... and at most this many frames in all (the camera may come back to an object that left
    /// the view; 0 counts every lost frame, as ByteTrack does).
    pub offscreen_buffer: usize,
    /// Project boxes through the homographies (HMF); false is plain IoU (ByteTrack).
    pub hmf: bool,
    /// With `hmf`: where the image's camera motion is a stand-in (a failed key estimate, a
    /// derived frame without guided matches) or there are no frames, the camera motion from
    /// the boxes (a similarity fitted to where the tracks were predicted and the detections
    /// they land on; see `track::box_motion`); false keeps the stand-in.
    pub box_motion: bool,
    /// Offline, with `box_motion`: before the boxes are placed, the camera motion the boxes gave
    /// refit from the whole tracks (each detection where its track's neighbouring detections
    /// put it) and smoothed over time between a jerky camera's kicks (`run::camera_path`);
    /// false keeps it as tracked. Frames whose motion the image measured are changed only
    /// where the image's record says its motion is worse than the boxes', or where the boxes
    /// gave the motion of at least a tenth of the frames.
    pub camera_path: bool,
    /// Constant-velocity motion in stabilized coordinates (camera motion removed).
    pub velocity: bool,
    /// The velocity moves a lost track's predicted box for at most this many frames (a noisy
    /// velocity extrapolated over a long gap drifts away from the object).
    pub velocity_horizon: usize,
    /// Gain of the velocity update (alpha-beta filter, used when `kalman` is off): 0 keeps
    /// the old velocity.
    pub velocity_gain: f32,
    /// Estimate the velocity with a Kalman filter (constant velocity over box centre and size,
    /// noise proportional to the box size, state carried through the homographies) instead of
    /// the alpha-beta filter.
    pub kalman: bool,
    /// With `kalman`: a pair whose squared Mahalanobis distance (4 degrees of freedom) from the
    /// track's predicted state exceeds this is not matched (9.49 is the 95% point); 0 turns
    /// the gate off.
    pub motion_gate: f32,
    /// With `kalman`: motion consistency added to a pair's HMF, this weight times
    /// 1 - distance / gate (the 95% point without a gate), at least 0 — so close to the
    /// prediction beats far from it when two neighbours overlap one detection.
    pub motion_weight: f32,
    /// With `kalman`: after a gap, re-run the filter along a straight path from the last
    /// observation to the new one (OC-SORT's observation-centric re-update), so the coasted
    /// frames do not ruin the velocity.
    pub reupdate: bool,
    /// A lost track's predicted box grows by this fraction per lost frame (position
    /// uncertainty), so re-identification tolerates drift.
    pub lost_growth: f32,
    /// Tracks match only detections of their own class.
    pub class_aware: bool,
    /// Detections with a smaller area (pixels) are ignored.
    pub min_box_area: f32,
    /// Duplicate detections: a detection whose box and a higher-scored one of its class overlap
    /// by at least `duplicate_overlap` of the smaller box (a part beside the whole, a loose box
    /// around a tight one, as weak detectors give) takes no part in association or birth.
    /// `auto`: only when the detector is measured to make them (more than 5% of its first
    /// 500-3000 boxes are such duplicates; see `track::duplicates`); `on`; `off`.
    pub duplicates: Duplicates,
    /// What counts as a duplicate (see `duplicates`): the share of the smaller box covered.
    pub duplicate_overlap: f32,
    /// Weight of the detection box against the motion prediction in a matched track's box
    /// (with the alpha-beta velocity, `kalman` off; the Kalman path keeps the detection box).
    pub box_smoothing: f32,
    /// Report boxes where the motion model places them (in the stabilized view), not where the
    /// detector drew them: online, a matched track's filtered box; with `--latency N`, a
    /// fixed-lag smoother over the N frames; offline, a smoother over the whole track, which
    /// also fills its gaps. Boxes are clipped to the image. Off: the detections' boxes. Only
    /// with `hmf`: without homographies there is no stabilized view, and smoothing in the
    /// image follows the camera's motion (held-out `--no-hmf` lost up to 3.3 HOTA with it).
    pub filtered_boxes: bool,
    /// With `filtered_boxes`, online: how far (box sizes per frame, standard deviation) the
    /// true box may move or change size from the constant-velocity path in one frame ...
    pub placement_position: f32,
    /// ... the same for the smoothers (offline, and `--latency N`): they see the detections
    /// after a frame too, so they can trust the path more without lagging behind a turn ...
    pub smoother_position: f32,
    /// ... how fast (box sizes per frame per frame) its velocity may change ...
    pub placement_velocity: f32,
    /// ... and how far (box sizes) a detection may be from the true box.
    pub placement_measurement: f32,
    /// Offline: fill gaps of at most this many frames inside a track by interpolating its box
    /// in stabilized coordinates (both ends projected into the missing frame), also over the
    /// boxes it coasted through; 0 turns it off. Online with `--latency N`, the gaps found again
    /// within the N frames, up to this length.
    pub interpolate_gaps: usize,
    /// Gaps filled and lost tracks coasted only as far as the track has earned: two frames of
    /// gap filled (offline) or coasted (online) per frame the track was matched in — a false track a weak detector's flicker started,
    /// seen three times, is not carried through thirty frames.
    pub earned_gaps: bool,
    /// Offline: a whole track matched to fewer detections than this is left out of the results
    /// (a false track a weak detector's flicker started); 0 keeps every track.
    pub min_track_hits: usize,
    /// Offline, with `min_track_hits` 0: where the detector is measured to make duplicate
    /// boxes (`duplicates` leaves them out: a weak detector's parts and loose copies), a whole
    /// track matched to fewer detections than this is left out (its false tracks on clutter
    /// and flicker); 0 keeps every track. Detectors without duplicates keep every track.
    pub min_track_hits_weak: usize,
    /// Offline, where the detector is measured to make duplicate boxes (as
    /// `min_track_hits_weak`): a whole track none of whose detections scored at least this is
    /// left out (a weak detector's clutter fires for many frames and reaches any number of
    /// matches, but a flat-scored detector's seldom with a confident score); 0 (the default)
    /// turns it off. Online unchanged. Not a default: on dev at 0.8 weak +3.1 and cityweak +4.5
    /// HOTA, but the ranked-score scenes -0.8 to -1.05 (their low-scored objects go).
    pub confirm_score_weak: f32,
    /// Where the detector is measured to make duplicate boxes (`duplicates` on) and shifted
    /// copies of them (more than 10% of its first 3000 distinct boxes have a higher-scored box of
    /// their class beside them at IoU 0.3-0.6; see `track::duplicates`): an unmatched detection
    /// whose box overlaps, at IoU at least this, a detection matched to a track in the same
    /// frame or one that started a track there (the most confident start first) starts no
    /// track — a weak detector's shifted copy beside an object (a tile seam's or a sliding
    /// window's neighbour, not nested in it, so `duplicates` keeps it); 0 turns it off.
    pub birth_overlap_weak: f32,
    /// VCIL: fuse view-slot appearance similarity into the first stage and re-identify lost
    /// tracks by appearance near where they were.
    pub vcil: bool,
    /// A matched detection updates its track's view slots only when its box fits the track's
    /// (the smaller area over the larger, the track's last box carried into the frame) by at
    /// least this: a loose box or a part describes background or half the object; 0 (the
    /// default) lets every match update them.
    pub appearance_fit: f32,
    /// The built-in descriptor (no `--embeddings`) is not used in a frame whose luminance
    /// spread (standard deviation, 0-255, over every fourth pixel of every fourth row) is below
    /// this: a dark or flat picture (night, open water) describes noise, not objects; 0 (the
    /// default) uses it in every frame.
    pub appearance_min_contrast: f32,
    /// Weight of the appearance bonus added to HMF.
    pub appearance_weight: f32,
    /// Appearance similarity below this adds nothing.
    pub appearance_threshold: f32,
    /// The appearance threshold raised to fit the sequence where its objects look alike
    /// (`track::appearance_trust`): the similarity of confidently matched tracks to the other
    /// detections paired with them is measured over the first 2,000 such pairs, and where
    /// more than half of them are above `appearance_threshold` (a dark or featureless picture,
    /// crowds dressed alike, loose boxes around background) the threshold rises to the
    /// similarity only half of them reach. Never lowered. Off by default.
    pub appearance_threshold_auto: bool,
    /// Appearance counts only for pairs with at least this HMF (appearance alone never matches
    /// boxes far apart) ...
    pub appearance_gate: f32,
    /// ... or, for a lost track, a detection whose centre is within this many box diagonals of
    /// the track's projected centre (growing by `reid_growth` per lost frame).
    pub reid_radius: f32,
    /// Growth of the re-identification radius per lost frame, box diagonals.
    pub reid_growth: f32,
    /// Growth of the re-identification radius per lost frame by the track's own speed in the
    /// stabilized view (this many times the distance it moved a frame): a parked car lost for
    /// a while is looked for where it stood, a running one as far as it may have run.
    pub reid_speed: f32,
    /// Centre the re-identification radius where the track's motion predicts it (up to
    /// `velocity_horizon` frames) instead of where it was last seen.
    pub reid_at_prediction: bool,
    /// Re-appearance, motion: a lost track is matched only to a detection within this squared
    /// Mahalanobis distance of its motion prediction (4 degrees of freedom; the prediction's
    /// uncertainty, and so the gate, grows with the frames it was lost); 0 turns it off.
    pub reappear_gate: f32,
    /// Re-appearance, appearance: a lost track with views is matched only to a detection whose
    /// appearance similarity to them is at least this; 0 turns it off.
    pub reappear_appearance: f32,
    /// A track whose own matches the image explains better than the homography (its
    /// `Track::cue` below `-image_fallback_margin`) is also scored by plain image-space
    /// IoU, a pair taking the larger of that and HMF, and its motion model (which predicts in
    /// the homography's stabilized view) neither gates nor adds to its pairs: where the scene is
    /// not a plane association leans on the image, where the homography is right on HMF.
    pub image_fallback: bool,
    /// How much better (IoU) the image must have explained a track's matches, on average, for
    /// the fallback.
    pub image_fallback_margin: f32,
    /// VCIL view slots per track.
    pub slots: usize,
    /// Temperature of the softmax attention over a track's view slots.
    pub slot_temperature: f32,
    /// Moving-average weight of a new descriptor in its view slot.
    pub slot_momentum: f32,
    /// A descriptor at least this similar to the nearest view's slot updates that slot.
    pub slot_same_view: f32,
    /// Views closer than this (radians of rotation, or log-scale units) are the same view.
    pub slot_view_radius: f32,
    /// Online: a confirmed track lost for at most this many frames is still reported, its box
    /// predicted (moved by its velocity in stabilized coordinates, projected into the current
    /// frame) and its score 0 to mark it predicted, while its centre stays in view. Offline
    /// (and online with a latency), a coasted box is replaced by the interpolation when the
    /// track is found again within `interpolate_gaps` frames. 0 turns it off.
    pub coast_frames: usize,
    /// Coasting, and offline the filling of gaps, only as far as it has been measured to hit
    /// in this sequence (`track::evidence`): online, where the confirmed lost tracks found
    /// again show that coasting's box would have missed the detection (IoU below 0.5) more than
    /// 70% of the time from some lost age on (at least 20 found again in the ages around it),
    /// coasting stops before that age; offline, gaps are filled only up to the length at which
    /// the interpolation, tried on detections left out of their own tracks, still hits. A
    /// camera model or a motion the constant velocity does not fit (a walking camera, people
    /// turning) turns those rows into false positives; off (the default), `coast_frames` and
    /// `interpolate_gaps` alone decide.
    pub coast_evidence: bool,
    /// Score every track against every detection (the dense matrix and one assignment per
    /// stage) instead of the broad phase and per-component assignments. The results are the
    /// same (tests compare them); the dense path costs N x M and is kept as the reference.
    pub dense_association: bool,
    /// `lost_buffer` in seconds instead of frames: when set, it replaces `lost_buffer` scaled by
    /// each sequence's frame rate.
    pub lost_buffer_s: Option<f32>,
    /// `offscreen_buffer` in seconds instead of frames: when set, it replaces
    /// `offscreen_buffer` scaled by each sequence's frame rate.
    pub offscreen_buffer_s: Option<f32>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            high_score: 0.5,
            low_score: 0.1,
            new_track_score: 0.6,
            birth: Birth::Auto,
            match_high: 0.2,
            match_low: 0.5,
            match_tentative: 0.3,
            // Dev seeds 21-22 (std / occl / traffic scenes, 960x540, 90 frames), with the Kalman
            // model and the motion term: 30 -> 60 frames moved IDSW offline 67 -> 62, 137 -> 121,
            // 769 -> 763 and HOTA by +0.01 / +0.08 / +0.03 (online +0.00 / +0.08 / -0.07).
            lost_buffer: 60,
            offscreen_buffer: 150,
            hmf: true,
            // On by measurement: held-out seeds 1001-1002 of the six presets (960x540, 90
            // frames), offline HOTA 76.27 -> 76.55, IDSW 97 -> 81; online 75.20 -> 75.39.
            velocity: true,
            velocity_gain: 0.3,
            // Chosen on the dev seeds 21-22 of the std / occl / traffic scenes (scripts/heldout.sh
            // dev), offline / online HOTA: alpha-beta 76.21 / 75.03, 59.72 / 53.80, 56.82 / 53.56;
            // Kalman (horizon 30) 76.34 / 75.68, 59.87 / 56.06, 57.65 / 55.45.
            kalman: true,
            // A gate hurt everywhere it was tried (9.49: traffic offline 57.57 -> 54.72; 50:
            // slightly positive alone, negative with the motion term): off.
            motion_gate: 0.0,
            // 0 / 0.2 / 0.5 / 1.0 on the dev seeds, offline HOTA traffic 57.65 / 58.00 / 57.95 /
            // 58.05, IDSW 855 / 800 / 769 / 811; occl online 56.06 / 56.34 / 56.44 / 56.46.
            motion_weight: 0.5,
            // Neutral on the dev seeds (traffic offline 57.56 with, 57.59 without); kept for
            // long gaps, where a coasted velocity drifts most.
            reupdate: true,
            // With the alpha-beta filter 3 was best on the hard detector (its velocity is noisy);
            // with the Kalman filter, dev seeds 21-22, offline / online HOTA, horizon 3 / 30 /
            // 1000: std 76.20 / 76.34 / 76.33, occl online 55.95 / 56.06 / 56.07, traffic
            // offline 57.57 / 57.65 / 57.65.
            velocity_horizon: 30,
            lost_growth: 0.02,
            class_aware: true,
            min_box_area: 10.0,
            // Auto by measurement (issue 42): on the weak-detector held-out scenes it turns on
            // (HOTA +2.1 / +1.7 weak, +4.3 / +3.6 cityweak, offline / online) and on the nine
            // others it stays off (their duplicate share is 0-1.3%): their results unchanged.
            duplicates: Duplicates::Auto,
            duplicate_overlap: 0.8,
            box_smoothing: 0.0,
            // On by measurement (issue 32): dev seeds 21-22, nine scenes, HOTA and LocA rose on
            // every scene in both modes, MOTA, IDF1 and IDSW never worse (README, "Where boxes
            // are placed"; held-out there too).
            filtered_boxes: true,
            // Dev, online placement_position 0.05 / 0.02 / 0.01: the white-noise scenes gain
            // most at 0.01 (std 80.1 / 80.7 / 80.7 HOTA) but the correlated-noise ones least
            // (stdbias 77.2 / 77.1 / 77.1, citybias 62.7 / 62.6 / 62.6): the worst scene
            // decides, 0.05 (a causal filter that trusts the path lags behind turns).
            placement_position: 0.05,
            // Dev, offline 0.05 / 0.02 / 0.01: 0.01 best on all nine (std 84.1 / 85.2 / 85.3,
            // stdbias 79.1 / 79.3 / 79.4, citybias 66.0 / 66.4 / 66.5 HOTA).
            smoother_position: 0.01,
            placement_velocity: 0.00625,
            placement_measurement: 0.05,
            // Dev seeds 21-22, offline HOTA for 20 / 30 / 40 / 60 frames: std 76.39 / 76.33 /
            // 76.26 / 76.11, occl 59.92 / 61.11 / 61.42 / 61.46, traffic 57.98 / 58.47 / 58.46 /
            // 58.32: 30 takes nearly all of the gain on misses and costs least on std.
            interpolate_gaps: 30,
            earned_gaps: true,
            min_track_hits: 0,
            // Dev seeds 21-22, offline HOTA / MOTA at 5 / 8 / 12 against 0: weak +0.11 / +0.11
            // / -0.28 HOTA, cityweak +0.22 / +0.53 / +0.75, weakr +0.10 / +0.13 / +0.01,
            // cityweakr +0.16 / +0.37 / +0.37; MOTA +0.76 to +2.01, +1.23 to +4.82, +1.94 to
            // +7.91.
            // The worst scene decides: 8. Held out: every weak scene gains (docs/results.md).
            min_track_hits_weak: 8,
            confirm_score_weak: 0.0,
            // Dev seeds 21-22 at 0.3 / 0.5 (then for every weak detector, no gate): weakps +0.92
            // / +0.15 HOTA offline, the other weak scenes -0.16 to +0.07; behind the gate on
            // shifted copies, at 0.3, weakps +0.92 / +1.04 (MOTA +8.0 / +10.3), the other weak
            // scenes identical.
            birth_overlap_weak: 0.3,
            box_motion: true,
            camera_path: true,
            vcil: true,
            // Off: at 0.75 (dev seeds 21-22: +0.02 to +0.18 HOTA on the weak scenes) the
            // held-out seeds lost on 7 of 22 scene-modes (at most -0.07, weak online and city),
            // gained on 11 (at most +0.09, occl offline): not a default by the worst scene.
            appearance_fit: 0.0,
            // Off. Dev frames' spread (frames 1, 45, 90 of every sequence): night 10.3-12.2, water
            // 6.5-25.3, snow 27.7-59.9, the textured scenes 35.5-58.3. At 24, dev seeds 21-22:
            // night +0.39 / +0.11 HOTA, water +0.09 / +0.07, weakpnight +1.42 / +1.00, snow and
            // std identical; but held out night -0.25 / -0.11 and water -0.26 / -0.09 (weakpnight
            // +1.15 / +0.99, every other scene identical): not a default by the worst scene.
            appearance_min_contrast: 0.0,
            appearance_weight: 0.5,
            appearance_threshold: 0.8,
            // Off: dev (seeds 21-22) traffic +0.24 / +0.10 HOTA, cityweakr +0.06 / +0.15, but
            // cityweak online -0.09, city -0.06 / -0.03 (docs/results.md).
            appearance_threshold_auto: false,
            // Dev seeds 21-22, seven scenes, HOTA offline / online against 0.05: std +0.10 /
            // +0.08, occl +0.02 / 0.00, traffic +0.74 / +0.47, city +0.90 / +0.81, low +0.12 /
            // +0.13, fastbldg +1.66 / +1.40, downtown 0.00 / +0.02 (0.1 and 0.3 lower on most):
            // appearance on pairs that barely overlap took neighbours' identities.
            appearance_gate: 0.2,
            reid_radius: 1.0,
            reid_growth: 0.05,
            reid_speed: 0.0,
            // The 99.9% point of chi-square with 4 degrees of freedom. Dev (seeds 21-22), HOTA
            // off -> on, online: occl 58.77 -> 58.96, traffic 57.33 -> 58.48, city 58.55 ->
            // 59.35 ("taken after a gap" switches 540 -> 466 on traffic); offline: 62.56 ->
            // 62.77, 59.19 -> 60.72, 60.52 -> 61.39. 9.49 and 40 were each worse on two scenes.
            reappear_gate: 18.47,
            // 0.5: within 0.05 HOTA of off on every dev scene online (a take-over is rarely of
            // a different-looking object here); off.
            reappear_appearance: 0.0,
            reid_at_prediction: false,
            image_fallback: true,
            // Dev seeds 21-22, six scenes, HOTA against off: margin 0 lost 0.01-0.25 on every
            // scene (city online 59.26 -> 59.01); 0.05 within 0.00 of off on every scene and
            // mode (it fires only where a track's matches clearly contradict the homography).
            image_fallback_margin: 0.05,
            slots: 4,
            slot_temperature: 0.1,
            slot_momentum: 0.2,
            slot_same_view: 0.7,
            slot_view_radius: 0.35,
            // Dev seeds 21-22 with the Kalman model, online HOTA for 6 / 10 / 15 / 20 frames: std
            // 75.73 / 75.90 / 75.89 / 75.82, occl 56.44 / 57.89 / 58.60 / 58.76, traffic 55.94 /
            // 56.98 / 57.38 / 57.40 (MOTA peaks at 10, 15 is within 0.1 of it). Offline, coasting
            // with the coasted boxes replaced where the track is found again, against no
            // coasting (dev, HOTA): std 76.71 / 76.36, occl 62.56 / 61.13, traffic 59.19 / 58.47.
            coast_frames: 15,
            // Off: held out (seeds 1001-1002) online at a hit rate of 0.3 every scene within
            // 0.04 HOTA (city -0.04, MOTA up on the weak scenes), offline within 0.02; no
            // synthetic scene's coasting misses often enough to gain (docs/results.md).
            coast_evidence: false,
            dense_association: false,
            lost_buffer_s: None,
            offscreen_buffer_s: None,
        }
    }
}

/// Standard deviation of a new placement filter's velocity, box sizes per frame.
pub const PLACEMENT_INITIAL_VELOCITY: f64 = 0.5;

/// Names users know from ByteTrack and BoT-SORT that mean the same as HomView's (`[track]`
/// keys, accepted in files and by `--set`). ByteTrack's `match_thresh` is not among them: it
/// bounds the cost 1 - IoU, the inverse of `match_high`.
pub const ALIASES: [(&str, &str); 4] = [
    ("track_high_thresh", "high_score"),
    ("track_low_thresh", "low_score"),
    ("new_track_thresh", "new_track_score"),
    ("track_buffer", "lost_buffer"),
];

impl TrackerConfig {
    /// The settings for a sequence at `fps` frames per second: the buffers given in seconds
    /// (`lost_buffer_s`, `offscreen_buffer_s`) become frames.
    pub fn for_frame_rate(&self, fps: f32) -> Self {
        let mut c = self.clone();
        let frames = |s: f32| (s * fps).round().max(0.0) as usize;
        if let Some(s) = self.lost_buffer_s {
            c.lost_buffer = frames(s);
        }
        if let Some(s) = self.offscreen_buffer_s {
            c.offscreen_buffer = frames(s);
        }
        c
    }

    /// The online placement filter's noise, when boxes are reported filtered
    /// (`filtered_boxes`, with `hmf`).
    pub fn placement_noise(&self) -> Option<super::kalman::Noise> {
        self.noise_with(self.placement_position)
    }

    /// The smoothers' noise (offline and over a latency window), with `filtered_boxes` and
    /// `hmf`.
    pub fn smoother_noise(&self) -> Option<super::kalman::Noise> {
        self.noise_with(self.smoother_position)
    }

    fn noise_with(&self, position: f32) -> Option<super::kalman::Noise> {
        (self.filtered_boxes && self.hmf).then_some(super::kalman::Noise {
            position: position as f64,
            velocity: self.placement_velocity as f64,
            measurement: self.placement_measurement as f64,
            // Wide: a track's first boxes are placed by the detections that follow, not
            // pulled towards standing still (half a box per frame is a fast car).
            initial_velocity: PLACEMENT_INITIAL_VELOCITY,
        })
    }

    /// The view-slot settings (VCIL).
    pub fn slot_config(&self) -> crate::appearance::slots::SlotConfig {
        crate::appearance::slots::SlotConfig {
            slots: self.slots,
            temperature: self.slot_temperature,
            momentum: self.slot_momentum,
            same_view_similarity: self.slot_same_view,
            view_radius: self.slot_view_radius,
        }
    }
}

/// Whether duplicate detections are left out (`track.duplicates`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Duplicates {
    /// When the detector is measured to make them.
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

/// With `track.earned_gaps`: the frames a track may have filled or coasted per frame it was
/// matched in. Dev seeds 21-22: offline HOTA of weak / cityweak with 1, 2, 3: 41.15 / 40.64,
/// 41.58 / 40.60, 41.52 / 40.23 (1 lost 0.3 on weak against no rule); online coasting with 1
/// and 2 against no rule: occl 62.94 / 63.20 against 63.20, citybias 62.47 / 62.59 against
/// 62.65, downtown 67.79 / 67.96 against 67.93, weak 35.38 / 35.41 against 35.02.
pub const EARNED_FRAMES_PER_MATCH: usize = 2;

/// How the birth threshold is chosen (`track.birth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Birth {
    /// Calibrated to the detector's scores, `new_track_score` the floor.
    Auto,
    /// `new_track_score`.
    Fixed,
}

/// `[link]`: offline tracklet linking across gaps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkConfig {
    /// Join tracks across gaps after the frame-by-frame pass (offline runs only).
    pub enabled: bool,
    /// Longest gap, in frames, a link may bridge.
    pub max_gap: usize,
    /// Largest distance between a track's predicted centre and the other track's centre, in
    /// box diagonals, over a gap of one frame.
    pub gate: f32,
    /// What the gate grows by per frame of gap (the object's own motion is unknown there).
    pub gate_growth: f32,
    /// Frames over which a track's velocity at its end (or start) is measured.
    pub velocity_frames: usize,
    /// Largest ratio between the two tracks' box areas (after carrying one into the other's
    /// frame).
    pub max_area_ratio: f32,
    /// Also cut every track where it was not matched for a frame or more, and let the pieces
    /// be linked again like any other: a track that took over another object after a gap is
    /// undone when the pieces' motion says so.
    pub split_at_gaps: bool,
    /// What a piece's own continuation costs relative to another link at the same distance
    /// (below 1: the frame-by-frame pass is trusted unless the motion clearly disagrees).
    pub keep_bias: f32,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            // Dev seeds 21-22, offline HOTA on / off: std 76.34 / 76.36, occl 61.13 / 61.13,
            // traffic 58.47 / 58.47 (0-2 links a sequence: the switches there are exchanges
            // between two living tracks, not broken tracks); held-out 1001-1002 -0.01 to -0.03
            // HOTA. No gain measured: off until scenes where tracks break show one.
            enabled: false,
            max_gap: 90,
            gate: 0.5,
            gate_growth: 0.05,
            velocity_frames: 10,
            max_area_ratio: 2.0,
            // Dev seeds 21-22, offline HOTA / IDSW with / without cutting at gaps (keep_bias 0.5):
            // occl 59.76 / 357 against 61.13 / 118, traffic 58.48 / 876 against 58.47 / 772:
            // motion alone re-decides worse than the frame-by-frame pass (which had HMF and
            // appearance), so off.
            split_at_gaps: false,
            keep_bias: 0.5,
        }
    }
}
