//! Lost tracks between their last match and their removal: reported with a predicted box while
//! they coast online, aged while lost, removed once lost too long.

use super::core::TrackerCore;
use super::lifecycle::{centre, TrackState};
use crate::geometry::{project_ltrb, Ltrb};

impl TrackerCore {
    /// Online coasting: confirmed tracks lost for at most `coast_frames` frames (and matched at
    /// least 3 times, so a false start is not extended; with `earned_gaps` for no more than
    /// [`super::config::EARNED_FRAMES_PER_MATCH`] frames per match) are reported with their predicted box
    /// and score 0 while the box's centre is in view.
    pub(super) fn add_coasting(&mut self, t: usize) {
        let mut n = self.cfg.coast_frames;
        if self.cfg.coast_evidence {
            n = self.coast_record.horizon(n);
        }
        if n == 0 {
            return;
        }
        let Some((w, h)) = self.frame_size else {
            return;
        };
        for tr in &self.tracks {
            let earned = if self.cfg.earned_gaps {
                n.min(super::config::EARNED_FRAMES_PER_MATCH * tr.hits as usize)
            } else {
                n
            };
            if tr.state != TrackState::Lost || tr.id == 0 || tr.hits < 3 || t - tr.frame > earned {
                continue;
            }
            let Some(b) = self.coasted_box(tr, t) else {
                continue;
            };
            let c = centre(&b);
            if !(c.0 >= 0.0 && c.1 >= 0.0 && c.0 < w && c.1 < h) {
                continue;
            }
            let mut out = tr.clone();
            out.bbox = b;
            out.reported = b;
            out.score = 0.0;
            out.detection = None;
            self.output.push(out);
        }
    }

    /// The lost age coasting stops at now when the evidence cut it below `coast_frames`
    /// (`track.coast_evidence`); `None` when it did not.
    pub fn coasting_cut_to(&self) -> Option<usize> {
        let n = self.cfg.coast_frames;
        let h = self.coast_record.horizon(n);
        (self.cfg.coast_evidence && h < n).then_some(h)
    }

    /// Counts track `i`, matched in frame `t` to detection box `b`, in the coasting record when
    /// it was a confirmed lost track coasting would have reported (matched at least 3 times).
    pub(super) fn record_coasting(&mut self, i: usize, t: usize, b: &Ltrb) {
        let tr = &self.tracks[i];
        if tr.state != TrackState::Lost || tr.id == 0 || tr.hits < 3 {
            return;
        }
        if let Some(p) = self.coasted_box(tr, t) {
            let hit = crate::hmf::iou(&p, b) >= 0.5;
            self.coast_record.add(t - tr.frame, hit);
        }
    }

    /// Where a lost track `tr` is reported in frame `t` while it coasts: its last box moved by
    /// its velocity (up to `velocity_horizon` frames) and carried into frame `t`.
    pub(super) fn coasted_box(&self, tr: &super::lifecycle::Track, t: usize) -> Option<Ltrb> {
        let gap = ((t - tr.frame) as f32).min(self.cfg.velocity_horizon as f32);
        let mut own = tr.bbox;
        if self.cfg.velocity {
            for k in 0..4 {
                own[k] += if k % 2 == 0 {
                    tr.velocity.0
                } else {
                    tr.velocity.1
                } * gap;
            }
        }
        self.chain
            .between(tr.frame, t)
            .and_then(|hh| project_ltrb(&hh, &own))
    }

    /// Lost tracks age; those lost too long are removed. With `offscreen_buffer`, only frames in
    /// which the lost track's box projects into the view count against `lost_buffer`.
    pub(super) fn age_lost(&mut self, t: usize) {
        let (lost_buffer, offscreen) = (self.cfg.lost_buffer, self.cfg.offscreen_buffer);
        for i in 0..self.tracks.len() {
            if self.tracks[i].state != TrackState::Lost {
                continue;
            }
            let tr = &self.tracks[i];
            let in_view = match (offscreen, self.frame_size) {
                (0, _) | (_, None) => true,
                (_, Some((w, h))) => self
                    .chain
                    .between(tr.frame, t)
                    .and_then(|hh| project_ltrb(&hh, &tr.bbox))
                    .is_none_or(|b| b[2] > 0.0 && b[3] > 0.0 && b[0] < w && b[1] < h),
            };
            let tr = &mut self.tracks[i];
            if in_view {
                tr.lost_in_view += 1;
            }
            if tr.lost_in_view as usize > lost_buffer || t - tr.frame > lost_buffer.max(offscreen) {
                tr.mark_removed();
            }
        }
    }
}
