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
