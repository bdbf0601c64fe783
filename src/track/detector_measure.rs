//! What the tracking core measures of its detector, and what it decides from it: the birth
//! threshold (`track.birth = "auto"`, see [`super::calibrate`]), duplicates (`track.duplicates`)
//! and shifted copies beside the objects (`track.birth_overlap_weak`, see
//! [`super::duplicates`]) — offline measured before the first frame, online as the frames come.

use super::config::{Birth, Duplicates, TrackerConfig};
use super::core::{takes_part, TrackerCore};
use super::lifecycle::{Track, TrackState};
use crate::detection::Detection;
use crate::geometry::Ltrb;

impl TrackerCore {
    /// The score a detection needs to start a track now: `new_track_score`, raised by the
    /// calibration to the detector with `birth = "auto"` (see [`super::calibrate`]).
    pub fn birth_score(&self) -> f32 {
        match self.cfg.birth {
            Birth::Fixed => self.cfg.new_track_score,
            Birth::Auto => self.births.birth_threshold(self.cfg.new_track_score),
        }
    }

    /// Whether duplicate detections are left out now: `on`, or `auto` and the detector was
    /// measured to make them.
    pub fn duplicates_on(&self) -> bool {
        match self.cfg.duplicates {
            Duplicates::On => true,
            Duplicates::Off => false,
            Duplicates::Auto => self.duplicate_rate.makes_duplicates(),
        }
    }

    /// Online, once, in the frame the detector is first found to make shifted copies
    /// (`birth_overlap_weak`): the tracks its copies started in the frames the measurement
    /// needed (every object of the first frames is new, so nothing held them back) go — of two
    /// tracks matched in frame `t` whose boxes overlap at IoU `overlap` or more, the one with
    /// fewer matches, or else the less confident detection. Offline the detector was measured
    /// before the first frame and there is nothing to sweep.
    pub(super) fn sweep_copies(&mut self, t: usize, overlap: f32) {
        self.copies_swept = true;
        if self.premeasured.is_some() {
            return;
        }
        let mut matched: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| {
                let tr = &self.tracks[i];
                tr.state != TrackState::Removed && tr.frame == t && tr.detection.is_some()
            })
            .collect();
        let rank = |tr: &Track| (tr.hits, tr.score);
        matched.sort_by(|&a, &b| {
            let (ha, sa) = rank(&self.tracks[a]);
            let (hb, sb) = rank(&self.tracks[b]);
            hb.cmp(&ha).then(sb.total_cmp(&sa)).then(a.cmp(&b))
        });
        let mut kept: Vec<Ltrb> = Vec::new();
        for i in matched {
            let b = self.tracks[i].bbox;
            if kept.iter().any(|k| crate::hmf::iou(k, &b) >= overlap) {
                self.tracks[i].mark_removed();
            } else {
                kept.push(b);
            }
        }
    }

    /// Which of a frame's taking-part boxes (`all`: positions in `detections` and boxes) are
    /// distinct (not duplicates: [`super::duplicates::keep_distinct`]), the frame counted in
    /// `rate` while it is still measuring.
    pub(super) fn distinct(
        cfg: &TrackerConfig,
        rate: &mut super::duplicates::DuplicateRate,
        detections: &[Detection],
        all: &[(usize, Ltrb)],
    ) -> Vec<bool> {
        let boxes: Vec<Ltrb> = all.iter().map(|a| a.1).collect();
        let scores: Vec<f32> = all.iter().map(|a| detections[a.0].score).collect();
        let classes: Vec<i32> = all.iter().map(|a| detections[a.0].class).collect();
        let keep =
            super::duplicates::keep_distinct(&boxes, &scores, &classes, cfg.duplicate_overlap);
        if cfg.duplicates != Duplicates::Off && rate.measuring() {
            rate.observe(&keep);
            let near = super::duplicates::shifted_neighbours(&boxes, &scores, &classes, &keep);
            rate.observe_neighbours(near);
        }
        keep
    }

    /// Offline, before the first step: the detector measured on the sequence's first frames
    /// (until the measurement is final, 3000 boxes) for `birth_overlap_weak`, so that where it
    /// makes shifted copies their births are held back from the first frame on, where every
    /// object is new (the copies born there lasted as long as their objects). `duplicates`
    /// keeps its own measurement, made as the frames come, as online.
    pub fn measure_detector<'d>(&mut self, frames: impl IntoIterator<Item = &'d [Detection]>) {
        if self.cfg.duplicates == Duplicates::Off || self.cfg.birth_overlap_weak <= 0.0 {
            return;
        }
        let mut rate = super::duplicates::DuplicateRate::default();
        for detections in frames {
            if !rate.measuring() {
                break;
            }
            let all: Vec<(usize, Ltrb)> = detections
                .iter()
                .enumerate()
                .filter(|(_, d)| takes_part(&self.cfg, d))
                .map(|(i, d)| (i, d.bbox.to_ltrb()))
                .collect();
            Self::distinct(&self.cfg, &mut rate, detections, &all);
        }
        self.premeasured = Some(rate);
    }

    /// Whether births beside matched boxes are held back: `birth_overlap_weak` above 0 and the
    /// detector measured to make duplicates and shifted copies — offline on its first 3000
    /// boxes before the first frame ([`Self::measure_detector`]), online as the frames come
    /// (with `duplicates` on).
    pub fn shifted_copies(&self) -> bool {
        let rate = &self.duplicate_rate;
        self.cfg.birth_overlap_weak > 0.0
            && match &self.premeasured {
                Some(p) => {
                    self.cfg.duplicates != Duplicates::Off
                        && (self.cfg.duplicates == Duplicates::On || p.makes_duplicates())
                        && p.makes_shifted_copies()
                }
                None => self.duplicates_on() && rate.makes_shifted_copies(),
            }
    }

    /// The share of the detector's distinct boxes measured with a shifted neighbour (offline,
    /// before the first frame; online, so far).
    pub fn neighbour_share(&self) -> f64 {
        match &self.premeasured {
            Some(p) => p.neighbour_share(),
            None => self.duplicate_rate.neighbour_share(),
        }
    }

    /// The share of the detector's boxes measured as duplicates so far (`duplicates = "auto"`).
    pub fn duplicate_share(&self) -> f64 {
        self.duplicate_rate.share()
    }

    /// `birth = "auto"`: what became of each confirmed track's birth, once known — real at
    /// [`super::calibrate::REAL_HITS`] matches; not worth it when removed before, or lost for
    /// longer than it was matched (a flicker is judged in a few frames, not `lost_buffer`).
    pub(super) fn count_births(&mut self, t: usize) {
        if self.cfg.birth != Birth::Auto || !self.births.measuring() {
            return;
        }
        let floor = self.cfg.new_track_score;
        for tr in &mut self.tracks {
            if tr.id == 0 || tr.birth_counted {
                continue;
            }
            let real = tr.hits >= super::calibrate::REAL_HITS;
            let gone = tr.state == TrackState::Removed
                || (tr.state == TrackState::Lost && t - tr.frame > tr.hits as usize);
            if real || gone {
                tr.birth_counted = true;
                self.births.record(tr.born_score, real, floor);
            }
        }
    }
}
