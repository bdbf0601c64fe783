//! FHE over a whole sequence folder (what `homview fhe` runs): frames decoded on a prefetch
//! thread, detections (when the sequence has them) masked out of the features.

use super::config::FheConfig;
use super::engine::FheEngine;
use super::frame::FrameDiag;
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuError};

/// Per-frame homographies of a whole sequence.
pub struct SequenceFhe {
    /// H(t-1 -> t) for every frame (the identity for the first).
    pub to_prev: Vec<Homography>,
    /// One per frame, in frame order.
    pub diags: Vec<FrameDiag>,
}

/// What FHE cost and how often it fell back, over a sequence.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FheStats {
    /// Frames with a key estimate of their own (`Key` or `Rekey`).
    pub key_frames: usize,
    /// Mean milliseconds per key frame.
    pub key_ms: f64,
    /// Frames derived between key frames.
    pub derived_frames: usize,
    /// Mean milliseconds per derived frame.
    pub derived_ms: f64,
    /// Frames whose homography is a stand-in.
    pub fallbacks: usize,
}

impl SequenceFhe {
    /// Frames whose homography is a stand-in (see [`super::Source::is_fallback`]).
    pub fn fallbacks(&self) -> usize {
        self.diags.iter().filter(|d| d.source.is_fallback()).count()
    }

    /// Counts and mean costs of key and derived frames.
    pub fn stats(&self) -> FheStats {
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let ms = |keep: fn(&FrameDiag) -> bool| -> Vec<f64> {
            self.diags
                .iter()
                .filter(|d| keep(d))
                .map(|d| d.ms)
                .collect()
        };
        let keys = ms(|d| d.source.is_key());
        let derived = ms(|d| d.source.is_derived());
        FheStats {
            key_frames: keys.len(),
            key_ms: mean(&keys),
            derived_frames: derived.len(),
            derived_ms: mean(&derived),
            fallbacks: self.fallbacks(),
        }
    }

    /// Lines of `homography.txt`: `frame,h00,...,h22`, normalized (h22 = 1 where possible).
    pub fn to_text(&self) -> String {
        let normalized: Vec<Homography> = self.to_prev.iter().map(|h| h.normalized()).collect();
        crate::io::homography_txt(&normalized, 12)
    }
}

/// Why FHE over a sequence stopped.
#[derive(Debug, thiserror::Error)]
pub enum FheError {
    /// Reading the sequence failed.
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// Runs FHE over a sequence folder. `progress` is called with (frames done, frames in all).
pub fn run_sequence(
    compute: &Compute,
    seq: &crate::io::Sequence,
    cfg: &FheConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SequenceFhe, FheError> {
    let n = seq.len();
    let mut boxes: Vec<Vec<BoxLTWH>> = vec![Vec::new(); n];
    if let Some(p) = &seq.det_path {
        for d in crate::io::read_detections(p, Some(n as u32))?.rows {
            boxes[d.frame as usize - 1].push(d.bbox);
        }
    }
    let (w, h) = (seq.width as usize, seq.height as usize);
    let mut engine = FheEngine::new(compute, cfg.clone(), w, h);
    let mut to_prev = vec![Homography::identity(); n];
    let mut diags = Vec::with_capacity(n);
    let frames = seq.prefetch(4);
    let mut take = |emitted: Vec<super::Emitted>, diags: &mut Vec<FrameDiag>| {
        for e in emitted {
            to_prev[e.index] = e.to_prev;
            diags.push(e.diag);
            progress(diags.len(), n);
        }
    };
    for (i, frame) in frames.enumerate() {
        let frame = frame?;
        let rgba = frame.rgba.into_packed();
        take(
            engine.push(i, rgba, std::mem::take(&mut boxes[i]))?,
            &mut diags,
        );
    }
    take(engine.finish()?, &mut diags);
    diags.sort_by_key(|d| d.frame);
    Ok(SequenceFhe { to_prev, diags })
}
