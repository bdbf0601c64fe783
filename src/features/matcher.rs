//! Brute-force 2-NN Hamming matching (`shaders/hamming.wgsl`): the CPU twin and the host's
//! ratio test and mutual check.

use super::brief::Descriptor;
use super::nearest::TrainColumns;

/// Best train index, best and second-best distance for one query (257 = none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Nearest {
    /// Index of the nearest train descriptor (`u32::MAX` when there is none).
    pub best: u32,
    /// Hamming distance to the nearest.
    pub best_dist: u32,
    /// Hamming distance to the second nearest.
    pub second_dist: u32,
}

/// Hamming distance of two descriptors.
pub fn hamming(a: &Descriptor, b: &Descriptor) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum()
}

/// A descriptor as four 64-bit words: four popcounts per pair instead of eight (the same
/// distances).
fn wide(d: &Descriptor) -> [u64; 4] {
    std::array::from_fn(|i| d[2 * i] as u64 | (d[2 * i + 1] as u64) << 32)
}

/// CPU twin of `hamming.wgsl`.
pub fn match_cpu(query: &[Descriptor], train: &[Descriptor]) -> Vec<Nearest> {
    use rayon::prelude::*;
    let train64: Vec<[u64; 4]> = train.iter().map(wide).collect();
    let columns = TrainColumns::new(&train64);
    // Each query is independent: data-parallel, the same result as one at a time.
    query
        .par_iter()
        .map(|q| columns.nearest(&wide(q)))
        .collect()
}

/// Matches that pass Lowe's ratio test in the forward direction (`forward[q]` is the 2-NN of
/// `query[q]` among `train`) and are mutual nearest neighbours: (query index, train index).
///
/// The backward direction is only needed for the trains that survive the ratio test, so it is
/// computed here on the host for those few (a full second GPU pass cost as much as the first).
/// Ties go to the lower query index, as in the kernel.
pub fn filter_matches(
    forward: &[Nearest],
    query: &[Descriptor],
    train: &[Descriptor],
    ratio: f32,
    max_dist: u32,
) -> Vec<(usize, usize)> {
    let q64: Vec<[u64; 4]> = query.iter().map(wide).collect();
    let query_columns = TrainColumns::new(&q64);
    // Ratio and distance tests first; then the mutual check, each distinct train descriptor's
    // nearest query found once, data-parallel (the first nearest on ties, as one at a time).
    let passing: Vec<(usize, usize)> = forward
        .iter()
        .enumerate()
        .filter(|(_, n)| {
            n.best != u32::MAX
                && n.best_dist <= max_dist
                && (n.best_dist as f32) < ratio * n.second_dist as f32
        })
        .map(|(q, n)| (q, n.best as usize))
        .collect();
    let mut targets: Vec<usize> = passing.iter().map(|p| p.1).collect();
    targets.sort_unstable();
    targets.dedup();
    use rayon::prelude::*;
    let back: Vec<usize> = targets
        .par_iter()
        .map(|&t| {
            // The first nearest on ties, as the loop over queries one at a time.
            match query_columns.nearest(&wide(&train[t])).best {
                u32::MAX => usize::MAX,
                q => q as usize,
            }
        })
        .collect();
    passing
        .into_iter()
        .filter(|&(q, t)| targets.binary_search(&t).is_ok_and(|k| back[k] == q))
        .collect()
}

/// Parameters of `shaders/hamming.wgsl` (mirrors its `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct HammingParams {
    queries: u32,
    trains: u32,
    _pad0: u32,
    _pad1: u32,
}

/// Queries per invocation of `shaders/hamming.wgsl` (its `QUERIES_PER_INVOCATION`).
pub const QUERIES_PER_INVOCATION: usize = 4;

/// GPU matcher with buffers for up to `capacity` descriptors per side, made once.
pub struct GpuMatcher {
    kernel: crate::gpu::Kernel,
    params: crate::gpu::StorageBuffer,
    query: crate::gpu::StorageBuffer,
    train: crate::gpu::StorageBuffer,
    result: crate::gpu::StorageBuffer,
    readback: crate::gpu::ReadbackBuffer,
    bind: wgpu::BindGroup,
    /// Most descriptors per side.
    pub capacity: usize,
}

impl GpuMatcher {
    /// Buffers for up to `capacity` descriptors per side.
    pub fn new(ctx: &crate::gpu::GpuContext, capacity: usize) -> Self {
        use crate::gpu::{ReadbackBuffer, StorageBuffer};
        let kernel = ctx.kernel(crate::gpu::KernelId::Hamming);
        let params = StorageBuffer::params::<HammingParams>(ctx, "hamming params");
        let query = StorageBuffer::new(ctx, "query descriptors", 8 * capacity);
        let train = StorageBuffer::new(ctx, "train descriptors", 8 * capacity);
        let result = StorageBuffer::new(ctx, "hamming result", 3 * capacity);
        let readback = ReadbackBuffer::new(ctx, "hamming readback", (12 * capacity) as u64);
        let bind = kernel.bind(
            ctx,
            &[
                (0, &params.buffer),
                (1, &query.buffer),
                (2, &train.buffer),
                (3, &result.buffer),
            ],
        );
        Self {
            kernel,
            params,
            query,
            train,
            result,
            readback,
            bind,
            capacity,
        }
    }

    /// 2-NN of every query among `train` (at most `capacity` each).
    pub fn run(
        &self,
        ctx: &crate::gpu::GpuContext,
        query: &[Descriptor],
        train: &[Descriptor],
    ) -> Result<Vec<Nearest>, crate::gpu::GpuError> {
        self.run_timed(ctx, query, train, None)
    }

    /// As [`Self::run`], timed under "matching" when a profiler is given.
    pub fn run_timed(
        &self,
        ctx: &crate::gpu::GpuContext,
        query: &[Descriptor],
        train: &[Descriptor],
        profiler: Option<&crate::gpu::Profiler>,
    ) -> Result<Vec<Nearest>, crate::gpu::GpuError> {
        assert!(
            query.len() <= self.capacity && train.len() <= self.capacity,
            "matcher capacity"
        );
        if query.is_empty() {
            return Ok(Vec::new());
        }
        self.params.write_params(
            ctx,
            &HammingParams {
                queries: query.len() as u32,
                trains: train.len() as u32,
                _pad0: 0,
                _pad1: 0,
            },
        );
        self.query.write(ctx, query);
        if !train.is_empty() {
            self.train.write(ctx, train);
        }
        // A sentinel proves every result is written.
        self.result
            .write(ctx, &vec![0xdead_beefu32; 3 * query.len()]);
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("hamming"),
            });
        self.kernel.dispatch_timed(
            &mut enc,
            &self.bind,
            [
                query
                    .len()
                    .div_ceil(QUERIES_PER_INVOCATION * crate::gpu::WORKGROUP_SIZE as usize)
                    as u32,
                1,
                1,
            ],
            profiler,
            "matching",
        );
        if let Some(p) = profiler {
            p.resolve(&mut enc);
        }
        self.readback
            .copy_from(&mut enc, &self.result.buffer, (12 * query.len()) as u64);
        let mut words = vec![0u32; 3 * query.len()];
        self.readback.submit_and_read(ctx, enc, &mut words)?;
        Ok(words
            .chunks_exact(3)
            .map(|c| Nearest {
                best: c[0],
                best_dist: c[1],
                second_dist: c[2],
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::assert_mirrors_wgsl;

    #[test]
    fn params_mirror_the_shader() {
        assert_mirrors_wgsl!(
            HammingParams,
            include_str!("../../shaders/hamming.wgsl"),
            [queries, trains, _pad0, _pad1]
        );
        let src = include_str!("../../shaders/hamming.wgsl");
        let line = format!("const QUERIES_PER_INVOCATION: u32 = {QUERIES_PER_INVOCATION}u;");
        assert!(src.contains(&line));
    }
}
