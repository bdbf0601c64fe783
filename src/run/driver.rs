//! [`Run`]: the per-frame driver every entry point steps — the [`Pipeline`] (camera motion,
//! appearance, association) and the run's [`Outputs`] (the output policy chosen once, and the
//! accounts), with what the last frame cost. The offline file path pushes a sequence through it
//! (or associates the frames its camera thread emits); the live [`super::Tracker`] pushes one
//! frame per step.

use super::outputs::Outputs;
use super::sequence::TrackSummary;
use crate::detection::{Detection, TrackRow};
use crate::fhe::{FheEngine, FrameDiag, Mode};
use crate::gpu::Compute;
use crate::track::pipeline::{FrameResult, FrameTimes};
use crate::track::{Pipeline, Track, TrackOptions};

/// The per-frame driver (see the module).
pub struct Run<'a> {
    pipeline: Pipeline<'a>,
    outputs: Outputs,
    /// What the last frame cost and where its homography came from.
    last: (FrameTimes, Option<FrameDiag>),
    /// Frames given out so far.
    done: usize,
    mode: Mode,
}

/// The sink of an offline run: each frame as it comes out of the pipeline goes to `outputs`.
fn offline_sink<'s>(
    outputs: &'s mut Outputs,
    last: &'s mut (FrameTimes, Option<FrameDiag>),
    done: &'s mut usize,
) -> impl FnMut(FrameResult<'_>) + 's {
    move |r: FrameResult<'_>| {
        outputs.take(r.index, r.to_prev, &r.times, r.diag.as_ref(), r.tracks);
        *last = (r.times, r.diag);
        *done += 1;
    }
}

impl<'a> Run<'a> {
    /// An offline run over `frames` frames of `width` x `height` (look-ahead FHE; rows kept for
    /// linking and the smoother, see [`Outputs::offline`]).
    pub fn offline(
        compute: &'a Compute,
        opts: &TrackOptions,
        width: usize,
        height: usize,
        frames: usize,
    ) -> Self {
        let mut run = Self {
            pipeline: Pipeline::new(compute, opts, Mode::Offline, width, height),
            outputs: Outputs::offline(opts, frames, (width, height)),
            last: Default::default(),
            done: 0,
            mode: Mode::Offline,
        };
        run.place_only_what_is_read();
        run
    }

    /// The placement filter of each matched track runs only where the outputs read its box
    /// (online as tracked); where they place boxes themselves it would be work thrown away.
    /// (For the file runs only: a live tracker's caller reads [`Track::reported`].)
    fn place_only_what_is_read(&mut self) {
        let read = self.outputs.reads_reported();
        self.pipeline.set_place_reported(read);
    }

    /// An online run (no look-ahead): each frame given out `opts.latency` frames late.
    pub fn online(compute: &'a Compute, opts: &TrackOptions, width: usize, height: usize) -> Self {
        let outputs = Outputs::online(
            opts.latency,
            opts.tracker.interpolate_gaps,
            opts.tracker.smoother_noise(),
            (width, height),
        );
        Self {
            pipeline: Pipeline::new(compute, opts, Mode::Online, width, height),
            outputs,
            last: Default::default(),
            done: 0,
            mode: Mode::Online,
        }
    }

    /// An online run over a file of `frames` frames (what `--online` and `--latency` track):
    /// as [`Self::online`], every frame's rows kept for [`Self::finish`].
    pub fn online_file(
        compute: &'a Compute,
        opts: &TrackOptions,
        width: usize,
        height: usize,
        frames: usize,
    ) -> Self {
        let mut run = Self::online(compute, opts, width, height);
        run.outputs = run.outputs.keeping(frames);
        run.place_only_what_is_read();
        run
    }

    /// Replaces the output policy (a live tracker given a latency after it was made).
    pub fn set_outputs(&mut self, outputs: Outputs) {
        self.outputs = outputs;
    }

    /// One frame (RGBA packed one pixel per `u32`; empty when nothing looks at the pixels) and
    /// its detections. Online, a failed push changes nothing (the pipeline rolls back, and the
    /// outputs take the frame only once it succeeded); offline, frames come out when their
    /// homography is known.
    pub fn push(&mut self, packed: Vec<u32>, detections: Vec<Detection>) -> crate::Result<()> {
        if self.mode == Mode::Offline {
            let mut sink = offline_sink(&mut self.outputs, &mut self.last, &mut self.done);
            return self.pipeline.push(packed, detections, &mut sink);
        }
        let mut last = None;
        self.pipeline.push(packed, detections, &mut |r| {
            last = Some((r.times, r.diag));
        })?;
        if let Some(l) = last {
            self.last = l;
        }
        let index = self.pipeline.frames_pushed() - 1;
        let (times, diag) = &self.last;
        let h = self.pipeline.last_homography();
        let tracks = self.pipeline.last_tracks();
        self.outputs.take(index, h, times, diag.as_ref(), tracks);
        self.done += 1;
        Ok(())
    }

    /// With the camera on a thread of its own ([`Self::take_camera`]): association of one
    /// frame it emitted, with that frame's detections.
    pub fn associate_emitted(
        &mut self,
        e: crate::fhe::Emitted,
        detections: Vec<Detection>,
    ) -> crate::Result<()> {
        let mut sink = offline_sink(&mut self.outputs, &mut self.last, &mut self.done);
        self.pipeline.associate_emitted(e, detections, &mut sink)
    }

    /// Takes the camera stage out to run on its own thread (see
    /// [`super::overlap::drive`] and [`Pipeline::take_camera`]).
    pub fn take_camera(&mut self) -> Option<FheEngine<'a>> {
        self.pipeline.take_camera()
    }

    /// The end of a run over a file ([`Self::offline`] or [`Self::online_file`]): the frames
    /// still held come out; offline, then linking and the gaps (see
    /// [`Outputs::finish_offline`]). The summary's stage times are still sums.
    pub fn finish(mut self, opts: &TrackOptions) -> crate::Result<(Vec<TrackRow>, TrackSummary)> {
        if self.mode == Mode::Online {
            return Ok(self.outputs.finish_kept());
        }
        {
            let mut sink = offline_sink(&mut self.outputs, &mut self.last, &mut self.done);
            self.pipeline.finish(&mut sink)?;
        }
        let size = self.pipeline.size();
        let image_worse = self.pipeline.image_record_favours_boxes();
        let weak_detector = self.pipeline.duplicates_left_out().is_some();
        Ok(self
            .outputs
            .finish_offline(opts, size, image_worse, weak_detector))
    }

    /// Whether this is an online run (no look-ahead).
    pub fn is_online(&self) -> bool {
        self.mode == Mode::Online
    }

    /// Frames given out so far.
    pub fn frames_done(&self) -> usize {
        self.done
    }

    /// The pipeline (its size, the last frame's tracks and homography, ...).
    pub fn pipeline(&self) -> &Pipeline<'a> {
        &self.pipeline
    }

    /// The pipeline, to skip frames (a live source's drops).
    pub fn pipeline_mut(&mut self) -> &mut Pipeline<'a> {
        &mut self.pipeline
    }

    /// The outputs (the rows the last frame gave out, the frames held back).
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The outputs, to flush the frames held back at the end of a stream.
    pub fn outputs_mut(&mut self) -> &mut Outputs {
        &mut self.outputs
    }

    /// What the last frame cost and where its homography came from.
    pub fn last(&self) -> &(FrameTimes, Option<FrameDiag>) {
        &self.last
    }

    /// The tracks of the last frame associated.
    pub fn last_tracks(&self) -> &[Track] {
        self.pipeline.last_tracks()
    }
}
