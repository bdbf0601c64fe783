//! The similarity of one frame's tracks and detections, beside the stage logic of
//! the tracking core: the dense HMF (or IoU) matrix, the sparse candidate pairs of the broad phase
//! ([`super::broad`]) with the same values wherever those are not 0, the motion model's gate
//! and term, and VCIL's appearance bonus. It reads the tracker through a [`Scene`] and computes
//! HMF through the backend-neutral [`Hmf`] wrapper.

use super::broad::{grow, union, DetectionGrid};
use super::config::TrackerConfig;
use super::frame_input::{FrameInput, MAX_PAIRS};
use super::kalman::{BoxKalman, PreparedGate, CHI2_95_4DOF};
use super::lifecycle::{border_extended, centre, Track, TrackState};
use crate::fhe::HomographyChain;
use crate::geometry::{project_ltrb, Homography, Ltrb};
use crate::gpu::{Batch, GpuError};
use crate::hmf::{iou, Hmf, TrackInput};

/// Per track, its candidate pairs (position in the frame's detections, similarity) ascending.
pub(super) type SparseSim = Vec<Vec<(usize, f32)>>;

/// Similarities of every track against the frame's taking-part detections: a dense row-major
/// matrix (`dense_association`, the reference path) or, per track, its candidate pairs
/// (position in `all`, similarity) ascending; a pair not listed has similarity 0.
#[derive(Clone)]
pub(super) enum Sim {
    Dense(Vec<f32>, usize),
    Sparse(SparseSim),
}

/// The block of `m` (row-major, `width` columns) at `rows` x `cols`.
pub(super) fn block(m: &[f32], width: usize, rows: &[usize], cols: &[usize]) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows.len() * cols.len());
    for &r in rows {
        for &c in cols {
            out.push(m[r * width + c]);
        }
    }
    out
}

/// What the similarity reads of the tracker for one frame.
pub(super) struct Scene<'a> {
    /// The settings.
    pub cfg: &'a TrackerConfig,
    /// Every track.
    pub tracks: &'a [Track],
    /// The homographies between recent frames.
    pub chain: &'a HomographyChain,
    /// Classes of the frame's detections.
    pub det_class: &'a [i32],
    /// The frame's (width, height), when known: boxes cut by its border are compared with
    /// the motion model at their restored extent.
    pub frame_size: Option<(f32, f32)>,
    /// The appearance threshold in use (`appearance_threshold`, or higher where
    /// `appearance_threshold_auto` measured the objects to look alike).
    pub appearance_threshold: f32,
}

impl Scene<'_> {
    /// H(s -> t) from the chain; the identity outside its window.
    fn between(&self, s: usize, t: usize) -> Homography {
        self.chain
            .between(s, t)
            .unwrap_or_else(Homography::identity)
    }

    /// The HMF (or plain IoU) matrix of tracks `idx` against `dets` in frame `t`; zero across
    /// classes when tracks are class-aware.
    pub fn dense(
        &self,
        hmf: &mut Hmf,
        batch: &mut Batch,
        idx: &[usize],
        dets: &[(usize, Ltrb)],
        t: usize,
    ) -> Result<Vec<f32>, GpuError> {
        let (nt, nd) = (idx.len(), dets.len());
        if nt == 0 || nd == 0 {
            return Ok(Vec::new());
        }
        let boxes: Vec<Ltrb> = dets.iter().map(|d| d.1).collect();
        // H(s -> t) of each track, for HMF and for the motion model's prediction.
        let hs: Vec<Homography> = idx
            .iter()
            .map(|&i| self.between(self.tracks[i].frame, t))
            .collect();
        let mut sim = if self.cfg.hmf {
            let inputs: Vec<TrackInput> = idx
                .iter()
                .zip(&hs)
                .map(|(&i, h)| TrackInput::new(self.tracks[i].predicted_own(t, self.cfg), h))
                .collect();
            let pending = hmf.matrix(batch, &inputs, &boxes)?;
            crate::hmf::finish(batch, pending)?
        } else {
            let mut m = Vec::with_capacity(nt * nd);
            for &i in idx {
                let p = self.tracks[i].predicted_own(t, self.cfg);
                for b in &boxes {
                    m.push(iou(&p, b));
                }
            }
            m
        };
        for (r, &i) in idx.iter().enumerate() {
            if self.image_fallback(&self.tracks[i]) {
                let p = self.tracks[i].predicted_own(t, self.cfg);
                for (c, b) in boxes.iter().enumerate() {
                    sim[r * nd + c] = sim[r * nd + c].max(iou(&p, b));
                }
            }
        }
        for (r, (&i, h)) in idx.iter().zip(&hs).enumerate() {
            if let Some(prior) = self.motion_prior_for(&self.tracks[i], t, h) {
                for (c, b) in boxes.iter().enumerate() {
                    sim[r * nd + c] = self.motion_adjusted(Some(&prior), b, sim[r * nd + c]);
                }
            }
        }
        if self.cfg.class_aware {
            for (r, &i) in idx.iter().enumerate() {
                for (c, d) in dets.iter().enumerate() {
                    if self.tracks[i].class != self.det_class[d.0] {
                        sim[r * nd + c] = 0.0;
                    }
                }
            }
        }
        Ok(sim)
    }

    /// Whether track `tr` is also scored by image-space IoU, without the motion model's gate,
    /// term and re-appearance gate: its own matches say the image explains its motion better
    /// than the homography (see `track.image_fallback`).
    pub fn image_fallback(&self, tr: &Track) -> bool {
        self.cfg.hmf && self.cfg.image_fallback && tr.cue < -self.cfg.image_fallback_margin
    }

    /// Track `tr`'s motion-model prediction for frame `t` (`h`: H(tr.frame -> t)) when the gate
    /// or the motion term is on (`kalman` and `motion_gate` or `motion_weight`), else `None`.
    pub fn motion_prior_for(&self, tr: &Track, t: usize, h: &Homography) -> Option<BoxKalman> {
        let on = self.cfg.kalman && (self.cfg.motion_gate > 0.0 || self.cfg.motion_weight > 0.0);
        // The prediction lives in the homography's stabilized view: for a track the homography
        // explains badly, it carries the homography's error, so neither gate nor term applies.
        if on && !self.image_fallback(tr) {
            tr.motion_prior(t, h)
        } else {
            None
        }
    }

    /// A pair's similarity `sim` (HMF) after the motion gate (0 beyond it) and raised by
    /// `motion_weight` times the motion consistency. Pairs that do not overlap stay 0.
    pub fn motion_adjusted(&self, prior: Option<&BoxKalman>, b: &Ltrb, sim: f32) -> f32 {
        if sim <= 0.0 {
            return sim;
        }
        self.motion_adjusted_by(prior.map(BoxKalman::prepared).as_ref(), b, sim)
    }

    /// [`Self::motion_adjusted`] with the prior prepared once for all of a track's pairs.
    fn motion_adjusted_by(&self, prior: Option<&PreparedGate<'_>>, b: &Ltrb, sim: f32) -> f32 {
        let Some(p) = prior else {
            return sim;
        };
        if sim <= 0.0 {
            return sim;
        }
        let gate = self.cfg.motion_gate;
        let d2 = p.distance2(&border_extended(b, &p.ltrb(), self.frame_size));
        if gate > 0.0 && d2 > gate {
            return 0.0;
        }
        // Consistency from 1 (on the prediction) to 0 (at the gate, or at the 95% point
        // without one).
        let scale = if gate > 0.0 { gate } else { CHI2_95_4DOF };
        sim + self.cfg.motion_weight * (1.0 - d2 / scale).max(0.0)
    }

    /// Appearance bonus on the HMF matrix (rows: every track; columns: `input.all`): only where
    /// HMF says the boxes are near, or, for a lost track, near its projected centre.
    pub fn fuse_dense(&self, full: &[f32], input: &FrameInput<'_>, app: &[Vec<f32>]) -> Vec<f32> {
        let slot_cfg = self.cfg.slot_config();
        let na = input.all.len();
        let mut out = full.to_vec();
        for (r, tr) in self.tracks.iter().enumerate() {
            if tr.slots.slots.is_empty() {
                continue;
            }
            let gate = self.lost_gate(tr, input.t);
            for (c, &(di, b)) in input.all.iter().enumerate() {
                let hmf = full[r * na + c];
                if let Some(bonus) =
                    self.appearance_bonus(tr, gate, input.t, di, &b, hmf, app, &slot_cfg)
                {
                    out[r * na + c] += bonus;
                }
            }
        }
        out
    }

    /// A lost track's centre projected into frame `t` (where it was last seen, or with
    /// `reid_at_prediction` where its motion puts it) and its box diagonal: where it may be
    /// re-identified by appearance. `None` for other tracks.
    pub fn lost_gate(&self, tr: &Track, t: usize) -> Option<((f32, f32), f32)> {
        if tr.state != TrackState::Lost {
            return None;
        }
        let h = self.chain.between(tr.frame, t)?;
        let b = project_ltrb(&h, &tr.bbox)?;
        let diag = ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt();
        let c = if self.cfg.reid_at_prediction {
            centre(&project_ltrb(&h, &tr.predicted_own(t, self.cfg))?)
        } else {
            centre(&b)
        };
        Some((c, diag))
    }

    /// How far from [`Self::lost_gate`]'s centre (box diagonal `diag`) a detection may be
    /// re-identified as lost track `tr` in frame `t`, pixels: `reid_radius` diagonals, growing
    /// each lost frame by `reid_growth` diagonals and by `reid_speed` times the track's speed.
    pub fn reid_reach(&self, tr: &Track, t: usize, diag: f32) -> f32 {
        let cfg = &self.cfg;
        let gap = (t - tr.frame) as f32;
        let speed = tr.velocity.0.hypot(tr.velocity.1);
        diag * (cfg.reid_radius + cfg.reid_growth * gap) + cfg.reid_speed * speed * gap
    }

    /// VCIL's bonus for track `tr` and detection `di` (box `b`, similarity `hmf`) in frame `t`:
    /// only where HMF says the boxes are near or, for a lost track, near its projected centre
    /// (`gate`, from [`Self::lost_gate`]).
    #[allow(clippy::too_many_arguments)]
    pub fn appearance_bonus(
        &self,
        tr: &Track,
        gate: Option<((f32, f32), f32)>,
        t: usize,
        di: usize,
        b: &Ltrb,
        hmf: f32,
        app: &[Vec<f32>],
        slot_cfg: &crate::appearance::slots::SlotConfig,
    ) -> Option<f32> {
        let cfg = &self.cfg;
        let d = app.get(di).filter(|d| !d.is_empty())?;
        if cfg.class_aware && tr.class != self.det_class[di] {
            return None;
        }
        let near = hmf >= cfg.appearance_gate
            || gate.is_some_and(|(pc, diag)| {
                let dc = centre(b);
                let dist = ((dc.0 - pc.0).powi(2) + (dc.1 - pc.1).powi(2)).sqrt();
                dist <= self.reid_reach(tr, t, diag)
            });
        if !near {
            return None;
        }
        let sim = tr.slots.similarity(d, slot_cfg)?;
        let threshold = self.appearance_threshold;
        let bonus = ((sim - threshold) / (1.0 - threshold)).clamp(0.0, 1.0);
        Some(cfg.appearance_weight * bonus)
    }

    /// The broad phase and the similarity of every candidate pair (see [`super::broad`]): the
    /// same values as [`Self::dense`]'s matrix where they are not 0. Beside it, each track's
    /// motion prior as [`Self::motion_prior_for`] gives it (the Kalman state carried and
    /// predicted into this frame), which a matched track's update starts from instead of
    /// carrying and predicting it again.
    pub fn sparse(
        &self,
        hmf: &mut Hmf,
        batch: &mut Batch,
        input: &FrameInput<'_>,
    ) -> crate::Result<(SparseSim, Vec<Option<BoxKalman>>)> {
        let t = input.t;
        let boxes: Vec<Ltrb> = input.all.iter().map(|d| d.1).collect();
        let grid = DetectionGrid::new(&boxes);
        let cfg = &self.cfg;
        let reid = cfg.vcil && input.with_appearance;
        // Each track's prior, region and candidates are its own: data-parallel (in track
        // order, each thread with its own scratch for the grid), the same lists as one at a time.
        use rayon::prelude::*;
        let per_track: Vec<(Option<BoxKalman>, Vec<usize>, Option<TrackInput>)> = self
            .tracks
            .par_iter()
            .enumerate()
            .with_min_len(64)
            .map_init(Vec::new, |seen, (k, tr)| {
                let h = self
                    .chain
                    .between(tr.frame, t)
                    .unwrap_or_else(Homography::identity);
                let prior = self.motion_prior_for(tr, t, &h);
                let own = tr.predicted_own(t, cfg);
                // Where the track's box can overlap a detection; grown a little so float rounding
                // at touching edges cannot drop a pair.
                let region = if cfg.hmf {
                    project_ltrb(&h, &own)
                } else {
                    Some(own)
                }
                .map(|b| grow(&b, 1.0 + 0.01 * (b[2] - b[0]).max(b[3] - b[1])));
                // Scored by image IoU too: its own box in the image can overlap detections.
                let region = match region {
                    Some(r) if self.image_fallback(tr) => Some(union(
                        &r,
                        &grow(&own, 1.0 + 0.01 * (own[2] - own[0]).max(own[3] - own[1])),
                    )),
                    r => r,
                };
                // A lost track with views may be re-identified near its projected centre.
                let region = match (
                    region,
                    reid && tr.state == TrackState::Lost && !tr.slots.slots.is_empty(),
                ) {
                    (Some(r), true) => match self.lost_gate(tr, t) {
                        Some((c, diag)) => {
                            let rad = self.reid_reach(tr, t, diag) * 1.01 + 1.0;
                            Some(union(&r, &[c.0 - rad, c.1 - rad, c.0 + rad, c.1 + rad]))
                        }
                        None => Some(r),
                    },
                    (r, _) => r,
                };
                let mut list = grid.query(region.as_ref(), seen, k as u32 + 1);
                if cfg.class_aware {
                    list.retain(|&c| self.det_class[input.all[c].0] == tr.class);
                }
                let hmf_input = cfg.hmf.then(|| TrackInput::new(own, &h));
                (prior, list, hmf_input)
            })
            .collect();
        let mut candidates: Vec<Vec<usize>> = Vec::with_capacity(per_track.len());
        let mut inputs = Vec::with_capacity(per_track.len());
        let mut priors = Vec::with_capacity(per_track.len());
        for (prior, list, hmf_input) in per_track {
            priors.push(prior);
            candidates.push(list);
            inputs.extend(hmf_input);
        }
        let total: usize = candidates.iter().map(Vec::len).sum();
        if total > MAX_PAIRS {
            return Err(crate::Error::Input(format!(
                "frame {}: {total} candidate pairs, more than {MAX_PAIRS} (memory bound)",
                t + 1
            )));
        }
        let values: Vec<f32> = if cfg.hmf {
            let pairs: Vec<(u32, u32)> = candidates
                .iter()
                .enumerate()
                .flat_map(|(i, l)| l.iter().map(move |&c| (i as u32, c as u32)))
                .collect();
            let pending = hmf.pairs(batch, &inputs, &boxes, &pairs)?;
            crate::hmf::finish(batch, pending)?
        } else {
            let mut v = Vec::with_capacity(total);
            for (i, l) in candidates.iter().enumerate() {
                let p = self.tracks[i].predicted_own(t, self.cfg);
                v.extend(l.iter().map(|&c| iou(&p, &boxes[c])));
            }
            v
        };
        // Track k's values start where the lists before it end; each track's pairs are then
        // adjusted on their own (data-parallel, in track order).
        let mut starts = Vec::with_capacity(candidates.len());
        let mut at = 0;
        for l in &candidates {
            starts.push(at);
            at += l.len();
        }
        let sims = candidates
            .into_par_iter()
            .zip(priors.par_iter())
            .zip(starts)
            .enumerate()
            .with_min_len(64)
            .map(|(k, ((l, prior), start))| {
                let tr = &self.tracks[k];
                let image = self.image_fallback(tr).then(|| tr.predicted_own(t, cfg));
                let gate = prior.as_ref().map(BoxKalman::prepared);
                l.into_iter()
                    .enumerate()
                    .map(|(j, c)| {
                        let mut sim = values.get(start + j).copied().unwrap_or(0.0);
                        if let Some(p) = &image {
                            sim = sim.max(iou(p, &boxes[c]));
                        }
                        (c, self.motion_adjusted_by(gate.as_ref(), &boxes[c], sim))
                    })
                    .collect()
            })
            .collect();
        Ok((sims, priors))
    }

    /// The re-appearance check on `sim` (rows: every track; columns: `input.all`): a lost
    /// track's pair is set to 0 beyond `reappear_gate` of its motion prediction (whose
    /// uncertainty grows with the frames lost) or below `reappear_appearance` of its views, so
    /// a neighbour's detection does not take it over. Other tracks' pairs are left as they are.
    pub fn reappearance(&self, sim: &mut Sim, input: &FrameInput<'_>, app: Option<&[Vec<f32>]>) {
        let cfg = self.cfg;
        if cfg.reappear_gate <= 0.0 && cfg.reappear_appearance <= 0.0 {
            return;
        }
        let slot_cfg = cfg.slot_config();
        let t = input.t;
        // A lost track's motion prediction, when it gates (see `motion_prior_for` for when its
        // stabilized view is not trusted); `None` for a track that is not lost.
        let prior_of = |tr: &Track| -> Option<Option<BoxKalman>> {
            if tr.state != TrackState::Lost {
                return None;
            }
            Some(
                if cfg.kalman && cfg.reappear_gate > 0.0 && !self.image_fallback(tr) {
                    tr.motion_prior(t, &self.between(tr.frame, t))
                } else {
                    None
                },
            )
        };
        let keep = |tr: &Track, prior: Option<&PreparedGate<'_>>, c: usize| -> bool {
            let (di, b) = input.all[c];
            if let Some(p) = prior {
                let d2 = p.distance2(&border_extended(&b, &p.ltrb(), self.frame_size));
                if d2 > cfg.reappear_gate {
                    return false;
                }
            }
            if cfg.reappear_appearance > 0.0 {
                let d = app.and_then(|a| a.get(di)).filter(|d| !d.is_empty());
                if let Some(s) = d.and_then(|d| tr.slots.similarity(d, &slot_cfg)) {
                    return s >= cfg.reappear_appearance;
                }
            }
            true
        };
        match sim {
            Sim::Dense(m, width) => {
                for (r, tr) in self.tracks.iter().enumerate() {
                    let Some(prior) = prior_of(tr) else {
                        continue;
                    };
                    let gate = prior.as_ref().map(BoxKalman::prepared);
                    for c in 0..*width {
                        if m[r * *width + c] > 0.0 && !keep(tr, gate.as_ref(), c) {
                            m[r * *width + c] = 0.0;
                        }
                    }
                }
            }
            // Each track's pairs are its own: data-parallel, the same values as one at a time.
            Sim::Sparse(pairs) => {
                use rayon::prelude::*;
                pairs
                    .par_iter_mut()
                    .zip(self.tracks.par_iter())
                    .with_min_len(64)
                    .for_each(|(row, tr)| {
                        let Some(prior) = prior_of(tr) else {
                            return;
                        };
                        let gate = prior.as_ref().map(BoxKalman::prepared);
                        for e in row.iter_mut() {
                            if e.1 > 0.0 && !keep(tr, gate.as_ref(), e.0) {
                                e.1 = 0.0;
                            }
                        }
                    });
            }
        }
    }

    /// [`Self::fuse_dense`] on the candidate pairs.
    pub fn fuse_sparse(
        &self,
        full: &SparseSim,
        input: &FrameInput<'_>,
        app: &[Vec<f32>],
    ) -> SparseSim {
        let slot_cfg = self.cfg.slot_config();
        // Each track's pairs are its own: data-parallel, the same values as one at a time.
        use rayon::prelude::*;
        full.par_iter()
            .zip(self.tracks.par_iter())
            .with_min_len(64)
            .map(|(pairs, tr)| {
                let mut row = pairs.clone();
                if tr.slots.slots.is_empty() {
                    return row;
                }
                let gate = self.lost_gate(tr, input.t);
                for entry in row.iter_mut() {
                    let (di, b) = input.all[entry.0];
                    if let Some(bonus) =
                        self.appearance_bonus(tr, gate, input.t, di, &b, entry.1, app, &slot_cfg)
                    {
                        entry.1 += bonus;
                    }
                }
                row
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detection::Detection;
    use crate::geometry::BoxLTWH;

    /// A track lost since frame 10, its box 30 x 40 (diagonal 50), moving `speed` px a frame.
    fn lost_track(speed: f32) -> Track {
        let det = Detection {
            frame: 11,
            bbox: BoxLTWH {
                left: 100.0,
                top: 100.0,
                width: 30.0,
                height: 40.0,
            },
            score: 0.9,
            class: 1,
        };
        let mut tr = Track::tentative(&det, det.bbox.to_ltrb(), 10);
        tr.state = TrackState::Lost;
        tr.velocity = (0.6 * speed, 0.8 * speed);
        tr
    }

    #[test]
    fn the_reidentification_reach_grows_with_the_lost_tracks_own_speed() {
        let mut chain = HomographyChain::new(64);
        for t in 0..=30 {
            chain.push(t, &Homography::identity());
        }
        let mut cfg = TrackerConfig {
            reid_radius: 1.0,
            reid_growth: 0.0,
            reid_speed: 1.0,
            ..Default::default()
        };
        let reach = |cfg: &TrackerConfig, tr: &Track, t: usize| {
            let scene = Scene {
                cfg,
                tracks: std::slice::from_ref(tr),
                chain: &chain,
                det_class: &[],
                frame_size: None,
                appearance_threshold: cfg.appearance_threshold,
            };
            let (_, diag) = scene.lost_gate(tr, t).expect("lost, in the chain");
            assert!((diag - 50.0).abs() < 1e-3, "{diag}");
            scene.reid_reach(tr, t, diag)
        };
        let (parked, running) = (lost_track(0.0), lost_track(5.0));
        // A parked car is looked for where it stood, however long it was lost; a running one
        // as far as it may have run (5 px a frame for 20 frames beyond one diagonal).
        assert_eq!(reach(&cfg, &parked, 30), 50.0);
        assert!((reach(&cfg, &running, 30) - 150.0).abs() < 1e-3);
        assert!((reach(&cfg, &running, 11) - 55.0).abs() < 1e-3);
        // The fixed growth adds its diagonals a frame to both.
        cfg.reid_growth = 0.05;
        assert!((reach(&cfg, &parked, 30) - 100.0).abs() < 1e-3);
        assert!((reach(&cfg, &running, 30) - 200.0).abs() < 1e-3);
    }
}
