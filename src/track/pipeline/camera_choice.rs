//! Which camera motion a frame of the pipeline takes: the image's as FHE measured it, or the
//! boxes' where the image's is a stand-in or the boxes judge it wrong (the rules themselves are
//! in [`crate::track::motion_choice`]).

use std::time::Instant;

use super::Pipeline;
use crate::detection::Detection;
use crate::fhe::{FrameDiag, Source};
use crate::geometry::Homography;
use crate::track::motion_choice::{
    boxes_contradict_image, boxes_hold, corner_disagreement, halfway, image_misses_its_pairs,
    median_object_size, HALFWAY_MAX_DISAGREEMENT, LOW_KEY_SUPPORT,
};

impl Pipeline<'_> {
    /// Where the image's camera motion for frame `index` is a stand-in (or there are no
    /// pixels), the motion the boxes give instead, when they agree on one
    /// ([`crate::track::core::TrackerCore::camera_from_boxes`]); said in the diagnostics as [`Source::Boxes`].
    pub(super) fn boxes_where_pixels_fail(
        &mut self,
        index: usize,
        to_prev: Homography,
        diag: Option<FrameDiag>,
        detections: &[Detection],
    ) -> (Homography, Option<FrameDiag>, f64) {
        let Some(mut d) = diag else {
            return (to_prev, diag, 0.0);
        };
        if d.source.is_key() {
            self.last_key_support = d.key_support;
        }
        if !self.core.cfg.box_motion || index == 0 {
            return (to_prev, diag, 0.0);
        }
        let fallback = d.source.is_fallback();
        // Judged by the key estimate it comes from: one that does not explain the ground near
        // the boxes (water, snow: its features are on the objects) is not trusted over them.
        let key_support = match d.key_support {
            Some(s) => Some(s),
            None if self.atomic && d.source.is_derived() => self.last_key_support,
            None => None,
        };
        let unsupported = key_support.is_some_and(|s| s < LOW_KEY_SUPPORT);
        // The boxes judge a measured motion by the tracks' predictions, which a stand-in in the
        // frame before (a motion neither measured nor from the boxes) has corrupted: no
        // judgement then (the walking 2,000 crowd: a wrong derived frame, then a key frame
        // whose own error cancels it; replacing the second alone cost 6 HOTA).
        if !fallback && self.last_stand_in {
            return (to_prev, diag, 0.0);
        }
        let t0 = Instant::now();
        let image = (!fallback).then_some(&to_prev);
        let motion = self.core.camera_from_boxes(index, detections, image);
        // The image's record over the frames before this one (a night picture's motion misses
        // the boxes' pairs a little on every frame, rarely enough for one frame to say so).
        let record_favours_boxes = self.image_record.favours_boxes();
        if let Some(m) = &motion {
            self.image_record.add(m);
        }
        match motion {
            // A measured image motion stays unless the boxes contradict it (it explains far
            // fewer of them than theirs does) or its record says the boxes are better.
            Some(m)
                if !(fallback
                    || boxes_contradict_image(&m)
                    || unsupported && boxes_hold(&m)
                    || record_favours_boxes && image_misses_its_pairs(&m)) =>
            {
                // Online, where the image has failed often, the motion half way to the boxes'
                // (held out night +0.84 HOTA, snow +0.15, water +0.04, textured scenes and the
                // walking crowd unchanged). Offline the camera path refits the frames after
                // tracking instead: there the average cost the crowd 1.49 HOTA. The frame is
                // still said to be the image's.
                // Not where the two are an object apart (`HALFWAY_MAX_DISAGREEMENT`).
                let near = || {
                    corner_disagreement(&to_prev, &m.to_prev, self.size)
                        <= HALFWAY_MAX_DISAGREEMENT * median_object_size(detections)
                };
                let kept = match self.atomic && self.boxes_share.image_failed_often() && near() {
                    true => halfway(&to_prev, &m.to_prev, self.size).unwrap_or(to_prev),
                    false => to_prev,
                };
                (kept, Some(d), t0.elapsed().as_secs_f64() * 1e3)
            }
            Some(m) => {
                d.source = Source::Boxes;
                d.points = m.inliers;
                (m.to_prev, Some(d), t0.elapsed().as_secs_f64() * 1e3)
            }
            None => (to_prev, Some(d), t0.elapsed().as_secs_f64() * 1e3),
        }
    }
}
