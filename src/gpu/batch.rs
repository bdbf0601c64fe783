//! One round trip: a [`Batch`] records the uploads, dispatches and downloads of any number of
//! kernels (of one stage or several) into one encoder, submits it once and waits once for
//! every download. Stage code records into it without knowing the backend: on the CPU twins a
//! batch is empty and [`Batch::run`] does nothing.

use super::{Compute, GpuContext, GpuError, Kernel, ReadbackBuffer};

/// A download registered with [`Batch::download`]; its words come from [`Batch::take`].
#[derive(Debug)]
#[must_use]
pub struct Ticket(usize);

struct Download {
    buffer: wgpu::Buffer,
    words: usize,
    /// Read back (by a run); `data` is then taken once.
    done: bool,
    data: Option<Vec<u32>>,
}

/// A recording of GPU work for one round trip.
pub struct Batch {
    ctx: Option<GpuContext>,
    encoder: Option<wgpu::CommandEncoder>,
    downloads: Vec<Download>,
    label: &'static str,
}

impl Batch {
    /// An empty recording on `compute` (on the CPU twins it stays empty).
    pub fn new(compute: &Compute, label: &'static str) -> Self {
        Self {
            ctx: compute.gpu().cloned(),
            encoder: None,
            downloads: Vec::new(),
            label,
        }
    }

    /// An empty recording on a GPU context.
    pub fn on(ctx: &GpuContext, label: &'static str) -> Self {
        Self {
            ctx: Some(ctx.clone()),
            encoder: None,
            downloads: Vec::new(),
            label,
        }
    }

    /// The device, when the batch records GPU work.
    pub fn gpu(&self) -> Option<&GpuContext> {
        self.ctx.as_ref()
    }

    /// The encoder to record into (made on first use). Panics on a CPU batch: only GPU
    /// wrappers record.
    pub fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        let ctx = self.ctx.as_ref().expect("a GPU batch");
        let label = self.label;
        self.encoder.get_or_insert_with(|| {
            ctx.device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
        })
    }

    /// Records one dispatch of `kernel`.
    pub fn dispatch(&mut self, kernel: &Kernel, bind: &wgpu::BindGroup, workgroups: [u32; 3]) {
        kernel.dispatch(self.encoder(), bind, workgroups);
    }

    /// Records a copy of `words` words of `src` into `readback` and registers the download;
    /// after [`Self::run`] its words are in [`Self::take`].
    pub fn download(
        &mut self,
        src: &wgpu::Buffer,
        readback: &ReadbackBuffer,
        words: usize,
    ) -> Ticket {
        if words > 0 {
            readback.copy_from(self.encoder(), src, (4 * words) as u64);
        }
        self.expect(readback, words)
    }

    /// Registers a download of the first `words` words of `readback`, whose copies the caller
    /// recorded into [`Self::encoder`].
    pub fn expect(&mut self, readback: &ReadbackBuffer, words: usize) -> Ticket {
        self.downloads.push(Download {
            buffer: readback.buffer.clone(),
            words,
            done: false,
            data: None,
        });
        Ticket(self.downloads.len() - 1)
    }

    /// Submits what was recorded (one submission) and waits once for every download (one
    /// readback). A no-op when nothing is pending.
    pub fn run(&mut self) -> Result<(), GpuError> {
        let Some(ctx) = self.ctx.clone() else {
            return Ok(());
        };
        if ctx.gather.on() {
            return self.run_gathered(&ctx);
        }
        if let Some(enc) = self.encoder.take() {
            ctx.submit(enc);
        }
        let pending: Vec<usize> = (0..self.downloads.len())
            .filter(|&k| !self.downloads[k].done)
            .collect();
        let buffers: Vec<(&wgpu::Buffer, usize)> = pending
            .iter()
            .map(|&k| (&self.downloads[k].buffer, self.downloads[k].words))
            .filter(|&(_, words)| words > 0)
            .collect();
        let mut read = if buffers.is_empty() {
            Vec::new()
        } else {
            super::kernel::read_mapped(&ctx, &buffers)?
        }
        .into_iter();
        for &k in &pending {
            let d = &mut self.downloads[k];
            d.done = true;
            d.data = Some(if d.words == 0 {
                Vec::new()
            } else {
                read.next()
                    .ok_or(GpuError::Internal("a batch download was not read"))?
            });
        }
        Ok(())
    }

    /// [`Self::run`] in a round with other streams' batches (see [`super::gather`]).
    fn run_gathered(&mut self, ctx: &GpuContext) -> Result<(), GpuError> {
        let commands = self.encoder.take().map(wgpu::CommandEncoder::finish);
        let pending: Vec<usize> = (0..self.downloads.len())
            .filter(|&k| !self.downloads[k].done)
            .collect();
        if commands.is_none() && pending.is_empty() {
            return Ok(());
        }
        let buffers = pending
            .iter()
            .map(|&k| (self.downloads[k].buffer.clone(), self.downloads[k].words))
            .collect();
        let words = ctx.gather.run(ctx, commands, buffers)?;
        for (&k, w) in pending.iter().zip(words) {
            let d = &mut self.downloads[k];
            d.done = true;
            d.data = Some(w);
        }
        Ok(())
    }

    /// The words of a download (running the batch first if it has not run).
    pub fn take(&mut self, ticket: Ticket) -> Result<Vec<u32>, GpuError> {
        if !self.downloads[ticket.0].done {
            self.run()?;
        }
        self.downloads[ticket.0]
            .data
            .take()
            .ok_or(GpuError::Internal("a batch download was taken twice"))
    }
}

/// A value a wrapper computed now (the CPU twin, or a GPU fallback) or will have after its
/// batch runs.
pub enum Pending<T> {
    /// Already known.
    Ready(T),
    /// In a batch download: the ticket and how many records it holds.
    Gpu(Ticket, usize),
}
