//! `--render DIR` of a live run: `DIR/stream<k>.mp4` written as the stream goes, each frame
//! with the boxes, ids and classes decided for it (with a latency, the frame that far back:
//! its pixels are held until then), finished and renamed into place when the stream ends or
//! the run is stopped. Trails need the whole result and are drawn by the file path only.

use std::collections::VecDeque;
use std::path::Path;

use homview::detection::TrackRow;
use homview::geometry::Homography;
use homview::render::{ClassNames, FrameSink, Renderer};

/// One stream's video being rendered.
pub struct LiveRender {
    sink: FrameSink,
    names: ClassNames,
    /// The pixels (RGBA) of the frames whose rows are not decided yet, oldest first.
    held: VecDeque<Vec<u8>>,
    size: (u32, u32),
}

impl LiveRender {
    /// Starts `DIR/<name>.mp4` for frames of `width` x `height` at `fps`.
    pub fn create(
        dir: &Path,
        name: &str,
        (width, height): (u32, u32),
        fps: f64,
        names: ClassNames,
    ) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("--render {}: cannot create it: {e}", dir.display()))?;
        let out = dir.join(format!("{name}.mp4"));
        let sink = FrameSink::create(&out, width, height, fps as f32)?;
        Ok(Self {
            sink,
            names,
            held: VecDeque::new(),
            size: (width, height),
        })
    }

    /// Holds the next frame's pixels until its rows are decided.
    pub fn hold(&mut self, rgba: Vec<u8>) {
        self.held.push_back(rgba);
    }

    /// Draws the oldest held frame with `rows` (the rows decided for it) and adds it.
    pub fn draw_next(&mut self, rows: &[TrackRow]) -> anyhow::Result<()> {
        let Some(rgba) = self.held.pop_front() else {
            return Ok(());
        };
        let (w, h) = self.size;
        let Some(frame) = image::RgbaImage::from_raw(w, h, rgba) else {
            anyhow::bail!("--render: a frame of the wrong size");
        };
        let mut img = image::DynamicImage::ImageRgba8(frame).to_rgb8();
        // One frame's rows alone: boxes and labels (no trail).
        let rows: Vec<TrackRow> = rows.iter().map(|r| TrackRow { frame: 1, ..*r }).collect();
        Renderer::new(&rows, &[Homography::identity()], 0)
            .with_class_names(self.names.clone())
            .draw(0, &mut img);
        self.sink.push(&img)?;
        Ok(())
    }

    /// Finishes the video (complete, renamed into place) when `complete`, else removes it.
    pub fn finish(self, complete: bool) -> anyhow::Result<()> {
        if complete {
            self.sink.finish()?;
        } else {
            self.sink.abort();
        }
        Ok(())
    }
}
