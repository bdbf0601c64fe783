//! Where a live stream's decided frames go: its results, a `.live` file flushed frame by frame
//! and renamed into place at the end (or standard output), and with `--render` its video.

use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};
use homview::detection::TrackRow;

use super::live_render::LiveRender;

/// How each frame's rows are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutFormat {
    /// MOTChallenge lines, `frame,id,left,top,width,height,score,-1,-1,-1`.
    Mot,
    /// One JSON object per frame: `{"frame","time","tracks":[{"id","bbox","score","class"}]}`.
    Jsonl,
}

/// Where one stream's rows go: a `.live` file renamed into place at the end, or stdout.
pub enum Sink {
    File {
        w: std::io::BufWriter<std::fs::File>,
        live: PathBuf,
        done: PathBuf,
    },
    Stdout(std::io::Stdout),
}

impl Sink {
    pub fn open(
        out_dir: &Path,
        name: &str,
        format: OutFormat,
        force: bool,
    ) -> anyhow::Result<Self> {
        if out_dir == Path::new("-") {
            return Ok(Sink::Stdout(std::io::stdout()));
        }
        let ext = match format {
            OutFormat::Mot => "txt",
            OutFormat::Jsonl => "jsonl",
        };
        let done = out_dir.join(format!("{name}.{ext}"));
        if done.exists() && !force {
            bail!(
                "{} exists (pass --force to replace results files)",
                done.display()
            );
        }
        let live = out_dir.join(format!("{name}.{ext}.live"));
        let f = std::fs::File::create(&live)
            .with_context(|| format!("{}: cannot create it", live.display()))?;
        Ok(Sink::File {
            w: std::io::BufWriter::new(f),
            live,
            done,
        })
    }

    pub fn write_frame(&mut self, text: &str) -> std::io::Result<()> {
        match self {
            Sink::File { w, .. } => {
                w.write_all(text.as_bytes())?;
                w.flush()
            }
            Sink::Stdout(s) => {
                let mut l = s.lock();
                l.write_all(text.as_bytes())?;
                l.flush()
            }
        }
    }

    /// Closes the file complete: flushed, synced and renamed to its final name.
    pub fn finish(self) -> anyhow::Result<()> {
        if let Sink::File { w, live, done } = self {
            let f = w
                .into_inner()
                .map_err(|e| anyhow::anyhow!("{}: {}", live.display(), e.error()))?;
            f.sync_all()
                .with_context(|| format!("{}: cannot write it", live.display()))?;
            std::fs::rename(&live, &done)
                .with_context(|| format!("{}: cannot rename it", done.display()))?;
        }
        Ok(())
    }
}

/// The rows of one frame in `format`.
fn frame_text(format: OutFormat, frame: u32, time: f64, rows: &[TrackRow]) -> String {
    match format {
        OutFormat::Mot => homview::io::write::mot_results_text(rows),
        OutFormat::Jsonl => {
            let tracks: Vec<serde_json::Value> = rows
                .iter()
                .map(|r| {
                    serde_json::json!({
                        "id": r.id,
                        "bbox": [r.bbox.left, r.bbox.top, r.bbox.width, r.bbox.height],
                        "score": r.score,
                        "class": r.class,
                    })
                })
                .collect();
            let v = serde_json::json!({"frame": frame, "time": time, "tracks": tracks});
            format!("{v}\n")
        }
    }
}

/// Where a stream's decided frames go — its results (a file or standard output) and, with
/// `--render`, its video — with the frame numbers and times of the steps a late decision can
/// still give out.
pub struct StreamOut {
    pub sink: Option<Sink>,
    pub render: Option<LiveRender>,
    pub steps: VecDeque<(u32, f64)>,
    pub format: OutFormat,
    pub latency: usize,
}

impl StreamOut {
    /// Frame `number` (at `time`; its pixels when rendered) was tracked and `decided` are the
    /// rows that gave out (those of the frame `latency` steps back): written once the window
    /// is full.
    pub fn tracked(
        &mut self,
        number: u32,
        time: f64,
        pixels: Option<Vec<u8>>,
        decided: &[TrackRow],
    ) -> anyhow::Result<()> {
        if let (Some(r), Some(p)) = (self.render.as_mut(), pixels) {
            r.hold(p);
        }
        self.steps.push_back((number, time));
        while self.steps.len() > self.latency + 1 {
            self.steps.pop_front();
        }
        if self.latency == 0 || self.steps.len() > self.latency {
            let (number, time) = self.steps[self.steps.len() - self.latency - 1];
            self.write(number, time, decided)?;
        }
        Ok(())
    }

    /// The frames still held back at the end (`held`, oldest first), each under its number.
    pub fn write_held(&mut self, held: Vec<Vec<TrackRow>>) -> anyhow::Result<()> {
        let first_held = self.steps.len().saturating_sub(held.len());
        let steps: Vec<(u32, f64)> = self.steps.iter().skip(first_held).copied().collect();
        for (rows, (number, time)) in held.iter().zip(steps) {
            self.write(number, time, rows)?;
        }
        Ok(())
    }

    fn write(&mut self, number: u32, time: f64, rows: &[TrackRow]) -> anyhow::Result<()> {
        let rows = renumber(rows, number);
        if let Some(sink) = self.sink.as_mut() {
            sink.write_frame(&frame_text(self.format, number, time, &rows))
                .map_err(|e| anyhow!("writing results: {e}"))?;
        }
        if let Some(r) = self.render.as_mut() {
            r.draw_next(&rows)?;
        }
        Ok(())
    }

    /// Completes the results and the video when the stream ended well (`complete`); else the
    /// results keep their `.live` name and the video is removed.
    pub fn finish(&mut self, complete: bool) -> anyhow::Result<()> {
        if let Some(r) = self.render.take() {
            r.finish(complete)?;
        }
        match self.sink.take() {
            Some(sink) if complete => sink.finish(),
            _ => Ok(()),
        }
    }
}

/// `rows` (numbered by tracker step) as rows of frame `number`, sorted by id, as the results of a file are.
fn renumber(rows: &[TrackRow], number: u32) -> Vec<TrackRow> {
    let mut out: Vec<TrackRow> = rows
        .iter()
        .map(|r| TrackRow {
            frame: number,
            ..*r
        })
        .collect();
    out.sort_by_key(|r| r.id);
    out
}
