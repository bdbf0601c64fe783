//! `--profile FILE.json`: what a tracking run cost, per sequence and for the process — wall
//! time, milliseconds per frame per stage, and on the GPU path the engine's own counters
//! (pipelines compiled, submissions, readbacks, bytes each way).

use std::collections::BTreeMap;

use super::TrackSummary;
use crate::gpu::{Compute, GpuCounts};

/// Milliseconds per frame of each stage.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StageMs {
    /// Waiting for decoded frames.
    pub decode_wait: f64,
    /// Key-frame HE and FHE.
    pub homography: f64,
    /// VCIL descriptors.
    pub appearance: f64,
    /// The camera motion from the boxes.
    pub boxes: f64,
    /// The HMF similarity.
    pub hmf: f64,
    /// The assignment.
    pub assign: f64,
    /// With the camera stage on a thread of its own: association waiting for it (the camera
    /// is the slower stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub association_waited_for_camera: Option<f64>,
    /// With the camera stage on a thread of its own: the camera waiting for association to
    /// take a finished frame (association is the slower stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera_waited_for_association: Option<f64>,
}

/// The engine's counters for a scope, with the per-frame rates that matter for round trips.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GpuProfile {
    /// The counters.
    #[serde(flatten)]
    pub counts: GpuCounts,
    /// Submissions per frame.
    pub submissions_per_frame: f64,
    /// Readbacks (host waits) per frame.
    pub readbacks_per_frame: f64,
}

impl GpuProfile {
    /// The counters of a scope that tracked `frames` frames.
    pub fn new(counts: GpuCounts, frames: usize) -> Self {
        let f = frames.max(1) as f64;
        Self {
            counts,
            submissions_per_frame: counts.submissions as f64 / f,
            readbacks_per_frame: counts.readbacks as f64 / f,
        }
    }
}

/// One sequence.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SequenceProfile {
    /// Frames tracked.
    pub frames: usize,
    /// Wall-clock seconds, decoding included.
    pub wall_s: f64,
    /// Frames per second, decoding included.
    pub fps: f64,
    /// Frames whose homography is a stand-in (neither the image nor the boxes gave one).
    pub fallbacks: usize,
    /// Frames whose camera motion came from the boxes (`track.box_motion`).
    pub from_boxes: usize,
    /// Offline: of those, the frames refit from the whole tracks and smoothed over time before
    /// the boxes were placed (`track.camera_path`).
    pub camera_path: super::camera_path::CameraPathChanges,
    /// Offline: whole tracks left out for too few matches (`track.min_track_hits`, or
    /// `min_track_hits_weak` for a detector measured to make duplicates).
    pub tracks_left_out: usize,
    /// Milliseconds per frame per stage.
    pub ms_per_frame: StageMs,
    /// How well the key homographies explained the background around the detections'
    /// footprints (where the scene is not a plane, they do not).
    pub footprint: crate::fhe::FootprintSummary,
    /// The GPU path's counters for this sequence; absent on the CPU twins.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu: Option<GpuProfile>,
    /// The detector's measured share of duplicate boxes, when they were left out
    /// (`track.duplicates`); absent when they were not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duplicates_left_out: Option<f64>,
    /// The detector's measured share of distinct boxes with a shifted copy beside them, when
    /// births beside matched boxes were held back (`track.birth_overlap_weak`); absent when not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shifted_copies_held_back: Option<f64>,
    /// The birth threshold the calibration to the detector chose, when it raised it above
    /// `new_track_score` (`track.birth = "auto"`); absent when it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub births_raised_to: Option<f32>,
    /// The lost age coasting was cut to by the evidence of the lost tracks found again
    /// (`track.coast_evidence`); absent when it was not cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coasting_cut_to: Option<usize>,
    /// Offline: the longest gap filled when the evidence cut it (`track.coast_evidence`);
    /// absent when it was not cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gaps_cut_to: Option<usize>,
}

impl SequenceProfile {
    /// From a run's summary and the counters of the compute it ran on (a
    /// [`Compute::scoped`] handle, so only this sequence's work is counted).
    pub fn new(s: &TrackSummary, compute: &Compute) -> Self {
        Self {
            frames: s.frames,
            wall_s: s.seconds,
            fps: s.fps(),
            fallbacks: s.fallbacks,
            from_boxes: s.from_boxes,
            camera_path: s.camera_path,
            tracks_left_out: s.tracks_left_out,
            footprint: s.footprint,
            ms_per_frame: StageMs {
                decode_wait: s.ms_decode,
                homography: s.ms_homography,
                appearance: s.ms_appearance,
                boxes: s.ms_boxes,
                hmf: s.ms_hmf,
                assign: s.ms_assign,
                association_waited_for_camera: s.ms_stage_wait.map(|w| w.0),
                camera_waited_for_association: s.ms_stage_wait.map(|w| w.1),
            },
            gpu: compute
                .gpu()
                .map(|c| GpuProfile::new(c.counters(), s.frames)),
            duplicates_left_out: s.duplicates_left_out,
            shifted_copies_held_back: s.shifted_copies_held_back,
            births_raised_to: s.births_raised_to,
            coasting_cut_to: s.coasting_cut_to,
            gaps_cut_to: s.gaps_cut_to,
        }
    }
}

/// The whole process.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProcessProfile {
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// Frames tracked, every sequence.
    pub frames: usize,
    /// Where the kernels ran: the adapter, or "CPU twins".
    pub backend: String,
    /// Sequences tracked at once.
    pub jobs: usize,
    /// The device's counters for the whole process; absent on the CPU twins.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu: Option<GpuProfile>,
}

/// The file `--profile` writes.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Profile {
    /// The process.
    pub process: ProcessProfile,
    /// Each sequence tracked, by name.
    pub sequences: BTreeMap<String, SequenceProfile>,
    /// Sequences that failed, with the reason.
    pub failed: Vec<String>,
}

impl Profile {
    /// The profile of a run on `compute` that took `wall_s` seconds.
    pub fn new(
        compute: &Compute,
        wall_s: f64,
        jobs: usize,
        sequences: BTreeMap<String, SequenceProfile>,
        failed: Vec<String>,
    ) -> Self {
        let frames = sequences.values().map(|s| s.frames).sum();
        Self {
            process: ProcessProfile {
                wall_s,
                frames,
                backend: compute.name(),
                jobs,
                gpu: compute
                    .gpu()
                    .map(|c| GpuProfile::new(c.process_counters(), frames)),
            },
            sequences,
            failed,
        }
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into()) + "\n"
    }
}

/// The latencies of a live stream (a frame's arrival to its rows written) in 1 ms bins up to
/// 60 s, so memory stays flat however long the stream, with the five slowest frames.
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    bins: Vec<u64>,
    count: u64,
    max_ms: f64,
    /// The five slowest frames: (ms, frame number), slowest first.
    slowest: Vec<(f64, u32)>,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self {
            bins: vec![0; 60_001],
            count: 0,
            max_ms: 0.0,
            slowest: Vec::new(),
        }
    }
}

impl LatencyHistogram {
    /// Adds frame `frame`'s latency, milliseconds.
    pub fn add(&mut self, ms: f64, frame: u32) {
        if self.slowest.len() < 5 || ms > self.slowest[4].0 {
            self.slowest.push((ms, frame));
            self.slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
            self.slowest.truncate(5);
        }
        let last = self.bins.len() - 1;
        self.bins[(ms as usize).min(last)] += 1;
        self.count += 1;
        self.max_ms = self.max_ms.max(ms);
    }

    /// The `q` quantile, ms (the upper edge of its bin, at most the largest seen; 0 when
    /// empty).
    pub fn quantile(&self, q: f64) -> f64 {
        let want = ((self.count as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (ms, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= want {
                return ((ms + 1) as f64).min(self.max_ms);
            }
        }
        0.0
    }

    /// The largest latency seen, ms.
    pub fn max_ms(&self) -> f64 {
        self.max_ms
    }

    /// The figures for the profile: p50, p99, max, and the slowest frames when asked.
    pub fn figures(&self, with_slowest: bool) -> LatencyMs {
        LatencyMs {
            p50: self.quantile(0.5),
            p99: self.quantile(0.99),
            max: self.max_ms,
            slowest_frames: with_slowest.then(|| {
                self.slowest
                    .iter()
                    .map(|&(ms, frame)| SlowFrame { frame, ms })
                    .collect()
            }),
        }
    }
}

/// A live stream's latency figures, milliseconds.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LatencyMs {
    /// The median.
    pub p50: f64,
    /// The 99th percentile.
    pub p99: f64,
    /// The largest.
    pub max: f64,
    /// The five slowest frames, slowest first.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slowest_frames: Option<Vec<SlowFrame>>,
}

/// One slow frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SlowFrame {
    /// Its number (from 1 in arrival order).
    pub frame: u32,
    /// Its latency, ms.
    pub ms: f64,
}

/// One live stream, as `--profile` writes it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LiveStreamProfile {
    /// The source as given.
    pub input: String,
    /// Frames that arrived.
    pub frames_arrived: u64,
    /// Frames tracked.
    pub frames_tracked: u64,
    /// Frames dropped (`--max-lag`).
    pub frames_dropped: u64,
    /// Times the source was reopened.
    pub reconnects: u64,
    /// Frames whose streamed detections did not come within `--det-wait`.
    pub det_late: u64,
    /// Streamed detection lines that were not valid records (not UTF-8, not JSON, a bad
    /// field, too long).
    pub det_bad_lines: u64,
    /// Streamed lines refused as a second line for a frame.
    pub det_repeated_lines: u64,
    /// Streamed lines refused as too far ahead of the frame being tracked.
    pub det_ahead_lines: u64,
    /// Streamed lines that came after their frame was tracked.
    pub det_late_lines: u64,
    /// Streamed detection scores outside [0, 1], clamped.
    pub det_clamped_scores: u64,
    /// The frame at which the detection stream ended, when it ended before the video.
    pub det_ended_at: Option<u32>,
    /// Wall-clock seconds of the stream.
    pub seconds: f64,
    /// Milliseconds per tracked frame per stage, as for a file.
    pub ms_per_frame: StageMs,
    /// Arrival to rows written, every frame.
    pub latency_ms: LatencyMs,
    /// The same over the frames that arrived 2 s or more after the first (past a source's
    /// start-up burst).
    pub latency_after_2s_ms: LatencyMs,
    /// Why the stream ended early, if it did.
    pub error: Option<String>,
}

impl StageMs {
    /// A run's stage times per frame: `s` with its times still summed over `frames` frames
    /// (a live run's accounts), and the stages' waits for each other (summed too).
    pub fn from_sums(s: &TrackSummary, frames: u64, waits: Option<(f64, f64)>) -> Self {
        let f = frames.max(1) as f64;
        Self {
            decode_wait: s.ms_decode / f,
            homography: s.ms_homography / f,
            appearance: s.ms_appearance / f,
            boxes: s.ms_boxes / f,
            hmf: s.ms_hmf / f,
            assign: s.ms_assign / f,
            association_waited_for_camera: waits.map(|w| w.0 / f),
            camera_waited_for_association: waits.map(|w| w.1 / f),
        }
    }
}

/// The file `--profile` writes for live sources.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LiveProfile {
    /// Each stream, by name (`stream1`, ...).
    pub live: BTreeMap<String, LiveStreamProfile>,
}

impl LiveProfile {
    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into()) + "\n"
    }
}
