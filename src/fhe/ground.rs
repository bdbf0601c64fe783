//! Where a key-frame homography is wrong, and the plane the objects stand on.
//!
//! RANSAC picks the plane with the most matched features. Over a town seen from low that can be
//! roofs or walls, not the ground the tracked objects move on. The background around the
//! objects' footprints (the bottom centres of the detection boxes) tells the two apart: matches
//! there that the homography does not explain mean it is wrong where the boxes are. When most
//! footprint matches disagree, the key homography is re-estimated from them alone (the ground
//! plane chosen by where objects stand); where they agree the estimate is left as it is, so a
//! planar scene keeps its homography bit for bit.

use super::keyframe::Estimate;
use crate::geometry::dlt::Point;
use crate::geometry::ransac::{ransac, transfer_error2, RansacConfig};
use crate::geometry::validity::Gates;
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;

/// Fewest footprint matches for a verdict (fewer: the support is unknown).
pub const MIN_FOOTPRINT_MATCHES: usize = 12;

/// How well a homography explains the matched background around the objects' footprints.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FootprintSupport {
    /// Matches within reach of a footprint.
    pub matches: usize,
    /// Of those, the ones the homography maps within the RANSAC threshold.
    pub inliers: usize,
    /// Median transfer error of the footprint matches, pixels (0 without matches).
    pub median_residual_px: f64,
    /// Whether the key homography was re-estimated from the footprint matches (the ground
    /// plane) because the dominant plane did not explain them.
    pub ground_plane: bool,
}

impl FootprintSupport {
    /// The share of footprint matches explained; `None` with fewer than
    /// [`MIN_FOOTPRINT_MATCHES`] (too few to judge).
    pub fn inlier_ratio(&self) -> Option<f64> {
        (self.matches >= MIN_FOOTPRINT_MATCHES).then(|| self.inliers as f64 / self.matches as f64)
    }
}

/// The footprint support of a sequence's key frames, summed as they come (`--profile`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FootprintSummary {
    /// Key frames with enough footprint matches to judge.
    pub key_frames_judged: usize,
    /// Mean share of footprint matches the key homographies explain (1 where none was judged).
    pub mean_share_explained: f64,
    /// The lowest share of one key frame (1 where none was judged).
    pub lowest_share_explained: f64,
    /// Mean over the judged key frames of their footprint matches' median residual, pixels.
    pub mean_residual_px: f64,
    /// Key frames whose homography was re-estimated on the ground plane.
    pub ground_plane_keys: usize,
}

impl FootprintSummary {
    /// Adds one key frame's support.
    pub fn add(&mut self, s: &FootprintSupport) {
        let Some(share) = s.inlier_ratio() else {
            return;
        };
        let n = self.key_frames_judged as f64;
        if self.key_frames_judged == 0 {
            self.lowest_share_explained = share;
        }
        self.mean_share_explained = (self.mean_share_explained * n + share) / (n + 1.0);
        self.mean_residual_px = (self.mean_residual_px * n + s.median_residual_px) / (n + 1.0);
        self.lowest_share_explained = self.lowest_share_explained.min(share);
        self.key_frames_judged += 1;
        self.ground_plane_keys += usize::from(s.ground_plane);
    }
}

/// The reach of a box's footprint: one and a half times its larger side, at least 24 px.
fn reach(b: &BoxLTWH) -> f64 {
    (1.5 * b.width.max(b.height)).max(24.0)
}

/// Which of `points` (positions in the boxes' frame) lie within reach of a box's footprint
/// (its bottom centre). Points are bucketed by cells so a crowd costs what its boxes reach.
pub fn near_footprints(points: &[Point], boxes: &[BoxLTWH]) -> Vec<bool> {
    const CELL: f64 = 32.0;
    let mut near = vec![false; points.len()];
    if boxes.is_empty() || points.is_empty() {
        return near;
    }
    let cell = |v: f64| (v / CELL).floor() as i64;
    let mut cells: std::collections::HashMap<(i64, i64), Vec<u32>> = Default::default();
    for (i, p) in points.iter().enumerate() {
        if p.0.is_finite() && p.1.is_finite() {
            cells
                .entry((cell(p.0), cell(p.1)))
                .or_default()
                .push(i as u32);
        }
    }
    for b in boxes {
        let (fx, fy, r) = (b.left + b.width / 2.0, b.bottom(), reach(b));
        if !(fx.is_finite() && fy.is_finite() && r < 1e5) {
            continue;
        }
        for cy in cell(fy - r)..=cell(fy + r) {
            for cx in cell(fx - r)..=cell(fx + r) {
                for &i in cells.get(&(cx, cy)).into_iter().flatten() {
                    let p = points[i as usize];
                    if (p.0 - fx).powi(2) + (p.1 - fy).powi(2) <= r * r {
                        near[i as usize] = true;
                    }
                }
            }
        }
    }
    near
}

/// How well `h` explains the correspondences marked `near` (threshold: the RANSAC inlier
/// threshold in pixels).
pub fn support(
    correspondences: &[(Point, Point)],
    near: &[bool],
    h: &Homography,
    threshold: f64,
) -> FootprintSupport {
    let mut errors: Vec<f64> = correspondences
        .iter()
        .zip(near)
        .filter(|(_, &n)| n)
        .map(|(c, _)| transfer_error2(h, c.0, c.1).sqrt().min(1e6))
        .collect();
    let inliers = errors.iter().filter(|&&e| e <= threshold).count();
    let median = if errors.is_empty() {
        0.0
    } else {
        let k = errors.len() / 2;
        *errors.select_nth_unstable_by(k, f64::total_cmp).1
    };
    FootprintSupport {
        matches: errors.len(),
        inliers,
        median_residual_px: median,
        ground_plane: false,
    }
}

/// The key estimate re-made from the footprint matches alone: RANSAC over them, gated like any
/// estimate on their support, and every match that the new homography explains marked an
/// inlier (so the frames between key frames track the ground's points). `None` when the
/// footprint matches hold no plane that passes the gates.
pub fn ground_estimate(
    e: &Estimate,
    near: &[bool],
    rc: &RansacConfig,
    gates: &Gates,
    width: usize,
    height: usize,
) -> Option<Estimate> {
    let (src, dst): (Vec<Point>, Vec<Point>) = e
        .correspondences
        .iter()
        .zip(near)
        .filter(|(_, &n)| n)
        .map(|(c, _)| *c)
        .unzip();
    if src.len() < MIN_FOOTPRINT_MATCHES {
        return None;
    }
    let r = ransac(&src, &dst, rc)?;
    gates
        .check(&r.h, width as f64, height as f64, r.count, src.len())
        .ok()?;
    let t2 = rc.threshold * rc.threshold;
    let mask: Vec<bool> = e
        .correspondences
        .iter()
        .map(|c| transfer_error2(&r.h, c.0, c.1) <= t2)
        .collect();
    Some(Estimate {
        h: r.h,
        inliers: mask.iter().filter(|&&m| m).count(),
        matches: e.matches,
        rejection: None,
        correspondences: e.correspondences.clone(),
        inlier_mask: mask,
    })
}

/// A ground-plane estimate replaces the dominant one only when it explains at least this much
/// more of the footprint matches.
pub const GROUND_GAIN: f64 = 0.25;

/// The key estimate `e` (accepted) judged on the footprints of `boxes` (detections in its
/// frame b), and with `switch` = Some(share) re-made from the footprint matches when fewer
/// than that share of them agree with it and the ground plane explains [`GROUND_GAIN`] more.
/// Returns the estimate to use and its footprint support.
pub fn choose_plane(
    e: Estimate,
    boxes: &[BoxLTWH],
    rc: &RansacConfig,
    gates: &Gates,
    (width, height): (usize, usize),
    switch: Option<f64>,
) -> (Estimate, FootprintSupport) {
    let in_b: Vec<Point> = e.correspondences.iter().map(|c| c.1).collect();
    let near = near_footprints(&in_b, boxes);
    let dominant = support(&e.correspondences, &near, &e.h, rc.threshold);
    let share = dominant.inlier_ratio();
    if let (Some(share), Some(switch)) = (share, switch) {
        if share < switch {
            if let Some(g) = ground_estimate(&e, &near, rc, gates, width, height) {
                let mut on_ground = support(&g.correspondences, &near, &g.h, rc.threshold);
                if on_ground.inlier_ratio().unwrap_or(0.0) >= share + GROUND_GAIN {
                    on_ground.ground_plane = true;
                    return (g, on_ground);
                }
            }
        }
    }
    (e, dominant)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_averages_the_judged_key_frames() {
        let mut sum = FootprintSummary::default();
        let judged = |inliers, px, ground| FootprintSupport {
            matches: 20,
            inliers,
            median_residual_px: px,
            ground_plane: ground,
        };
        sum.add(&judged(20, 1.0, false));
        sum.add(&FootprintSupport::default());
        sum.add(&judged(10, 3.0, true));
        assert_eq!(sum.key_frames_judged, 2);
        assert!((sum.mean_share_explained - 0.75).abs() < 1e-12);
        assert!((sum.lowest_share_explained - 0.5).abs() < 1e-12);
        assert!((sum.mean_residual_px - 2.0).abs() < 1e-12);
        assert_eq!(sum.ground_plane_keys, 1);
    }

    #[test]
    fn points_near_a_footprint_and_only_those_are_marked() {
        let b = BoxLTWH {
            left: 100.0,
            top: 100.0,
            width: 20.0,
            height: 40.0,
        };
        // Footprint (110, 140), reach 60.
        let pts = [
            (110.0, 195.0),
            (171.0, 140.0),
            (110.0, 80.0),
            (500.0, 500.0),
        ];
        assert_eq!(near_footprints(&pts, &[b]), vec![true, false, true, false]);
        assert_eq!(near_footprints(&pts, &[]), vec![false; 4]);
    }

    #[test]
    fn support_counts_what_the_homography_explains() {
        let c = vec![
            ((0.0, 0.0), (1.0, 0.0)),
            ((10.0, 0.0), (11.0, 0.0)),
            ((20.0, 0.0), (30.0, 0.0)),
        ];
        let shift = Homography::from_rows([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let s = support(&c, &[true, true, true], &shift, 1.5);
        assert_eq!((s.matches, s.inliers), (3, 2));
        assert!(s.median_residual_px < 1e-9);
        assert_eq!(s.inlier_ratio(), None, "3 matches are too few to judge");
        let s = support(&c, &[false, false, true], &shift, 1.5);
        assert_eq!((s.matches, s.inliers), (1, 0));
        assert!((s.median_residual_px - 9.0).abs() < 1e-9);
    }

    /// Matches of two planes: roofs (most of them, moving 6 px right) and the ground (moving
    /// 2 px right and 1 down), boxes standing on the ground.
    fn two_planes() -> (Estimate, Vec<BoxLTWH>, Homography, Homography) {
        let roof = Homography::from_rows([[1.0, 0.0, 6.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let ground = Homography::from_rows([[1.0, 0.0, 2.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]]);
        let mut c = Vec::new();
        // Roofs: a dense grid over the upper part of a 960x540 frame.
        for i in 0..30 {
            for j in 0..10 {
                let p = (20.0 + 30.0 * i as f64, 20.0 + 20.0 * j as f64);
                c.push((p, roof.apply(p.0, p.1).unwrap()));
            }
        }
        // The ground: a band along the bottom, where the boxes stand.
        let mut boxes = Vec::new();
        for i in 0..16 {
            for j in 0..4 {
                let p = (
                    30.0 + 55.0 * i as f64 + 3.0 * j as f64,
                    430.0 + 25.0 * j as f64,
                );
                c.push((p, ground.apply(p.0, p.1).unwrap()));
            }
            boxes.push(BoxLTWH {
                left: 20.0 + 55.0 * i as f64,
                top: 420.0,
                width: 16.0,
                height: 30.0,
            });
        }
        let n = c.len();
        let e = Estimate {
            h: roof,
            inliers: 300,
            matches: n,
            rejection: None,
            inlier_mask: (0..n).map(|k| k < 300).collect(),
            correspondences: c,
        };
        (e, boxes, roof, ground)
    }

    fn close(a: &Homography, b: &Homography) -> bool {
        [(100.0, 450.0), (800.0, 500.0), (480.0, 300.0)]
            .iter()
            .all(|&(x, y)| {
                let (p, q) = (a.apply(x, y).unwrap(), b.apply(x, y).unwrap());
                (p.0 - q.0).hypot(p.1 - q.1) < 0.05
            })
    }

    #[test]
    fn boxes_on_the_lower_plane_are_carried_by_its_motion_not_the_dominant_one() {
        let (e, boxes, roof, ground) = two_planes();
        let rc = RansacConfig::for_size(960, 540, 2.5);
        let gates = Gates::default();
        // Judged only: the roofs' homography explains none of the footprint matches.
        let (kept, s) = choose_plane(e.clone(), &boxes, &rc, &gates, (960, 540), None);
        assert!(close(&kept.h, &roof));
        assert_eq!(s.inlier_ratio(), Some(0.0));
        assert!(!s.ground_plane && s.median_residual_px > 3.0);
        // Chosen: the ground's.
        let (g, s) = choose_plane(e, &boxes, &rc, &gates, (960, 540), Some(0.5));
        assert!(close(&g.h, &ground), "{:?}", g.h);
        assert!(s.ground_plane && s.inlier_ratio() == Some(1.0));
        assert_eq!(
            g.inliers, 64,
            "the ground's matches are the inliers the search tracks"
        );
    }

    #[test]
    fn a_plane_that_explains_the_footprints_is_kept_as_it_is() {
        let (mut e, boxes, roof, _) = two_planes();
        // One plane: every match moves with the roofs' motion.
        for c in e.correspondences.iter_mut() {
            c.1 = roof.apply(c.0 .0, c.0 .1).unwrap();
        }
        let rc = RansacConfig::for_size(960, 540, 2.5);
        let (kept, s) = choose_plane(
            e.clone(),
            &boxes,
            &rc,
            &Gates::default(),
            (960, 540),
            Some(0.5),
        );
        assert_eq!(kept, e, "the estimate is returned bit for bit");
        assert_eq!(s.inlier_ratio(), Some(1.0));
        assert!(!s.ground_plane);
    }
}
