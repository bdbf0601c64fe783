//! Several streams' frames in one submission: when trackers on several threads share a device
//! (`--jobs N`, several live URLs, an embedder's streams on one [`crate::Engine`]), the frame
//! batches ([`super::Batch::run`]) that are ready at about the same time are submitted together
//! and read back with one wait, as DeepStream's tracker takes a batch of streams per call. Each
//! batch gets exactly its own results, so the output is that of one stream at a time.
//!
//! The first batch to arrive leads a round: it waits until as many batches as there are
//! streams have joined, or until a short window has passed, then submits every command buffer
//! of the round in one `queue.submit` and maps every readback buffer behind one device poll;
//! the others wait for their share. With one stream (the default) batches go straight through.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use super::{GpuContext, GpuError};

/// One batch waiting for its round.
struct Job {
    id: u64,
    commands: Option<wgpu::CommandBuffer>,
    buffers: Vec<(wgpu::Buffer, usize)>,
}

#[derive(Default)]
struct Round {
    /// Batches that joined the open round.
    jobs: Vec<Job>,
    /// Whether a leader is gathering the open round.
    leading: bool,
    /// Results of finished rounds not yet taken, by batch.
    results: HashMap<u64, Result<Vec<Vec<u32>>, String>>,
}

/// The device's gatherer (see the module).
pub struct Gatherer {
    round: Mutex<Round>,
    changed: Condvar,
    next_id: AtomicU64,
    /// Streams expected per round; 1 turns gathering off.
    streams: AtomicUsize,
    /// How long a leader waits for the others, microseconds.
    window_us: AtomicU64,
}

impl Default for Gatherer {
    fn default() -> Self {
        Self {
            round: Mutex::new(Round::default()),
            changed: Condvar::new(),
            next_id: AtomicU64::new(0),
            streams: AtomicUsize::new(1),
            window_us: AtomicU64::new(500),
        }
    }
}

impl Gatherer {
    /// Gathers the batches of up to `streams` streams per round, a leader waiting at most
    /// `window` for them (1 stream: off).
    pub fn set(&self, streams: usize, window: Duration) {
        self.streams.store(streams.max(1), Ordering::SeqCst);
        self.window_us.store(
            window.as_micros().min(u64::MAX as u128) as u64,
            Ordering::SeqCst,
        );
    }

    /// Whether batches are gathered.
    pub fn on(&self) -> bool {
        self.streams.load(Ordering::SeqCst) > 1
    }

    /// Submits `commands` and reads `buffers` (words each) in a round with the other streams'
    /// batches; returns this batch's words, buffer by buffer.
    pub fn run(
        &self,
        ctx: &GpuContext,
        commands: Option<wgpu::CommandBuffer>,
        buffers: Vec<(wgpu::Buffer, usize)>,
    ) -> Result<Vec<Vec<u32>>, GpuError> {
        let id = self.next_id.fetch_add(1, Ordering::SeqCst);
        let mut round = self.round.lock().unwrap_or_else(|p| p.into_inner());
        round.jobs.push(Job {
            id,
            commands,
            buffers,
        });
        self.changed.notify_all();
        if round.leading {
            // Another batch leads this round: wait for its results.
            loop {
                if let Some(r) = round.results.remove(&id) {
                    return r.map_err(GpuError::Readback);
                }
                round = self.changed.wait(round).unwrap_or_else(|p| p.into_inner());
            }
        }
        round.leading = true;
        let streams = self.streams.load(Ordering::SeqCst);
        let deadline =
            Instant::now() + Duration::from_micros(self.window_us.load(Ordering::SeqCst));
        while round.jobs.len() < streams {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            round = self
                .changed
                .wait_timeout(round, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
        let mut jobs = std::mem::take(&mut round.jobs);
        // Batches arriving from now on open the next round.
        round.leading = false;
        drop(round);
        let read = Self::submit_and_read(ctx, &mut jobs);
        let mut round = self.round.lock().unwrap_or_else(|p| p.into_inner());
        let mut mine = None;
        match read {
            Ok(mut words) => {
                for job in &jobs {
                    let rest = words.split_off(job.buffers.len());
                    let own = std::mem::replace(&mut words, rest);
                    if job.id == id {
                        mine = Some(Ok(own));
                    } else {
                        round.results.insert(job.id, Ok(own));
                    }
                }
            }
            Err(e) => {
                let text = e.to_string();
                for job in &jobs {
                    if job.id == id {
                        mine = Some(Err(text.clone()));
                    } else {
                        round.results.insert(job.id, Err(text.clone()));
                    }
                }
            }
        }
        self.changed.notify_all();
        drop(round);
        mine.unwrap_or_else(|| Err("a gathered batch lost its results".into()))
            .map_err(GpuError::Readback)
    }

    /// One submission of every job's commands, one wait for every job's buffers (in job order).
    fn submit_and_read(ctx: &GpuContext, jobs: &mut [Job]) -> Result<Vec<Vec<u32>>, GpuError> {
        let commands: Vec<wgpu::CommandBuffer> =
            jobs.iter_mut().filter_map(|j| j.commands.take()).collect();
        if !commands.is_empty() {
            ctx.submit_buffers(commands);
        }
        let buffers: Vec<(&wgpu::Buffer, usize)> = jobs
            .iter()
            .flat_map(|j| j.buffers.iter().map(|(b, w)| (b, *w)))
            .collect();
        // Buffers of no words are not mapped; they read as empty.
        let to_map: Vec<(&wgpu::Buffer, usize)> =
            buffers.iter().copied().filter(|&(_, w)| w > 0).collect();
        let mut read = if to_map.is_empty() {
            Vec::new()
        } else {
            super::kernel::read_mapped(ctx, &to_map)?
        }
        .into_iter();
        buffers
            .iter()
            .map(|&(_, w)| {
                if w == 0 {
                    Ok(Vec::new())
                } else {
                    read.next()
                        .ok_or(GpuError::Internal("a gathered download was not read"))
                }
            })
            .collect()
    }
}
