//! The tracker's records in and out: a detection of one frame, and a track's box in one frame
//! (a results line). Readers and writers in [`crate::io`] make them from files and back.

use crate::geometry::BoxLTWH;

/// One detection line of `det/det.txt`: `frame,-1,left,top,width,height,score,class,-1,-1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// 1-based frame number.
    pub frame: u32,
    /// The box, pixels.
    pub bbox: BoxLTWH,
    /// Detector confidence.
    pub score: f32,
    /// VisDrone class (1 pedestrian ... 10 motor); -1 when the file gives none.
    pub class: i32,
}

/// Largest box coordinate or size a detection may have, pixels (a box beyond it is a unit
/// mistake): far beyond any frame, far inside f32. The one bound of every input path (files,
/// streamed lines, `Tracker::step`, Python's `update`, the C API).
pub const MAX_COORDINATE: f64 = 1e6;

impl Detection {
    /// Why this detection cannot be tracked, in words (`None`: it can): a box that is not
    /// finite, of negative size or beyond [`MAX_COORDINATE`] pixels, or a score that is not a
    /// number. The one rule every in-memory input path applies (`Tracker::step`, Python's
    /// `update`, streamed detections); files add their own line-level rules.
    pub fn problem(&self) -> Option<String> {
        let b = &self.bbox;
        let coords = [b.left, b.top, b.width, b.height];
        let bad = coords
            .iter()
            .any(|v| !v.is_finite() || v.abs() > MAX_COORDINATE)
            || b.width < 0.0
            || b.height < 0.0
            || !self.score.is_finite();
        bad.then(|| {
            format!(
                "box {coords:?} score {} is not a finite box of non-negative size within \
                 {MAX_COORDINATE:e} px with a finite score",
                self.score
            )
        })
    }

    /// Clamps a score outside [0, 1] into it, saying so (`None`: it was inside). Files,
    /// streamed lines and Python's `update` all correct a score this way, with this message.
    pub fn clamp_score(&mut self) -> Option<String> {
        if (0.0..=1.0).contains(&self.score) {
            return None;
        }
        let note = format!("score {} outside [0, 1], clamped", self.score);
        self.score = self.score.clamp(0.0, 1.0);
        Some(note)
    }

    /// The one rule for a detection given in memory or streamed: refused with
    /// [`Self::problem`]'s reason, else kept with its score clamped ([`Self::clamp_score`]'s
    /// note, when it was).
    pub fn checked(mut self) -> Result<(Detection, Option<String>), String> {
        if let Some(why) = self.problem() {
            return Err(why);
        }
        let note = self.clamp_score();
        Ok((self, note))
    }

    /// A detection of `frame` from corners and a score, as detectors hand them out
    /// (`x1, y1, x2, y2, score`, and a class, 0 when absent), under [`Self::checked`]'s rule: the
    /// class must be a whole number that fits 32 bits.
    pub fn from_corners(
        frame: u32,
        corners: [f64; 4],
        score: f64,
        class: Option<f64>,
    ) -> Result<(Detection, Option<String>), String> {
        let class = class.unwrap_or(0.0);
        if class.fract() != 0.0 || class < i32::MIN as f64 || class > i32::MAX as f64 {
            return Err(format!(
                "class {class} is not a whole number that fits 32 bits"
            ));
        }
        let [x1, y1, x2, y2] = corners;
        Detection {
            frame,
            bbox: BoxLTWH {
                left: x1,
                top: y1,
                width: x2 - x1,
                height: y2 - y1,
            },
            score: score as f32,
            class: class as i32,
        }
        .checked()
    }
}

/// One results line: `frame,id,left,top,width,height,score,-1,-1,-1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackRow {
    /// 1-based frame number.
    pub frame: u32,
    /// 1-based track identity.
    pub id: u32,
    /// The box, pixels.
    pub bbox: BoxLTWH,
    /// Score of the detection last matched.
    pub score: f32,
    /// Class (VisDrone numbering; -1 when unknown).
    pub class: i32,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(left: f64, width: f64, score: f32) -> Detection {
        Detection {
            frame: 1,
            bbox: BoxLTWH {
                left,
                top: 5.0,
                width,
                height: 8.0,
            },
            score,
            class: 4,
        }
    }

    #[test]
    fn corners_become_a_box_and_the_class_must_be_a_whole_32_bit_number() {
        let (d, note) =
            Detection::from_corners(3, [10.0, 5.0, 30.0, 13.0], 1.5, Some(4.0)).unwrap();
        assert_eq!(
            d,
            Detection {
                score: 1.0,
                frame: 3,
                ..det(10.0, 20.0, 0.0)
            }
        );
        assert!(note.is_some(), "the score was clamped and said");
        let (d, _) = Detection::from_corners(1, [0.0, 0.0, 1.0, 1.0], 0.5, None).unwrap();
        assert_eq!(d.class, 0);
        assert!(Detection::from_corners(1, [0.0; 4], 0.5, Some(i32::MIN as f64)).is_ok());
        for bad in [2.5, 3e9, f64::NAN] {
            let e = Detection::from_corners(1, [0.0; 4], 0.5, Some(bad)).unwrap_err();
            assert!(e.contains("whole number"), "{e}");
        }
        assert!(Detection::from_corners(1, [10.0, 0.0, 5.0, 1.0], 0.5, None).is_err());
    }

    #[test]
    fn one_rule_names_every_box_that_cannot_be_tracked() {
        assert_eq!(det(10.0, 20.0, 0.9).problem(), None);
        assert_eq!(det(10.0, 0.0, 0.9).problem(), None, "zero size is a box");
        for bad in [
            det(f64::NAN, 20.0, 0.9),
            det(10.0, -1.0, 0.9),
            det(2e6, 20.0, 0.9),
            det(10.0, f64::INFINITY, 0.9),
            det(10.0, 20.0, f32::NAN),
        ] {
            let why = bad.problem().expect("refused");
            assert!(why.contains("not a finite box"), "{why}");
            assert_eq!(bad.checked().unwrap_err(), why);
        }
        let (kept, note) = det(10.0, 20.0, 1.7).checked().unwrap();
        assert_eq!(kept.score, 1.0);
        assert_eq!(note.unwrap(), "score 1.7 outside [0, 1], clamped");
        assert_eq!(det(10.0, 20.0, -0.3).checked().unwrap().0.score, 0.0);
        assert_eq!(det(10.0, 20.0, 0.5).checked().unwrap().1, None);
        assert!(det(10.0, 20.0, f32::INFINITY).checked().is_err());
    }
}
