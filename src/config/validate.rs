//! The ranges of every setting ([`Config::validate`]): each setting out of range is named with
//! its range, all at once.

use super::Config;
use crate::{Error, Result};

/// Checks `value` of setting `[table] name` lies in `lo..=hi` (NaN never does).
fn check<T: PartialOrd + std::fmt::Display>(
    errors: &mut Vec<String>,
    table: &str,
    name: &str,
    value: T,
    lo: T,
    hi: T,
) {
    if !(value >= lo && value <= hi) {
        errors.push(format!(
            "[{table}] {name} = {value}: must be from {lo} to {hi}"
        ));
    }
}

impl Config {
    /// Checks every setting's range; the error names each setting out of range and its range.
    pub fn validate(&self) -> Result<()> {
        let mut e = Vec::new();
        let t = &self.track;
        // A match needs some overlap: with 0 a pair that cannot overlap would be acceptable,
        // and the broad phase (which never lists such pairs) would differ from the dense path.
        for (name, v) in [
            ("match_high", t.match_high),
            ("match_low", t.match_low),
            ("match_tentative", t.match_tentative),
        ] {
            check(&mut e, "track", name, v, 0.001, 1.0);
        }
        for (name, v) in [
            ("high_score", t.high_score),
            ("low_score", t.low_score),
            ("new_track_score", t.new_track_score),
            ("velocity_gain", t.velocity_gain),
            ("lost_growth", t.lost_growth),
            ("appearance_gate", t.appearance_gate),
            ("appearance_fit", t.appearance_fit),
            ("slot_momentum", t.slot_momentum),
        ] {
            check(&mut e, "track", name, v, 0.0, 1.0);
        }
        // 1 would make the appearance bonus divide by zero; 1 would also freeze the box.
        check(
            &mut e,
            "track",
            "appearance_threshold",
            t.appearance_threshold,
            0.0,
            0.999,
        );
        check(
            &mut e,
            "track",
            "box_smoothing",
            t.box_smoothing,
            0.0,
            0.999,
        );
        check(
            &mut e,
            "track",
            "placement_position",
            t.placement_position,
            1e-4,
            1.0,
        );
        check(
            &mut e,
            "track",
            "smoother_position",
            t.smoother_position,
            1e-4,
            1.0,
        );
        check(
            &mut e,
            "track",
            "placement_velocity",
            t.placement_velocity,
            0.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "placement_measurement",
            t.placement_measurement,
            1e-3,
            1.0,
        );
        check(
            &mut e,
            "track",
            "appearance_weight",
            t.appearance_weight,
            0.0,
            10.0,
        );
        check(&mut e, "track", "min_box_area", t.min_box_area, 0.0, 1e12);
        check(
            &mut e,
            "track",
            "duplicate_overlap",
            t.duplicate_overlap,
            0.01,
            1.0,
        );
        check(
            &mut e,
            "track",
            "min_track_hits",
            t.min_track_hits,
            0,
            100_000,
        );
        check(
            &mut e,
            "track",
            "min_track_hits_weak",
            t.min_track_hits_weak,
            0,
            100_000,
        );
        check(
            &mut e,
            "track",
            "confirm_score_weak",
            t.confirm_score_weak,
            0.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "birth_overlap_weak",
            t.birth_overlap_weak,
            0.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "appearance_min_contrast",
            t.appearance_min_contrast,
            0.0,
            255.0,
        );
        check(&mut e, "track", "motion_gate", t.motion_gate, 0.0, 1e6);
        check(&mut e, "track", "motion_weight", t.motion_weight, 0.0, 10.0);
        check(&mut e, "track", "reid_radius", t.reid_radius, 0.0, 100.0);
        check(&mut e, "track", "reid_growth", t.reid_growth, 0.0, 10.0);
        check(&mut e, "track", "reid_speed", t.reid_speed, 0.0, 10.0);
        check(&mut e, "track", "reappear_gate", t.reappear_gate, 0.0, 1e6);
        check(
            &mut e,
            "track",
            "image_fallback_margin",
            t.image_fallback_margin,
            0.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "reappear_appearance",
            t.reappear_appearance,
            0.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "slot_temperature",
            t.slot_temperature,
            1e-3,
            10.0,
        );
        check(
            &mut e,
            "track",
            "slot_same_view",
            t.slot_same_view,
            -1.0,
            1.0,
        );
        check(
            &mut e,
            "track",
            "slot_view_radius",
            t.slot_view_radius,
            0.0,
            10.0,
        );
        check(&mut e, "track", "slots", t.slots, 1, 64);
        check(&mut e, "track", "lost_buffer", t.lost_buffer, 0, 100_000);
        check(
            &mut e,
            "track",
            "offscreen_buffer",
            t.offscreen_buffer,
            0,
            100_000,
        );
        check(
            &mut e,
            "track",
            "interpolate_gaps",
            t.interpolate_gaps,
            0,
            10_000,
        );
        check(&mut e, "track", "coast_frames", t.coast_frames, 0, 1000);
        check(
            &mut e,
            "track",
            "velocity_horizon",
            t.velocity_horizon,
            0,
            1_000_000,
        );
        for (name, v) in [
            ("lost_buffer_s", t.lost_buffer_s),
            ("offscreen_buffer_s", t.offscreen_buffer_s),
        ] {
            if let Some(v) = v {
                check(&mut e, "track", name, v, 0.0, 3600.0);
            }
        }
        if t.low_score > t.high_score {
            e.push(format!(
                "[track] low_score = {} must not exceed high_score = {}",
                t.low_score, t.high_score
            ));
        }
        let f = &self.fhe;
        check(&mut e, "fhe", "h", f.h, 1, 10_000);
        check(&mut e, "fhe", "max_points", f.max_points, 12, 4096);
        check(&mut e, "fhe", "max_mean_abs", f.max_mean_abs, 0.0, 255.0);
        check(&mut e, "fhe", "level", f.level, 0, 6);
        check(&mut e, "fhe", "ground_switch", f.ground_switch, 0.0, 1.0);
        let h = &self.he;
        check(&mut e, "he", "ratio", h.ratio, 0.01, 1.0);
        check(&mut e, "he", "max_distance", h.max_distance, 0, 256);
        check(
            &mut e,
            "he",
            "threshold_px_720p",
            h.threshold_px_720p,
            0.01,
            100.0,
        );
        check(&mut e, "he", "box_dilation", h.box_dilation, 0.0, 10.0);
        let p = &self.features;
        check(&mut e, "features", "levels", p.levels, 1, 6);
        check(
            &mut e,
            "features",
            "first_level",
            p.first_level.unwrap_or(0),
            0,
            6,
        );
        check(&mut e, "features", "threshold", p.threshold, 1, 254);
        check(&mut e, "features", "cell", p.cell, 4, 1024);
        check(
            &mut e,
            "features",
            "faint_threshold",
            p.faint_threshold,
            0,
            254,
        );
        check(&mut e, "features", "faint_below", p.faint_below, 0, 65_536);
        check(
            &mut e,
            "features",
            "faint_darker_than",
            p.faint_darker_than,
            0,
            256,
        );
        check(
            &mut e,
            "features",
            "max_features",
            p.max_features,
            16,
            65_536,
        );
        let g = &self.gates;
        check(&mut e, "gates", "min_matches", g.min_matches, 4, 1_000_000);
        check(&mut e, "gates", "min_inliers", g.min_inliers, 4, 1_000_000);
        check(
            &mut e,
            "gates",
            "min_inlier_ratio",
            g.min_inlier_ratio,
            0.0,
            1.0,
        );
        check(&mut e, "gates", "max_condition", g.max_condition, 1.0, 1e6);
        check(
            &mut e,
            "gates",
            "max_perspective",
            g.max_perspective,
            0.0,
            1e6,
        );
        let (lo, hi) = g.det_range;
        if !(lo > 0.0 && lo < hi && hi.is_finite()) {
            e.push(format!(
                "[gates] det_range = [{lo}, {hi}]: must be two finite numbers 0 < low < high"
            ));
        }
        let l = &self.link;
        check(&mut e, "link", "max_gap", l.max_gap, 1, 100_000);
        check(&mut e, "link", "gate", l.gate, 0.0, 100.0);
        check(&mut e, "link", "gate_growth", l.gate_growth, 0.0, 100.0);
        check(
            &mut e,
            "link",
            "velocity_frames",
            l.velocity_frames,
            1,
            10_000,
        );
        check(&mut e, "link", "max_area_ratio", l.max_area_ratio, 1.0, 1e6);
        if e.is_empty() {
            Ok(())
        } else {
            Err(Error::Config(e.join("; ")))
        }
    }
}
