//! Which camera motion a frame takes when the image's and the boxes' differ: the rules by
//! which the boxes' motion ([`super::box_motion`]) replaces a measured image motion (see
//! [`super::pipeline::Pipeline`]; docs/how-it-works.md says how each was found).

use crate::geometry::dlt::four_point;
use crate::geometry::Homography;

/// The boxes' camera motion replaces a measured image motion only when it pairs this many times
/// as many tracks with detections (plus two) ...
const BOXES_OVER_IMAGE: f64 = 1.5;
/// ... or, pairing at least as many, the image's motion misses the boxes' pairs by this many
/// times the boxes' own fit (corrected for the fit's parameters, plus a quarter of a pixel; a
/// right image motion comes within a few per cent of it).
const IMAGE_RMS_OVER_BOXES: f64 = 1.25;

/// The RMS rule judges only with this many pairs: with fewer, a fast flight over tall buildings
/// (11 to 13 pairs) gave fits 6 to 8 px off the truth that still missed their pairs by less than
/// a right image motion (0.5 to 0.8 px off) did.
const RMS_JUDGING_PAIRS: usize = 20;

/// A key estimate that explains less than this share of the footprint matches (the ground near
/// the boxes) is not trusted over the boxes (held-out pan seed 1001: textured scenes 0.74-0.85
/// on average, their lowest key 0.59; snow 0.46, water 0.28, night 0.60 with keys down to
/// 0.20-0.39).
pub(super) const LOW_KEY_SUPPORT: f64 = 0.5;

/// The image's motion failed often in a sequence when the boxes gave the motion of at least
/// this share of its frames: every textured dev scene (seeds 21-22, parallax ones included)
/// had at most 3 such frames of 90, those over snow, water and at night at least 20. Offline
/// the camera path then refits every frame (`run::camera_path::image_often_failed`); online
/// the image's kept motions go half way to the boxes' (`motion_choice::halfway`).
pub const IMAGE_FAILED_SHARE: f64 = 0.1;

/// Fewest of the latest frames from the boxes for [`BoxesShare::image_failed_often`] to judge
/// by, so that a sequence's first frames do not decide alone (a tenth of the dev sequences'
/// 90 frames).
const IMAGE_FAILED_FRAMES: usize = 9;

/// The latest frames [`BoxesShare`] judges by (30 s at 30 fps): a long flight's judgement
/// follows the ground under it, not a stretch of water an hour before. Longer than every dev
/// and held-out sequence (90 frames) and the walking crowd (240).
const IMAGE_FAILED_WINDOW: usize = 900;

/// How many of the latest frames (at most [`IMAGE_FAILED_WINDOW`]) took the boxes' motion
/// ([`crate::fhe::Source::Boxes`]).
#[derive(Clone, Debug, Default)]
pub(super) struct BoxesShare {
    /// Whether each of the latest frames' motion came from the boxes, oldest first.
    latest: std::collections::VecDeque<bool>,
    from_boxes: usize,
}

impl BoxesShare {
    /// Counts one frame whose motion came from `source` (the oldest falls out of the window).
    pub(super) fn add(&mut self, source: crate::fhe::Source) {
        let boxes = source.is_boxes();
        self.latest.push_back(boxes);
        self.from_boxes += usize::from(boxes);
        if self.latest.len() > IMAGE_FAILED_WINDOW {
            let old = self.latest.pop_front().unwrap_or(false);
            self.from_boxes -= usize::from(old);
        }
    }

    /// Whether the image's motion has failed often lately: the boxes gave at least
    /// [`IMAGE_FAILED_FRAMES`] of the latest frames' motion and [`IMAGE_FAILED_SHARE`] of them.
    pub(super) fn image_failed_often(&self) -> bool {
        self.from_boxes >= IMAGE_FAILED_FRAMES
            && self.from_boxes as f64 >= IMAGE_FAILED_SHARE * self.latest.len() as f64
    }
}

/// The motion half way between `image`'s and `boxes'` (each H(t-1 -> t)): where the two take
/// the corners of a `size` = (width, height) frame, averaged, and the homography through those
/// four points; `None` where a corner does not map (behind the horizon) or the result is not
/// finite. Online, where the image has failed often, its kept motions are no better than the
/// boxes' (dev night, seeds 21-22: 0.5 px a frame off the truth against about 1 px, with
/// errors of their own), and the average beats both.
pub(super) fn halfway(
    image: &Homography,
    boxes: &Homography,
    (width, height): (usize, usize),
) -> Option<Homography> {
    let (w, h) = (width as f64, height as f64);
    let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
    let mut mid = corners;
    for (m, &(x, y)) in mid.iter_mut().zip(&corners) {
        let (a, b) = (image.apply(x, y)?, boxes.apply(x, y)?);
        *m = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
    }
    four_point(&corners, &mid).filter(|h| h.0.iter().all(|v| v.is_finite()))
}

/// The largest distance (pixels) between where `a` and `b` (each H(t-1 -> t)) take the corners
/// of a `size` = (width, height) frame; infinite where a corner does not map.
pub(super) fn corner_disagreement(
    a: &Homography,
    b: &Homography,
    (width, height): (usize, usize),
) -> f64 {
    let (w, h) = (width as f64, height as f64);
    let mut worst = 0.0f64;
    for (x, y) in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)] {
        match (a.apply(x, y), b.apply(x, y)) {
            (Some(p), Some(q)) => {
                worst = worst.max(((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt())
            }
            _ => return f64::INFINITY,
        }
    }
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst
    }
}

/// [`halfway`] is taken only where the two motions disagree by at most this share of the
/// frame's median detection (its smaller side). Where they differ by more, one of them is wrong
/// by about an object, and the average lands between objects: in a dense walking crowd the
/// boxes' motion can be one crowd spacing off and still pair most tracks (each with a
/// neighbour's detection), and half of that turned right image motions 12-25 px off (seed 2003
/// online, 65 HOTA). Where the pixels say little (night), the two are a few pixels apart.
pub(super) const HALFWAY_MAX_DISAGREEMENT: f64 = 0.5;

/// The median of the detections' smaller sides, pixels (0 without detections).
pub(super) fn median_object_size(detections: &[crate::Detection]) -> f64 {
    let mut sides: Vec<f64> = detections
        .iter()
        .map(|d| d.bbox.width.min(d.bbox.height))
        .filter(|s| s.is_finite())
        .collect();
    if sides.is_empty() {
        return 0.0;
    }
    let middle = sides.len() / 2;
    *sides.select_nth_unstable_by(middle, f64::total_cmp).1
}

/// Whether the boxes' motion `m` stands on its own against an image motion the ground does not
/// support: enough pairs to judge, at least as many as the image's, and the image's motion
/// further off them than a right one would be (a dense town centre's key explained 0.48 of its
/// footprints yet was 0.4 px off the truth, the boxes 1.3-2.3 px: its RMS over their pairs was
/// within their fit's parameter correction).
pub(super) fn boxes_hold(m: &crate::track::box_motion::BoxMotion) -> bool {
    let (Some(support), Some(rms)) = (m.image_support, m.image_rms_px) else {
        return false;
    };
    m.inliers >= RMS_JUDGING_PAIRS && m.inliers >= support && rms > overfit(m) * m.rms_px
}

/// How much further a right motion is from the fit's pairs than the fit (its parameters took
/// up some of their scatter): sqrt(n / (n - p)) (a similarity, 16 pairs: 1.15).
fn overfit(m: &crate::track::box_motion::BoxMotion) -> f64 {
    let n = m.inliers as f64;
    (n / (n - m.params as f64).max(1.0)).sqrt()
}

/// Whether the boxes' motion `m` says the image's (which it was compared with) is wrong: at
/// least twice the fewest pairs, and many more of them, or as many and a much closer fit.
pub(super) fn boxes_contradict_image(m: &crate::track::box_motion::BoxMotion) -> bool {
    let (Some(support), Some(rms)) = (m.image_support, m.image_rms_px) else {
        return false;
    };
    let n = m.inliers as f64;
    m.inliers >= 2 * crate::track::box_motion::MIN_INLIERS
        && (n >= BOXES_OVER_IMAGE * support as f64 + 2.0
            || (m.inliers >= support.max(RMS_JUDGING_PAIRS)
                && rms > IMAGE_RMS_OVER_BOXES * overfit(m) * m.rms_px + 0.25))
}

/// Frames of the image's record against the boxes that judge it (the latest ones, 3 s at 30
/// fps): a flight from land out over water changes its verdict within a few seconds.
const RECORD_FRAMES: usize = 90;
/// Judged frames before the record says anything.
const RECORD_MIN: usize = 10;
/// The record's median ratio of the image motion's RMS over its own pairs to the boxes' fit's
/// RMS over theirs, above which the image is judged worse than the boxes for the frames that
/// follow. Why a sequence's record and not each frame's: one frame's ratio is noisy, and a
/// per-frame rule strict enough to catch a night picture's bad estimates (1.1-1.4 at 50-100
/// pairs) also replaced right ones on textured ground (their 98th percentile 1.12). Per
/// sequence (dev seeds 21-22) the medians are 1.02-1.06 on every textured flight, the weak
/// detectors' included, and 1.06-1.19 at night, where the image's motion was 0.7-4.2 px off a
/// frame and the boxes' 0.7-1.1. Each motion by its own pairs, because the boxes' pairs were
/// chosen for the boxes' fit: against them a right image motion over a weak detector's loose,
/// duplicated boxes misses by 1.05-1.11 (the ranked weak scenes lost 1.6-2.8 HOTA judged so).
const IMAGE_MISS_RATIO: f64 = 1.08;

/// How the image's camera motion has fared against the boxes' over the latest frames: the
/// ratio, each frame the boxes judged ([`RMS_JUDGING_PAIRS`] pairs or more), of the image
/// motion's RMS over the pairs it makes to the boxes' fit's over theirs. A right image motion
/// comes within a few per cent of the fit; one on a dark, noisy picture misses by more, frame
/// after frame, though rarely by enough for [`boxes_contradict_image`] to say so on any one.
#[derive(Clone, Debug, Default)]
pub(super) struct ImageRecord {
    ratios: std::collections::VecDeque<f64>,
}

impl ImageRecord {
    /// The frame's comparison, when the boxes paired enough tracks with an image motion given
    /// (one that pairs none misses without measure).
    pub(super) fn add(&mut self, m: &crate::track::box_motion::BoxMotion) {
        if m.inliers < RMS_JUDGING_PAIRS || m.rms_px <= 0.0 || !m.rms_px.is_finite() {
            return;
        }
        let ratio = match (m.image_support, m.image_pairs_rms_px) {
            (Some(_), Some(rms)) if rms.is_finite() => rms / m.rms_px,
            (Some(0), None) => f64::INFINITY,
            _ => return,
        };
        self.ratios.push_back(ratio);
        if self.ratios.len() > RECORD_FRAMES {
            self.ratios.pop_front();
        }
    }

    /// Whether the record says the boxes' motion is to be taken over the image's wherever the
    /// boxes give one.
    pub(super) fn favours_boxes(&self) -> bool {
        if self.ratios.len() < RECORD_MIN {
            return false;
        }
        // The median on the stack (asked every frame the boxes give a motion).
        let mut r = [0.0; RECORD_FRAMES];
        let r = &mut r[..self.ratios.len()];
        for (x, &q) in r.iter_mut().zip(&self.ratios) {
            *x = q;
        }
        let mid = r.len() / 2;
        *r.select_nth_unstable_by(mid, f64::total_cmp).1 > IMAGE_MISS_RATIO
    }
}

/// Whether the image's motion fits the pairs it makes worse than a right motion would fit the
/// boxes' pairs (their RMS over the fit's, corrected for its parameters): where the record
/// favours the boxes, a frame on which the image's motion does not miss stays the image's
/// (snow: a mediocre image motion on most frames, fine on some).
pub(super) fn image_misses_its_pairs(m: &crate::track::box_motion::BoxMotion) -> bool {
    match (m.image_support, m.image_pairs_rms_px) {
        (Some(0), _) => true,
        (Some(_), Some(rms)) => !(rms <= overfit(m) * m.rms_px),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Homography;
    use crate::track::box_motion::BoxMotion;

    #[test]
    fn motions_an_object_apart_are_not_averaged() {
        let shift =
            |x: f64, y: f64| Homography::from_row_major(&[1.0, 0.0, x, 0.0, 1.0, y, 0.0, 0.0, 1.0]);
        let size = (1280, 720);
        assert_eq!(
            corner_disagreement(&shift(1.0, 1.0), &shift(1.0, 1.0), size),
            0.0
        );
        assert!((corner_disagreement(&shift(0.0, 0.0), &shift(3.0, 4.0), size) - 5.0).abs() < 1e-9);
        // A map that sends a corner behind the horizon disagrees without measure.
        let behind = Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -0.01, 0.0, 1.0]);
        assert_eq!(
            corner_disagreement(&shift(0.0, 0.0), &behind, size),
            f64::INFINITY
        );
        // The median object's smaller side: 20 px boxes (and one large) give 20.
        let det = |w: f64, h: f64| crate::Detection {
            frame: 1,
            bbox: crate::geometry::BoxLTWH {
                left: 0.0,
                top: 0.0,
                width: w,
                height: h,
            },
            score: 0.9,
            class: 1,
        };
        let crowd = [
            det(20.0, 40.0),
            det(22.0, 20.0),
            det(300.0, 200.0),
            det(20.0, 20.0),
        ];
        assert_eq!(median_object_size(&crowd), 20.0);
        assert_eq!(median_object_size(&[]), 0.0);
        // A crowd spacing (24 px) apart: more than half an object (10 px), so no average; a
        // night picture's few pixels: within it.
        let half = HALFWAY_MAX_DISAGREEMENT * median_object_size(&crowd);
        assert!(corner_disagreement(&shift(0.0, 0.0), &shift(24.0, 0.0), size) > half);
        assert!(corner_disagreement(&shift(0.0, 0.0), &shift(2.0, 1.0), size) <= half);
    }

    /// A motion whose boxes paired `inliers` at `rms` px, the image's own pairs at `image_rms`.
    fn motion(inliers: usize, rms: f64, image_rms: Option<f64>) -> BoxMotion {
        BoxMotion {
            to_prev: Homography::identity(),
            inliers,
            sources: inliers + 5,
            rms_px: rms,
            params: 8,
            image_support: image_rms.map(|_| inliers),
            image_rms_px: image_rms,
            image_pairs_rms_px: image_rms,
        }
    }

    #[test]
    fn half_way_between_two_motions_is_where_both_take_the_corners_averaged() {
        let shift =
            |x: f64, y: f64| Homography::from_rows([[1.0, 0.0, x], [0.0, 1.0, y], [0.0, 0.0, 1.0]]);
        let mid = halfway(&shift(3.0, 0.0), &shift(1.0, 2.0), (960, 540)).unwrap();
        // Shifts average to the mean shift everywhere, not only at the corners.
        for (x, y) in [(0.0, 0.0), (480.0, 270.0), (960.0, 540.0), (100.0, 500.0)] {
            let (u, v) = mid.apply(x, y).unwrap();
            assert!((u - (x + 2.0)).abs() < 1e-9 && (v - (y + 1.0)).abs() < 1e-9);
        }
        // A motion with itself is itself.
        let zoom = Homography::from_rows([[1.02, 0.01, -4.0], [-0.01, 1.02, 3.0], [0.0, 0.0, 1.0]]);
        let same = halfway(&zoom, &zoom, (960, 540)).unwrap();
        assert!(same.grid_error(&zoom, 960.0, 540.0) < 1e-9);
        // A corner behind the horizon: no average.
        let behind = Homography::from_rows([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-0.002, 0.0, 1.0]]);
        assert!(halfway(&behind, &zoom, (960, 540)).is_none());
    }

    #[test]
    fn the_image_failed_often_from_nine_frames_and_a_tenth_from_the_boxes() {
        use crate::fhe::Source;
        let mut share = BoxesShare::default();
        // Eight frames from the boxes first: too few to judge.
        for _ in 0..8 {
            share.add(Source::Boxes);
        }
        assert!(!share.image_failed_often());
        share.add(Source::Boxes);
        assert!(share.image_failed_often());
        // 9 of 90, then 9 of 91: a tenth, then less.
        for _ in 0..81 {
            share.add(Source::Derived);
        }
        assert!(share.image_failed_often());
        share.add(Source::Key);
        assert!(!share.image_failed_often());
        // A long stretch the image measured ends the judgement: the window forgets.
        let mut long = BoxesShare::default();
        for _ in 0..100 {
            long.add(Source::Boxes);
        }
        assert!(long.image_failed_often());
        for _ in 0..IMAGE_FAILED_WINDOW - 80 {
            long.add(Source::Derived);
        }
        // 80 of the latest 900 from the boxes: under a tenth.
        assert!(!long.image_failed_often());
        for _ in 0..IMAGE_FAILED_WINDOW {
            long.add(Source::Boxes);
        }
        assert!(long.image_failed_often());
        // Fallbacks are not the boxes' motion.
        let mut fallbacks = BoxesShare::default();
        for _ in 0..20 {
            fallbacks.add(Source::FallbackIdentity);
        }
        assert!(!fallbacks.image_failed_often());
    }

    #[test]
    fn an_image_that_keeps_missing_its_pairs_loses_to_the_boxes() {
        let mut record = ImageRecord::default();
        // Nine frames say nothing yet, however bad.
        for _ in 0..RECORD_MIN - 1 {
            record.add(&motion(60, 3.0, Some(4.0)));
            assert!(!record.favours_boxes());
        }
        record.add(&motion(60, 3.0, Some(4.0)));
        assert!(record.favours_boxes());
        // A right image motion (within a few per cent, as on textured ground) wins it back
        // once its frames outnumber the bad ones: the median decides, so a few do not.
        for right in 1..=2 * RECORD_MIN {
            record.add(&motion(60, 3.0, Some(3.09)));
            assert_eq!(
                record.favours_boxes(),
                right <= RECORD_MIN,
                "{right} right frames"
            );
        }
    }

    #[test]
    fn an_image_motion_that_pairs_nothing_counts_against_it() {
        let mut record = ImageRecord::default();
        let mut none = motion(60, 3.0, None);
        none.image_support = Some(0);
        for _ in 0..RECORD_MIN {
            record.add(&none);
        }
        assert!(record.favours_boxes());
    }

    #[test]
    fn a_frame_misses_when_its_image_motion_fits_worse_than_a_right_one_would() {
        // 60 pairs, 8 parameters: a right motion comes within sqrt(60 / 52) = 1.074 of the fit.
        assert!(!image_misses_its_pairs(&motion(60, 3.0, Some(3.2))));
        assert!(image_misses_its_pairs(&motion(60, 3.0, Some(3.3))));
        assert!(image_misses_its_pairs(&motion(60, 3.0, Some(f64::NAN))));
        let mut none = motion(60, 3.0, None);
        assert!(!image_misses_its_pairs(&none), "no image motion to judge");
        none.image_support = Some(0);
        assert!(
            image_misses_its_pairs(&none),
            "an image motion that pairs nothing"
        );
    }

    #[test]
    fn frames_the_boxes_cannot_judge_are_not_recorded() {
        let mut record = ImageRecord::default();
        for _ in 0..2 * RECORD_FRAMES {
            // Too few pairs, no image motion to compare, a fit without residual.
            record.add(&motion(RMS_JUDGING_PAIRS - 1, 3.0, Some(9.0)));
            record.add(&motion(60, 3.0, None));
            record.add(&motion(60, 0.0, Some(9.0)));
            record.add(&motion(60, 3.0, Some(f64::INFINITY)));
        }
        assert!(!record.favours_boxes());
        assert!(record.ratios.is_empty());
    }

    #[test]
    fn the_record_keeps_the_latest_frames_only() {
        let mut record = ImageRecord::default();
        for _ in 0..3 * RECORD_FRAMES {
            record.add(&motion(60, 3.0, Some(4.0)));
        }
        assert_eq!(record.ratios.len(), RECORD_FRAMES);
        for _ in 0..RECORD_FRAMES / 2 + 1 {
            record.add(&motion(60, 3.0, Some(3.0)));
        }
        assert!(!record.favours_boxes());
    }
}
