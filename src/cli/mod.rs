//! The subcommands of the `homview` binary, one file each (this folder belongs to the binary,
//! not the library). Each `run` returns the exit status; errors go back to `main`.

pub mod bench;
pub mod config;
pub mod demo;
pub mod detstats;
pub mod eval;
pub mod fhe;
pub mod homography;
pub mod info;
pub mod live;
pub mod live_out;
pub mod live_render;
pub mod live_report;
pub mod render;
pub mod shard;
pub mod synth;
pub mod track;
pub mod tune;

use homview::gpu::{Backend, Compute};

/// The global `--backend` and `--adapter` options.
pub struct ComputeChoice {
    pub backend: Backend,
    pub adapter: Option<String>,
}

impl ComputeChoice {
    /// Opens the chosen backend (saying once when `auto` falls back to the CPU twins).
    pub fn open(&self) -> anyhow::Result<Compute> {
        let (compute, note) = Compute::open_explained(self.backend, self.adapter.as_deref())?;
        if let Some(note) = note {
            eprintln!("homview: {note}");
        }
        Ok(compute)
    }
}

/// A progress bar on stderr for `len` frames, labelled `msg`.
pub fn progress_bar(len: usize, msg: String) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_message(msg);
    bar
}

/// Parses a frame size `WxH` (64x48 to 8192x8192).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH such as 1280x720, got {s:?}"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    if !(64..=8192).contains(&w) || !(48..=8192).contains(&h) {
        return Err(format!("size {w}x{h} out of range (64x48 to 8192x8192)"));
    }
    Ok((w, h))
}
