//! The tracking core, ByteTrack's `update()` stage by stage on HMF: feed it each frame's
//! detections with H(t-1 -> t) (and, for VCIL, their appearance descriptors); it keeps the
//! tracks, their lifecycle and the homography chain that carries a track's box from the frame
//! where it was last seen into the current one.

use std::time::Instant;

use super::associate::{associate, associate_sparse, Assignment};
use super::config::{Duplicates, TrackerConfig};
use super::fit::box_fit;
use super::frame_input::FrameInput;
pub use super::frame_input::{FrameAppearance, MAX_PAIRS};
use super::kalman::BoxKalman;
use super::lifecycle::{Track, TrackState};
use super::similarity::{block, Scene, Sim};
use crate::appearance::Describer;
use crate::detection::Detection;
use crate::fhe::HomographyChain;
use crate::geometry::{project_ltrb, Homography, Ltrb};
use crate::gpu::Batch;
use crate::gpu::Compute;
use crate::hmf::Hmf;

/// Weight of a new match in a track's cue average ([`Track::cue`]): about the last ten matches.
const CUE_RATE: f32 = 0.1;

/// Whether a detection takes part in association: at least `low_score`, at least
/// `min_box_area`.
pub(super) fn takes_part(cfg: &TrackerConfig, d: &Detection) -> bool {
    d.score >= cfg.low_score && (d.bbox.width * d.bbox.height) as f32 >= cfg.min_box_area
}

/// Timings of one step, milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepTimes {
    /// The similarity matrix (HMF or IoU) and the appearance fusion.
    pub hmf: f64,
    /// The assignments of all stages.
    pub assign: f64,
}

/// The tracking core: feed it each frame's detections with H(t-1 -> t).
pub struct TrackerCore {
    /// The settings in use.
    pub cfg: TrackerConfig,
    pub(super) tracks: Vec<Track>,
    pub(super) chain: HomographyChain,
    pub(super) next_id: u32,
    pub(super) frame: Option<usize>,
    /// The HMF wrapper on this tracker's backend, made on first use.
    pub(super) hmf_kernels: Option<Hmf>,
    pub(super) output: Vec<Track>,
    /// Classes of the current frame's detections.
    pub(super) det_class: Vec<i32>,
    pub(super) frame_size: Option<(f32, f32)>,
    /// How often the detector nests one box in another (`duplicates = "auto"`).
    pub(super) duplicate_rate: super::duplicates::DuplicateRate,
    /// Offline: the detector measured before the first frame, for `birth_overlap_weak`
    /// ([`Self::measure_detector`]); `None` online.
    pub(super) premeasured: Option<super::duplicates::DuplicateRate>,
    /// Whether the tracks of shifted copies born before the detector was measured were swept
    /// (online, once: [`Self::sweep_copies`]).
    pub(super) copies_swept: bool,
    /// What became of the tracks started (`birth = "auto"`).
    pub(super) births: super::calibrate::BirthOutcomes,
    /// How alike the objects look (`appearance_threshold_auto`).
    pub(super) other_sims: super::appearance_trust::OtherSimilarities,
    /// How well coasting predicted the lost tracks found again.
    pub(super) coast_record: super::evidence::HitRecord,
    /// Whether matched tracks run the placement filter for their reported box (off where the
    /// outputs place boxes over whole tracks or a window and never read it).
    place_reported: bool,
    /// Timings of the last step.
    pub times: StepTimes,
}

impl TrackerCore {
    /// A core with no tracks yet.
    pub fn new(cfg: TrackerConfig) -> Self {
        let window = cfg.lost_buffer.max(cfg.offscreen_buffer) + 2;
        Self {
            cfg,
            tracks: Vec::new(),
            chain: HomographyChain::new(window),
            next_id: 1,
            frame: None,
            hmf_kernels: None,
            output: Vec::new(),
            det_class: Vec::new(),
            times: StepTimes::default(),
            frame_size: None,
            duplicate_rate: Default::default(),
            births: Default::default(),
            coast_record: Default::default(),
            other_sims: Default::default(),
            premeasured: None,
            copies_swept: false,
            place_reported: true,
        }
    }

    /// Whether matched tracks' reported boxes are placed by the placement filter (with
    /// `filtered_boxes`; on by default). Off, [`Track::reported`] is the detection's box and
    /// nothing else changes: for outputs that place boxes themselves.
    pub fn set_place_reported(&mut self, on: bool) {
        self.place_reported = on;
    }

    /// The frame size, so lost tracks out of view do not age (see `offscreen_buffer`).
    pub fn set_frame_size(&mut self, width: usize, height: usize) {
        self.frame_size = Some((width as f32, height as f32));
    }

    /// All live tracks (tracked, lost and tentative).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The tracks reported for the last frame stepped.
    pub fn output(&self) -> &[Track] {
        &self.output
    }

    /// The tracker as the similarity reads it.
    fn scene(&self) -> Scene<'_> {
        Scene {
            cfg: &self.cfg,
            tracks: &self.tracks,
            chain: &self.chain,
            det_class: &self.det_class,
            frame_size: self.frame_size,
            appearance_threshold: self.appearance_threshold(),
        }
    }

    /// H(s -> t) from the chain; the identity outside its window.
    fn between(&self, s: usize, t: usize) -> Homography {
        self.chain
            .between(s, t)
            .unwrap_or_else(Homography::identity)
    }

    /// The camera motion into frame `t` (the next to be stepped) from how the boxes moved: the
    /// tracks matched in the previous frame against the detections that take part (see
    /// [`super::box_motion`]); `None` without an agreeing estimate. `image` (the image's
    /// H(t-1 -> t)) is scored by the same boxes.
    pub fn camera_from_boxes(
        &self,
        t: usize,
        detections: &[Detection],
        image: Option<&Homography>,
    ) -> Option<super::box_motion::BoxMotion> {
        let src = super::box_motion::sources(&self.tracks, t, &self.cfg);
        let dst: Vec<_> = detections
            .iter()
            .filter(|d| takes_part(&self.cfg, d))
            .map(|d| super::box_motion::BoxPoint::of(&d.bbox.to_ltrb(), d.class))
            .collect();
        let (w, h) = self.frame_size.unwrap_or((1920.0, 1080.0));
        let diagonal = (w as f64).hypot(h as f64);
        super::box_motion::estimate(&src, &dst, diagonal, self.cfg.class_aware, image)
    }

    /// Processes frame `t` (0-based, in order) whose camera motion from the previous frame is
    /// `to_prev`. Returns the tracks reported for this frame.
    pub fn step(
        &mut self,
        compute: &Compute,
        t: usize,
        to_prev: &Homography,
        detections: &[Detection],
    ) -> crate::Result<&[Track]> {
        self.step_with_appearance(compute, t, to_prev, detections, None, (0.0, 0.0))
    }

    /// As [`Self::step`], with one appearance vector per detection (VCIL; an empty vector means
    /// none) and the camera's view of this frame (accumulated rotation, log zoom).
    pub fn step_with_appearance(
        &mut self,
        compute: &Compute,
        t: usize,
        to_prev: &Homography,
        detections: &[Detection],
        appearance: Option<&[Vec<f32>]>,
        view: (f32, f32),
    ) -> crate::Result<&[Track]> {
        let mut batch = Batch::new(compute, "track step");
        let appearance = match appearance {
            Some(a) => FrameAppearance::Ready(a),
            None => FrameAppearance::Off,
        };
        self.step_batched(
            compute, &mut batch, t, to_prev, detections, appearance, view,
        )
    }

    /// The next `frames` frames will not come (a live source dropped them): the next step's
    /// frame index is that many further on, so the motion model predicts over them and lost
    /// tracks age by them. Their homographies are the identity in the chain; the next frame's
    /// H(t-1 -> t) spans the whole gap.
    pub fn skip(&mut self, frames: usize) {
        if let Some(last) = self.frame {
            for k in 1..=frames {
                self.chain.push(last + k, &Homography::identity());
            }
            self.frame = Some(last + frames);
        }
    }

    /// As [`Self::step_with_appearance`], with the GPU work of the frame recorded into `batch`:
    /// descriptors recorded there by the caller and the HMF come back in one round trip.
    #[allow(clippy::too_many_arguments)]
    pub fn step_batched(
        &mut self,
        compute: &Compute,
        batch: &mut Batch,
        t: usize,
        to_prev: &Homography,
        detections: &[Detection],
        appearance: FrameAppearance<'_>,
        view: (f32, f32),
    ) -> crate::Result<&[Track]> {
        if let Some(last) = self.frame {
            if t != last + 1 {
                return Err(crate::Error::Input(format!(
                    "frame {t} out of order: expected frame {} (0-based, consecutive)",
                    last + 1
                )));
            }
        }
        let first = self.frame.is_none();
        let appearance = if self.cfg.vcil {
            appearance
        } else {
            FrameAppearance::Off
        };
        // Descriptors arriving with the batch live here for the rest of the step.
        let arrived: Vec<Vec<f32>>;
        self.chain.push(t, to_prev);
        self.frame = Some(t);
        let cfg = &self.cfg;
        let mut all: Vec<(usize, Ltrb)> = detections
            .iter()
            .enumerate()
            .filter(|(_, d)| takes_part(cfg, d))
            .map(|(i, d)| (i, d.bbox.to_ltrb()))
            .collect();
        // Measured with `on` too, so what is reported is the detector's share.
        let measuring = cfg.duplicates != Duplicates::Off && self.duplicate_rate.measuring();
        if cfg.duplicates == Duplicates::On || measuring || self.duplicates_on() {
            let keep = Self::distinct(&self.cfg, &mut self.duplicate_rate, detections, &all);
            if self.duplicates_on() {
                let mut k = keep.iter();
                all.retain(|_| *k.next().unwrap_or(&true));
            }
        }
        let mut input = FrameInput {
            t,
            detections,
            all,
            appearance: None,
            with_appearance: !matches!(appearance, FrameAppearance::Off),
            view,
        };
        self.det_class = detections.iter().map(|d| d.class).collect();
        let high_score = self.cfg.high_score;
        // Positions in `all` of the high- and low-score detections.
        let (high, low): (Vec<usize>, Vec<usize>) =
            (0..input.all.len()).partition(|&k| detections[input.all[k].0].score >= high_score);

        // One similarity matrix per frame (every track against every taking-part detection, one
        // GPU round trip); the stages below read their blocks of it. VCIL adds an appearance
        // bonus for the first stage.
        let t_hmf = Instant::now();
        let pairs = self.tracks.len() * input.all.len();
        if self.cfg.dense_association && pairs > MAX_PAIRS {
            return Err(crate::Error::Input(format!(
                "frame {}: {} tracks x {} detections = {pairs} pairs, more than the {MAX_PAIRS} the \
                 dense similarity matrix takes",
                t + 1,
                self.tracks.len(),
                input.all.len()
            )));
        }
        // Spelled out, not `self.scene()`: the HMF wrapper is borrowed mutably beside it.
        let appearance_threshold = self.appearance_threshold();
        let hmf = self.hmf_kernels.get_or_insert_with(|| Hmf::new(compute));
        let scene = Scene {
            cfg: &self.cfg,
            tracks: &self.tracks,
            chain: &self.chain,
            det_class: &self.det_class,
            frame_size: self.frame_size,
            appearance_threshold,
        };
        // With the sparse path, each track's motion prior for this frame (its updates start
        // from it); the dense path computes none.
        let (full, priors) = if self.cfg.dense_association {
            let every: Vec<usize> = (0..self.tracks.len()).collect();
            let m = scene.dense(hmf, batch, &every, &input.all, t)?;
            (Sim::Dense(m, input.all.len()), Vec::new())
        } else {
            let (sim, priors) = scene.sparse(hmf, batch, &input)?;
            (Sim::Sparse(sim), priors)
        };
        // The descriptors come with the frame's one round trip (run for HMF, or now).
        input.appearance = match appearance {
            FrameAppearance::Off => None,
            FrameAppearance::Ready(a) => Some(a),
            FrameAppearance::Pending(p) => {
                arrived = Describer::finish(batch, p)?;
                Some(&arrived)
            }
        };
        let fused = match (input.appearance, &full) {
            (None, _) => full.clone(),
            (Some(app), Sim::Dense(m, width)) => {
                Sim::Dense(self.scene().fuse_dense(m, &input, app), *width)
            }
            (Some(app), Sim::Sparse(pairs)) => {
                Sim::Sparse(self.scene().fuse_sparse(pairs, &input, app))
            }
        };
        let mut fused = fused;
        self.scene()
            .reappearance(&mut fused, &input, input.appearance);
        let hmf_ms = t_hmf.elapsed().as_secs_f64() * 1e3;
        let mut assign_ms = 0.0;

        // Stage 1: high-score detections against tracked and lost tracks.
        let pool = self.in_state(|s| s != TrackState::Tentative);
        let first_stage = self.stage(
            &fused,
            &pool,
            &high,
            self.cfg.match_high,
            &input,
            &priors,
            &mut assign_ms,
        )?;
        // Stage 2: low-score detections against the tracks tracked last frame and still unmatched.
        let rest: Vec<usize> = first_stage
            .unmatched_rows
            .iter()
            .map(|&r| pool[r])
            .filter(|&i| self.tracks[i].state == TrackState::Tracked)
            .collect();
        let second_stage = self.stage(
            &full,
            &rest,
            &low,
            self.cfg.match_low,
            &input,
            &priors,
            &mut assign_ms,
        )?;
        for &r in &second_stage.unmatched_rows {
            self.tracks[rest[r]].mark_lost();
        }
        // Tentative tracks against the high-score detections left; the unconfirmed go.
        let tentative = self.in_state(|s| s == TrackState::Tentative);
        let left: Vec<usize> = first_stage
            .unmatched_cols
            .iter()
            .map(|&c| high[c])
            .collect();
        let mut third_stage = self.stage(
            &full,
            &tentative,
            &left,
            self.cfg.match_tentative,
            &input,
            &priors,
            &mut assign_ms,
        )?;
        for &r in &third_stage.unmatched_rows {
            self.tracks[tentative[r]].mark_removed();
        }
        // New tracks from the confident detections still unmatched.
        let birth_score = self.birth_score();
        let mut candidates: Vec<usize> = std::mem::take(&mut third_stage.unmatched_cols);
        // A weak detector's neighbouring window beside an object (`birth_overlap_weak`): the
        // boxes matched this frame block births on them, and so do the births before, the
        // most confident first.
        let overlap = match self.shifted_copies() {
            true => self.cfg.birth_overlap_weak,
            false => 0.0,
        };
        // (Of any class: limited to the detection's class, held-out weakps lost 0.04 / 0.06 HOTA
        // offline / online.)
        let mut blockers: Vec<Ltrb> = Vec::new();
        if overlap > 0.0 {
            let matched = |a: &Assignment, cols: &[usize]| -> Vec<usize> {
                a.matches.iter().map(|&(_, c)| cols[c]).collect()
            };
            for k in matched(&first_stage, &high)
                .into_iter()
                .chain(matched(&second_stage, &low))
                .chain(matched(&third_stage, &left))
            {
                blockers.push(input.all[k].1);
            }
            let score = |c: &usize| detections[input.all[left[*c]].0].score;
            candidates.sort_by(|a, b| score(b).total_cmp(&score(a)));
        }
        for &c in &candidates {
            let (di, b) = input.all[left[c]];
            let det = &detections[di];
            if det.score < birth_score {
                continue;
            }
            if overlap > 0.0 {
                if blockers.iter().any(|o| crate::hmf::iou(o, &b) >= overlap) {
                    continue;
                }
                blockers.push(b);
            }
            let mut tr = Track::tentative(det, b, t);
            tr.detection = Some(di);
            tr.observe(input.descriptor(di), view, &self.cfg.slot_config());
            if first {
                tr.confirm(&mut self.next_id);
            }
            self.tracks.push(tr);
        }
        if overlap > 0.0 && !self.copies_swept {
            self.sweep_copies(t, overlap);
        }
        self.age_lost(t);
        self.count_births(t);
        self.tracks.retain(|tr| tr.state != TrackState::Removed);
        // Sized first: a track is large, and growing the vector would copy them again.
        let reported = |tr: &&Track| tr.state == TrackState::Tracked && tr.frame == t;
        let mut output = Vec::with_capacity(self.tracks.iter().filter(reported).count());
        output.extend(self.tracks.iter().filter(reported).cloned());
        self.output = output;
        self.add_coasting(t);
        self.times = StepTimes {
            hmf: hmf_ms,
            assign: assign_ms,
        };
        Ok(&self.output)
    }

    /// Indices of the tracks whose state passes `keep`.
    fn in_state(&self, keep: impl Fn(TrackState) -> bool) -> Vec<usize> {
        (0..self.tracks.len())
            .filter(|&i| keep(self.tracks[i].state))
            .collect()
    }

    /// One association stage: tracks `rows` (indices into the tracks) against the detections at
    /// positions `cols` of `input.all`, on `sim` (every track against `input.all`). Matched
    /// tracks are updated and observe the detection's appearance.
    #[allow(clippy::too_many_arguments)]
    fn stage(
        &mut self,
        sim: &Sim,
        rows: &[usize],
        cols: &[usize],
        min_similarity: f32,
        input: &FrameInput<'_>,
        priors: &[Option<BoxKalman>],
        assign_ms: &mut f64,
    ) -> crate::Result<Assignment> {
        let ta = Instant::now();
        let a = match sim {
            Sim::Dense(matrix, width) => {
                let block = block(matrix, *width, rows, cols);
                associate(&block, rows.len(), cols.len(), min_similarity)?
            }
            Sim::Sparse(sparse) => associate_sparse(sparse, rows, cols, min_similarity)?,
        };
        *assign_ms += ta.elapsed().as_secs_f64() * 1e3;
        let slot_cfg = self.cfg.slot_config();
        // Each matched track's update is its own (the assignment is one-to-one): in parallel,
        // each in the same order of operations as one at a time; the tracks confirmed now take
        // their identities afterwards, in match order, as they would one at a time.
        // (A track's prior is of its state before this frame: each track is matched in one
        // stage at most, and no track is added or removed between the similarity and here.)
        let mut todo: Vec<Option<(usize, Homography)>> = vec![None; self.tracks.len()];
        let mut needs_id = Vec::with_capacity(a.matches.len());
        for (k, &(r, _)) in a.matches.iter().enumerate() {
            let tr = &self.tracks[rows[r]];
            needs_id.push(tr.state == TrackState::Tentative || tr.id == 0);
            todo[rows[r]] = Some((k, self.between(tr.frame, input.t)));
        }
        // How alike the objects look: each confident match's similarity to the others paired
        // with its track (before its views learn this frame's detection).
        if self.cfg.appearance_threshold_auto && !self.other_sims.settled() {
            for &(r, c) in &a.matches {
                self.measure_alike(sim, rows[r], cols[c], input);
            }
        }
        // How well coasting would have placed the lost tracks found again now.
        for &(r, c) in &a.matches {
            let b = input.all[cols[c]].1;
            self.record_coasting(rows[r], input.t, &b);
        }
        let (cfg, frame_size, place) = (&self.cfg, self.frame_size, self.place_reported);
        use rayon::prelude::*;
        let priors = (priors.len() == self.tracks.len()).then_some(priors);
        self.tracks
            .par_iter_mut()
            .zip(todo.par_iter())
            .enumerate()
            .with_min_len(64)
            .for_each(|(i, (tr, todo))| {
                let Some((k, h)) = todo else {
                    return;
                };
                let prior = priors.and_then(|p| p[i].as_ref());
                let (di, b) = input.all[cols[a.matches[*k].1]];
                // How well the detection's box fits the track's last box carried here (only
                // looked at when the setting is on).
                let fit = if cfg.appearance_fit > 0.0 {
                    project_ltrb(h, &tr.bbox).map_or(1.0, |p| box_fit(&p, &b))
                } else {
                    1.0
                };
                if cfg.hmf {
                    tr.record_cue(&b, input.t, h, CUE_RATE);
                }
                // The identity is given below.
                let mut unnumbered = 0;
                tr.update_from_prior(
                    &input.detections[di],
                    b,
                    input.t,
                    h,
                    prior,
                    frame_size,
                    cfg,
                    place,
                    &mut unnumbered,
                );
                tr.detection = Some(di);
                // A loose or partial box describes background: it does not teach the view slots.
                if fit >= cfg.appearance_fit {
                    tr.observe(input.descriptor(di), input.view, &slot_cfg);
                }
            });
        for (&(r, _), needs) in a.matches.iter().zip(needs_id) {
            if needs {
                self.tracks[rows[r]].id = self.next_id;
                self.next_id += 1;
            }
        }
        Ok(a)
    }
}
