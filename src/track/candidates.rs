//! The sparse similarity of one frame: the broad phase's candidate pairs ([`super::broad`])
//! scored by HMF (or IoU) and the VCIL bonus — the same values as the dense matrix wherever
//! those are not 0.

use super::broad::{grow, union, DetectionGrid};
use super::core::{FrameInput, TrackerCore, MAX_PAIRS};
use super::lifecycle::TrackState;
use crate::geometry::{project_ltrb, Homography, Ltrb};
use crate::gpu::Compute;
use crate::hmf::{iou, TrackInput};

/// Per track, its candidate pairs (position in the frame's detections, similarity) ascending.
pub(super) type SparseSim = Vec<Vec<(usize, f32)>>;

impl TrackerCore {
    /// The broad phase and the similarity of every candidate pair (see [`super::broad`]): the
    /// same values as [`Self::similarity`]'s matrix where they are not 0.
    pub(super) fn sparse_similarity(
        &mut self,
        compute: &Compute,
        batch: &mut crate::gpu::Batch,
        input: &FrameInput<'_>,
    ) -> crate::Result<SparseSim> {
        let t = input.t;
        let boxes: Vec<Ltrb> = input.all.iter().map(|d| d.1).collect();
        let grid = DetectionGrid::new(&boxes);
        let cfg = &self.cfg;
        let reid = cfg.vcil && input.with_appearance;
        let mut seen = Vec::new();
        let mut candidates: Vec<Vec<usize>> = Vec::with_capacity(self.tracks.len());
        let mut inputs = Vec::with_capacity(self.tracks.len());
        let mut priors = Vec::with_capacity(self.tracks.len());
        for (k, tr) in self.tracks.iter().enumerate() {
            let h = self
                .chain
                .between(tr.frame, t)
                .unwrap_or_else(Homography::identity);
            priors.push(self.motion_prior_for(tr, t, &h));
            let own = tr.predicted_own(t, cfg);
            // Where the track's box can overlap a detection; grown a little so float rounding
            // at touching edges cannot drop a pair.
            let region = if cfg.hmf {
                project_ltrb(&h, &own)
            } else {
                Some(own)
            }
            .map(|b| grow(&b, 1.0 + 0.01 * (b[2] - b[0]).max(b[3] - b[1])));
            // A lost track with views may be re-identified near its projected centre.
            let region = match (
                region,
                reid && tr.state == TrackState::Lost && !tr.slots.slots.is_empty(),
            ) {
                (Some(r), true) => match self.lost_gate(tr, t) {
                    Some((c, diag)) => {
                        let gap = (t - tr.frame) as f32;
                        let rad = diag * (cfg.reid_radius + cfg.reid_growth * gap) * 1.01 + 1.0;
                        Some(union(&r, &[c.0 - rad, c.1 - rad, c.0 + rad, c.1 + rad]))
                    }
                    None => Some(r),
                },
                (r, _) => r,
            };
            let mut list = grid.query(region.as_ref(), &mut seen, k as u32 + 1);
            if cfg.class_aware {
                list.retain(|&c| self.det_class[input.all[c].0] == tr.class);
            }
            candidates.push(list);
            if cfg.hmf {
                inputs.push(TrackInput::new(own, &h));
            }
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
            let hmf = self
                .hmf_kernels
                .get_or_insert_with(|| crate::hmf::Hmf::new(compute));
            let pending = hmf.pairs(batch, &inputs, &boxes, &pairs)?;
            crate::hmf::finish(batch, pending)?
        } else {
            let mut v = Vec::with_capacity(total);
            for (i, l) in candidates.iter().enumerate() {
                let p = self.tracks[i].predicted_own(t, &self.cfg);
                v.extend(l.iter().map(|&c| iou(&p, &boxes[c])));
            }
            v
        };
        let mut v = values.into_iter();
        Ok(candidates
            .into_iter()
            .zip(priors)
            .map(|(l, prior)| {
                l.into_iter()
                    .map(|c| {
                        let sim = v.next().unwrap_or(0.0);
                        (c, self.motion_adjusted(prior.as_ref(), &boxes[c], sim))
                    })
                    .collect()
            })
            .collect())
    }

    /// [`Self::fuse_appearance`] on the candidate pairs.
    pub(super) fn fuse_appearance_sparse(
        &self,
        full: &SparseSim,
        input: &FrameInput<'_>,
        app: &[Vec<f32>],
    ) -> SparseSim {
        let slot_cfg = self.cfg.slot_config();
        let mut out = full.to_vec();
        for (r, tr) in self.tracks.iter().enumerate() {
            if tr.slots.slots.is_empty() {
                continue;
            }
            let gate = self.lost_gate(tr, input.t);
            for entry in out[r].iter_mut() {
                let (di, b) = input.all[entry.0];
                if let Some(bonus) =
                    self.appearance_bonus(tr, gate, input.t, di, &b, entry.1, app, &slot_cfg)
                {
                    entry.1 += bonus;
                }
            }
        }
        out
    }
}
