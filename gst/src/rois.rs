//! Region-of-interest metas (`GstVideoRegionOfInterestMeta`) to the tracker's detections, and
//! its tracks back onto them. A detector element attaches one meta per object, its label as the
//! meta's type and its confidence (and class number, `label_id`) in a `detection` parameter
//! structure, as DL Streamer's `gvadetect` writes them; the tracker adds an `object_id`
//! structure with the track's `id` (as `gvatrack` does) and a `homview` structure with the
//! track's class, score and state.

use gst_video::VideoRegionOfInterestMeta;
use homview::geometry::BoxLTWH;
use homview::Detection;

/// The parameter structure a detector's confidence is read from.
pub const DETECTION: &str = "detection";
/// The parameter structure the track id is written into (field `id`).
pub const OBJECT_ID: &str = "object_id";
/// HomView's own parameter structure: `class` (int), `score` (double), `state` (string).
pub const HOMVIEW: &str = "homview";
/// The type of a meta the tracker adds for a track no meta was given for (a coasted track, or
/// detections read from a file).
pub const TRACK_ROI_TYPE: &str = "homview-track";

/// One detection from a meta: its box, the confidence from the `detection` structure (1 when
/// absent), the class from its `label_id` field, else from a label that is a number, else 0.
/// `Err` says why the meta cannot be tracked (a confidence that is not a number in [0, 1]...).
pub fn detection_of(meta: &VideoRegionOfInterestMeta) -> Result<Detection, String> {
    let (x, y, w, h) = meta.rect();
    let params = meta.param(DETECTION);
    let confidence = match params.map(|s| s.get::<f64>("confidence")) {
        None => 1.0,
        Some(Ok(c)) => c,
        Some(Err(_)) => match params.map(|s| s.get::<f32>("confidence")) {
            Some(Ok(c)) => f64::from(c),
            _ => return Err(format!("ROI {}: confidence is not a number", meta.id())),
        },
    };
    let class = params
        .and_then(|s| s.get::<i32>("label_id").ok())
        .or_else(|| meta.roi_type().parse::<i32>().ok())
        .unwrap_or(0);
    let d = Detection {
        frame: 0,
        bbox: BoxLTWH {
            left: f64::from(x),
            top: f64::from(y),
            width: f64::from(w),
            height: f64::from(h),
        },
        score: confidence as f32,
        class,
    };
    d.checked()
        .map(|(d, _)| d)
        .map_err(|why| format!("ROI {}: {why}", meta.id()))
}

/// What is known of one reported track, for its meta.
pub struct TrackOut {
    /// The track's id.
    pub id: u32,
    /// Its class.
    pub class: i32,
    /// The score of the detection it matched (0 when coasted).
    pub score: f32,
    /// `tracked` (matched a detection this frame) or `coasted` (predicted through a miss).
    pub state: &'static str,
    /// The box to report (left, top, right, bottom, pixels).
    pub ltrb: [f32; 4],
}

/// The two parameter structures a track leaves on its meta.
pub fn track_params(t: &TrackOut) -> [gst::Structure; 2] {
    [
        gst::Structure::builder(OBJECT_ID)
            .field("id", t.id as i32)
            .build(),
        gst::Structure::builder(HOMVIEW)
            .field("class", t.class)
            .field("score", f64::from(t.score))
            .field("state", t.state)
            .build(),
    ]
}

/// A box as a meta's rectangle: rounded, clipped to the `width` x `height` frame, at least one
/// pixel; `None` when nothing of it is in the frame.
pub fn rect_of(ltrb: &[f32; 4], width: u32, height: u32) -> Option<(u32, u32, u32, u32)> {
    let clip = |v: f32, hi: u32| v.round().clamp(0.0, hi as f32) as u32;
    let (x0, y0) = (clip(ltrb[0], width), clip(ltrb[1], height));
    let (x1, y1) = (clip(ltrb[2], width), clip(ltrb[3], height));
    (x1 > x0 && y1 > y0).then(|| (x0, y0, x1 - x0, y1 - y0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_become_rectangles_inside_the_frame() {
        assert_eq!(
            rect_of(&[10.4, 5.6, 30.5, 20.0], 100, 50),
            Some((10, 6, 21, 14))
        );
        assert_eq!(
            rect_of(&[-5.0, -5.0, 10.0, 10.0], 100, 50),
            Some((0, 0, 10, 10))
        );
        assert_eq!(
            rect_of(&[95.0, 45.0, 130.0, 80.0], 100, 50),
            Some((95, 45, 5, 5))
        );
        assert_eq!(rect_of(&[120.0, 5.0, 130.0, 10.0], 100, 50), None);
    }
}
