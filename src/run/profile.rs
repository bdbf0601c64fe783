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
    /// Frames whose homography is a stand-in.
    pub fallbacks: usize,
    /// Milliseconds per frame per stage.
    pub ms_per_frame: StageMs,
    /// How well the key homographies explained the background around the detections'
    /// footprints (where the scene is not a plane, they do not).
    pub footprint: crate::fhe::FootprintSummary,
    /// The GPU path's counters for this sequence; absent on the CPU twins.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu: Option<GpuProfile>,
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
            footprint: s.footprint,
            ms_per_frame: StageMs {
                decode_wait: s.ms_decode,
                homography: s.ms_homography,
                appearance: s.ms_appearance,
                hmf: s.ms_hmf,
                assign: s.ms_assign,
                association_waited_for_camera: s.ms_stage_wait.map(|w| w.0),
                camera_waited_for_association: s.ms_stage_wait.map(|w| w.1),
            },
            gpu: compute
                .gpu()
                .map(|c| GpuProfile::new(c.counters(), s.frames)),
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
