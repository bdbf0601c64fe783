//! What a live run says when it ends: one summary line per stream (frames, drops, latency,
//! what the detection stream did, the error), and the `--profile` JSON.

use std::path::Path;

use homview::run::profile::{LatencyHistogram, LiveProfile, LiveStreamProfile, StageMs};

/// What one stream did, for the summary line and the profile.
pub(super) struct StreamReport {
    pub(super) name: String,
    pub(super) input: String,
    pub(super) arrived: u64,
    pub(super) tracked: u64,
    pub(super) dropped: u64,
    pub(super) reconnects: u64,
    pub(super) seconds: f64,
    pub(super) latency: LatencyHistogram,
    /// The same for frames that arrived 2 s or more after the first (past a source's start-up
    /// burst: a stream's first second often arrives faster than real time).
    pub(super) steady: LatencyHistogram,
    /// Frames whose streamed detections did not come within `--det-wait` (tracked with none).
    pub(super) det_late: u64,
    /// Streamed detection lines that were not valid records, with the first one's problem.
    pub(super) det_refused: homview::io::det_stream::Refused,
    pub(super) det_clamped: u64,
    pub(super) det_ended_at: Option<u32>,
    /// Milliseconds per tracked frame per stage.
    pub(super) stages: StageMs,
    pub(super) error: Option<String>,
}

/// Prints each stream's summary line and writes the profile to `profile` when asked; whether
/// a stream failed.
pub(super) fn summarize(reports: &[StreamReport], profile: Option<&Path>) -> anyhow::Result<bool> {
    let mut failed = false;
    for r in reports {
        eprintln!(
            "homview: {} ({}): {} frames arrived, {} tracked, {} dropped, {} reconnects, \
             {:.1} s; latency p50 {:.0} ms, p99 {:.0} ms, max {:.0} ms (after 2 s: p99 {:.0} ms, \
             max {:.0} ms){}{}",
            r.name,
            r.input,
            r.arrived,
            r.tracked,
            r.dropped,
            r.reconnects,
            r.seconds,
            r.latency.quantile(0.5),
            r.latency.quantile(0.99),
            r.latency.max_ms(),
            r.steady.quantile(0.99),
            r.steady.max_ms(),
            det_note(r),
            r.error
                .as_ref()
                .map(|e| format!("; error: {e}"))
                .unwrap_or_default()
        );
        failed |= r.error.is_some();
    }
    if let Some(p) = profile {
        let live = reports
            .iter()
            .map(|r| {
                let stream = LiveStreamProfile {
                    input: r.input.clone(),
                    frames_arrived: r.arrived,
                    frames_tracked: r.tracked,
                    frames_dropped: r.dropped,
                    reconnects: r.reconnects,
                    det_late: r.det_late,
                    det_bad_lines: r.det_refused.malformed,
                    det_repeated_lines: r.det_refused.repeated,
                    det_ahead_lines: r.det_refused.too_far_ahead,
                    det_late_lines: r.det_refused.late,
                    det_clamped_scores: r.det_clamped,
                    det_ended_at: r.det_ended_at,
                    seconds: r.seconds,
                    ms_per_frame: r.stages.clone(),
                    latency_ms: r.latency.figures(true),
                    latency_after_2s_ms: r.steady.figures(false),
                    error: r.error.clone(),
                };
                (r.name.clone(), stream)
            })
            .collect();
        homview::io::write_atomic(p, LiveProfile { live }.to_json().as_bytes())?;
        eprintln!("homview: profile -> {}", p.display());
    }
    Ok(failed)
}

/// What the report says of streamed detections (nothing for a file).
fn det_note(r: &StreamReport) -> String {
    let mut s = String::new();
    if r.det_late > 0 {
        s += &format!(
            "; {} frames without detections in time (--det-wait)",
            r.det_late
        );
    }
    let d = &r.det_refused;
    if let (n @ 1.., Some(first)) = (d.lines, &d.first) {
        s += &format!(
            "; {n} detection lines refused ({} malformed, {} repeating a frame, {} too far \
             ahead, {} after their frame), the first: {first}",
            d.malformed, d.repeated, d.too_far_ahead, d.late
        );
    }
    if r.det_clamped > 0 {
        s += &format!(
            "; {} detection scores outside [0, 1] clamped",
            r.det_clamped
        );
    }
    if let Some(n) = r.det_ended_at {
        s += &format!("; the detection stream ended before frame {n}");
    }
    s
}
