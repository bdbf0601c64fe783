//! FHE's settings: the key-frame interval, offline or online, how frames between key frames are
//! derived, and the numbers of the guided search.

use super::keyframe::HeConfig;

/// How a frame between two key frames gets its homography H(t <- k1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Interp {
    /// alpha = (t - k1) / h on both axes: free, no measurement.
    Time,
    /// exp(s log H) of the determinant-normalized key homography: free.
    Geodesic,
    /// The paper's scale factors from the measured displacement of k1's inliers.
    Alpha,
    /// H(t <- k1) fitted to the measured positions of k1's inliers.
    Fit,
}

/// Whether FHE may look ahead to the next key frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Mode {
    /// Look ahead to the next key frame (files).
    #[default]
    Offline,
    /// No look-ahead: extrapolate from the last interval, re-anchor at each key frame.
    Online,
}

/// Every setting of FHE.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FheConfig {
    /// Key-frame interval: every `h`-th frame gets a full estimate (1: per-frame HE). After a
    /// key estimate fails the interval is shorter for the rest of the sequence (offline: the
    /// nearer frame that held, found by halving; both: halved at each fallback and after a
    /// derived frame whose points were not found).
    pub h: usize,
    /// Offline (look-ahead) or online; set by the entry point, not the settings file.
    #[serde(skip)]
    pub mode: Mode,
    /// How frames between key frames are derived: "time", "geodesic", "alpha" or "fit".
    pub interp: Interp,
    /// Key-frame estimation (features, matching, RANSAC, gates); the `[he]`, `[features]` and
    /// `[gates]` tables of the settings file.
    #[serde(skip)]
    pub he: HeConfig,
    /// Key points tracked per derived frame.
    pub max_points: usize,
    /// Largest mean absolute difference per template pixel of an accepted guided match.
    pub max_mean_abs: f64,
    /// Pyramid level of the guided search.
    pub level: usize,
    /// When the last prediction was good (the quick search, no coarse levels), search on the
    /// pyramid's finest level (full resolution) instead of `level`: a good prediction needs no
    /// reach, and at full resolution the points are placed to a fraction of a pixel (half the
    /// error of a hovering camera's derived frames).
    pub quick_search_level0: bool,
    /// Re-estimate a key homography from the matches around the detections' footprints (the
    /// ground the objects stand on) when fewer than `ground_switch` of them agree with the
    /// dominant plane (roofs, walls); see `fhe::ground`.
    pub ground_plane: bool,
    /// The share of footprint matches under which the dominant plane is judged wrong there.
    pub ground_switch: f64,
}

impl Default for FheConfig {
    fn default() -> Self {
        Self {
            h: 10,
            mode: Mode::Offline,
            interp: Interp::Fit,
            he: HeConfig::default(),
            max_points: 128,
            max_mean_abs: 14.0,
            level: 1,
            // Dev seeds 21-22, seven scenes, HOTA against off: -0.17 (low online) to +0.23
            // (downtown offline); per-frame error of derived frames on dev std hover 0.337 ->
            // 0.144 px, pan 0.350 -> 0.180 px, at the same cost.
            quick_search_level0: true,
            // Off: where it fired it made the key homography follow the ground (dev city
            // climb-s21: per-frame error against the exact ground homography 0.832 -> 0.555 px)
            // but tracking there moved -0.02 / -0.09 HOTA, and on held-out fastbldg turn-s1002
            // one re-estimate was a wrong plane (a frame off by 25 px). The footprint judgement
            // itself runs either way.
            ground_plane: false,
            ground_switch: 0.5,
        }
    }
}
