//! The frame loop of every path that has its frames ahead of the tracker — the file paths
//! offline and online (`--online`, `--latency`) and live streams: [`drive`]. With homographies
//! the camera stage runs on a thread of its own, so features, matching and the homography of
//! frame t+1 are computed while frame t is associated. (A caller of [`super::Tracker::step`]
//! hands over one frame at a time and waits for its tracks: there is no next frame to start
//! on, so there the stages take turns.)
//!
//! The camera sees only frames and detection boxes, never the tracks, so the homographies are
//! the same as when the stages take turns, and so is the output.

use std::collections::VecDeque;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::time::Instant;

use super::driver::Run;
use crate::detection::Detection;
use crate::fhe::{Emitted, FheEngine};

/// One frame for the camera stage, read on its thread.
pub struct CameraFrame<M> {
    /// Frames the source dropped just before this one (a live source's `--max-lag`): the
    /// motion models take them as a longer step.
    pub skipped: usize,
    /// The frame, packed RGBA ([`crate::features::pyramid::pack_rgba`]).
    pub rgba: Vec<u32>,
    /// Its detections.
    pub detections: Vec<Detection>,
    /// What the caller wants back with the frame once it is associated (its number, its
    /// arrival time).
    pub meta: M,
}

/// How long each stage waited for something else, milliseconds summed over the run.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageWaits {
    /// The camera stage waiting for input (decoding, a live source, streamed detections).
    pub camera_for_input: f64,
    /// The camera stage waiting for association to take a finished frame (association is the
    /// slower stage).
    pub camera_for_association: f64,
    /// Association waiting for the camera stage (the camera is the slower stage).
    pub association_for_camera: f64,
}

/// A frame whose homography is known, on its way to association.
struct Measured<M> {
    emitted: Emitted,
    skipped: usize,
    detections: Vec<Detection>,
    meta: M,
}

/// What the caller does with each frame once it is associated: `done(run, meta, result)`
/// with the association's result (write the frame's rows, report progress; an error or
/// `Ok(false)` stops the run).
pub type FrameDone<'d, M> =
    dyn FnMut(&mut Run<'_>, M, crate::Result<()>) -> crate::Result<bool> + 'd;

/// Where the frames come from: called on the camera thread (decode or receive there); `None`
/// at the end.
pub type FrameSource<'s, M> = dyn FnMut() -> Option<crate::Result<CameraFrame<M>>> + Send + 's;

/// Every frame of `next` through `run`, in order, each handed to `done` once associated. With
/// a camera stage ([`Run::take_camera`]) it runs on a thread of its own while this thread
/// associates; without (no homographies), the frames are pushed one by one. Returns how long
/// each stage waited; an error on either side stops both, and the first one is returned.
pub fn drive<M: Send>(
    run: &mut Run<'_>,
    next: &mut FrameSource<'_, M>,
    done: &mut FrameDone<'_, M>,
) -> crate::Result<StageWaits> {
    let Some(mut engine) = run.take_camera() else {
        return in_turns(run, next, done);
    };
    std::thread::scope(|scope| {
        // Offline, a few frames of slack (FHE gives out a key-frame interval at once anyway);
        // online none: the camera measures the next frame and hands it over when association
        // takes it, so a live source's frames wait in its own queue, where `--max-lag` bounds
        // them.
        let slack = if run.is_online() { 0 } else { 4 };
        let (tx, rx) = sync_channel::<Measured<M>>(slack);
        let camera = scope.spawn(move || camera_stage(&mut engine, next, &tx));
        let (associated, waited) = association_stage(run, rx, done);
        let camera_waits = camera
            .join()
            .map_err(|_| crate::Error::Input("the camera thread panicked".into()))?;
        associated?;
        let mut waits = camera_waits?;
        waits.association_for_camera = waited;
        Ok(waits)
    })
}

/// Without a camera stage: each frame pushed through the whole pipeline in turn.
fn in_turns<M>(
    run: &mut Run<'_>,
    next: &mut FrameSource<'_, M>,
    done: &mut FrameDone<'_, M>,
) -> crate::Result<StageWaits> {
    let mut waits = StageWaits::default();
    loop {
        let t = Instant::now();
        let Some(frame) = next() else { break };
        waits.camera_for_input += ms_since(t);
        let frame = frame?;
        let pushed = (|| {
            if frame.skipped > 0 {
                run.pipeline_mut().skip(frame.skipped)?;
            }
            run.push(frame.rgba, frame.detections)
        })();
        if !done(run, frame.meta, pushed)? {
            break;
        }
    }
    Ok(waits)
}

/// The camera thread: every frame through FHE, each one whose homography is known sent on
/// with its detections (offline, several come out at a key frame).
fn camera_stage<M>(
    engine: &mut FheEngine<'_>,
    next: &mut FrameSource<'_, M>,
    tx: &SyncSender<Measured<M>>,
) -> crate::Result<StageWaits> {
    let mut waits = StageWaits::default();
    let mut held: VecDeque<(usize, Vec<Detection>, M)> = VecDeque::new();
    let mut index = 0;
    // Sends what came out; false when association stopped (its error is reported there).
    let send = |emitted: Vec<Emitted>,
                held: &mut VecDeque<(usize, Vec<Detection>, M)>,
                waits: &mut StageWaits|
     -> crate::Result<bool> {
        for e in emitted {
            let (skipped, detections, meta) = held.pop_front().ok_or_else(|| {
                crate::Error::Input(format!("frame {} came out of FHE twice", e.index + 1))
            })?;
            let t = Instant::now();
            let sent = tx.send(Measured {
                emitted: e,
                skipped,
                detections,
                meta,
            });
            waits.camera_for_association += ms_since(t);
            if sent.is_err() {
                return Ok(false);
            }
        }
        Ok(true)
    };
    loop {
        let t = Instant::now();
        let Some(frame) = next() else { break };
        waits.camera_for_input += ms_since(t);
        let frame = frame?;
        if frame.skipped > 0 {
            engine.skip(frame.skipped);
            index += frame.skipped;
        }
        let boxes = frame.detections.iter().map(|d| d.bbox).collect();
        held.push_back((frame.skipped, frame.detections, frame.meta));
        let emitted = engine.push(index, frame.rgba, boxes)?;
        index += 1;
        if !send(emitted, &mut held, &mut waits)? {
            return Ok(waits);
        }
    }
    let emitted = engine.finish()?;
    send(emitted, &mut held, &mut waits)?;
    Ok(waits)
}

/// This thread: association of each measured frame, in order, then `done`. Returns the first
/// error (dropping `rx` stops the camera) and the milliseconds spent waiting for the camera.
fn association_stage<M>(
    run: &mut Run<'_>,
    rx: Receiver<Measured<M>>,
    done: &mut FrameDone<'_, M>,
) -> (crate::Result<()>, f64) {
    let mut waited = 0.0;
    loop {
        let t = Instant::now();
        let Ok(m) = rx.recv() else {
            return (Ok(()), waited);
        };
        waited += ms_since(t);
        let associated = (|| {
            if m.skipped > 0 {
                run.pipeline_mut().skip(m.skipped)?;
            }
            run.associate_emitted(m.emitted, m.detections)
        })();
        match done(run, m.meta, associated) {
            Ok(true) => {}
            Ok(false) => return (Ok(()), waited),
            Err(e) => return (Err(e), waited),
        }
    }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
