//! Which camera motion a frame takes when the image's and the boxes' differ: the rules by
//! which the boxes' motion ([`super::box_motion`]) replaces a measured image motion (see
//! [`super::pipeline::Pipeline`]; docs/how-it-works.md says how each was found).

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
