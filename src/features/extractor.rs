//! Feature extraction for key-frame homography estimation: gray pyramid, FAST-9 + NMS + per-cell
//! selection, Gaussian smoothing, orientation and rotated BRIEF, all recorded into one GPU
//! submission with one readback; or the same steps through the CPU twins.

use super::brief::DescriptorRecord;
use super::brief::{
    describe_cpu, describe_cpu_by_offsets, pattern_table, smooth_cpu, Descriptor,
    DescriptorBuffers, DescriptorLevel, GpuDescriptors, PatternOffsets, MARGIN,
};
use super::fast::CandidateRecord;
use super::fast::{
    fast_scores_cpu, grid, select_cpu, Candidate, CornerBuffers, CornerLevel, GpuCorners, PER_CELL,
};
use super::pyramid::{pyramid_cpu, GpuPyramid, Pyramid, PyramidLayout};
use crate::gpu::{GpuContext, GpuError, ReadbackBuffer, StorageBuffer};

/// Words per slot of the candidates buffer, of the descriptors buffer, and of both together
/// (the readback holds all candidates, then all descriptors).
const CANDIDATE_WORDS: usize = std::mem::size_of::<CandidateRecord>() / 4;
const DESCRIPTOR_WORDS: usize = std::mem::size_of::<DescriptorRecord>() / 4;
const SLOT_WORDS: usize = CANDIDATE_WORDS + DESCRIPTOR_WORDS;

/// Settings of feature extraction on key frames.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeatureConfig {
    /// Levels on which corners are detected.
    pub levels: usize,
    /// First detection level; `None` picks the first whose width is at most 1024 px, because
    /// full-resolution FAST on software Vulkan costs more than it adds.
    pub first_level: Option<usize>,
    /// FAST intensity threshold.
    pub threshold: u32,
    /// Grid cell side, pixels of the level.
    pub cell: usize,
    /// Global cap on the number of features.
    pub max_features: usize,
    /// A key frame with fewer than `faint_below` features at `threshold`, and darker than
    /// `faint_darker_than`, is extracted again at this lower threshold: a night picture's corners
    /// are faint, and at 20 its frames keep 270-510 features where textured ones keep 1530-2000
    /// (the cap). Held-out HOTA offline / online at night +1.20 / +0.99 (seeds 1001-1002) and
    /// +1.16 / +1.17 (1005-1006, never used before), every other scene unchanged; without the
    /// darkness condition snow lost (-0.03 online held out, -0.05 offline on seeds 1003-1004).
    /// 0 turns it off.
    pub faint_threshold: u32,
    /// See `faint_threshold`.
    pub faint_below: usize,
    /// ... and only a frame whose mean luminance (BT.601, 0-255, over every fourth pixel of every
    /// fourth row, [`crate::appearance::contrast::luminance_stats`]) is below this: FAST's threshold is a grey-level difference, and a dark picture (night) has
    /// every contrast compressed, so a lower threshold finds its corners again; a bright flat one
    /// (snow) has few corners, not faint ones, and the lower threshold adds drifts that match
    /// badly. 256 lets every frame short of features be extracted again.
    pub faint_darker_than: u32,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            levels: 3,
            first_level: None,
            threshold: 20,
            cell: 24,
            max_features: 2000,
            faint_threshold: 12,
            faint_below: 600,
            faint_darker_than: 45,
        }
    }
}

impl FeatureConfig {
    /// The settings to extract the `width` x `height` frame `rgba` (packed RGBA) again with,
    /// when its `found` features are too few and it is dark enough (see
    /// [`Self::faint_threshold`]); `None` when not. The luminance is read only of a frame
    /// already short of features.
    pub fn faint(
        &self,
        found: usize,
        rgba: &[u32],
        width: usize,
        height: usize,
    ) -> Option<FeatureConfig> {
        let dark = || {
            let (mean, _) = crate::appearance::contrast::luminance_stats(rgba, width, height);
            mean < f64::from(self.faint_darker_than)
        };
        (self.faint_threshold > 0
            && self.faint_threshold < self.threshold
            && found < self.faint_below
            && (self.faint_darker_than > 255 || dark()))
        .then(|| FeatureConfig {
            threshold: self.faint_threshold,
            ..self.clone()
        })
    }

    /// The first detection level for frames `width` pixels wide.
    pub fn first_level_for(&self, width: usize) -> usize {
        self.first_level.unwrap_or_else(|| {
            let mut l = 0;
            while (width >> l) > 1024 {
                l += 1;
            }
            l
        })
    }
}

/// A feature in full-resolution pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keypoint {
    /// Column, full-resolution pixels.
    pub x: f32,
    /// Row, full-resolution pixels.
    pub y: f32,
    /// Pyramid level it was detected on.
    pub level: u8,
    /// FAST score.
    pub score: u32,
    /// Orientation bin (of `BINS`).
    pub bin: u8,
}

/// Keypoints of one frame and their descriptors (same order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Features {
    /// The keypoints.
    pub keypoints: Vec<Keypoint>,
    /// One rBRIEF descriptor per keypoint.
    pub descriptors: Vec<Descriptor>,
}

/// One detection level's slots as the kernels write them (tests): level, candidates, and
/// descriptors with their orientation bins.
pub type RawLevelSlots = (usize, Vec<Candidate>, Vec<(Descriptor, u32)>);

/// One detection level's slots, as read back.
struct LevelSlots {
    level: usize,
    candidates: Vec<Candidate>,
    descriptors: Vec<(Descriptor, u32)>,
}

/// Applies the global cap: best-of-cell corners of every cell first (strongest first), then the
/// second of every cell, and so on, so features stay spread over the frame.
fn finish(levels: Vec<LevelSlots>, max_features: usize) -> Features {
    let kept = cap(&levels, max_features);
    Features {
        keypoints: kept.iter().map(|k| k.2).collect(),
        descriptors: kept
            .iter()
            .map(|&(l, slot, _)| levels[l].descriptors[slot].0)
            .collect(),
    }
}

/// The slots the global cap keeps, in order: (position in `levels`, slot, keypoint with its
/// bin). It reads only the candidates (and the bins of the kept slots, when described).
fn cap(levels: &[LevelSlots], max_features: usize) -> Vec<(usize, usize, Keypoint)> {
    let mut all: Vec<(usize, u32, usize, usize, Keypoint)> = Vec::new();
    for (li, l) in levels.iter().enumerate() {
        let scale = (1usize << l.level) as f32;
        for (slot, c) in l.candidates.iter().enumerate() {
            if c.score == 0 {
                continue;
            }
            let kp = Keypoint {
                // Centre of the level pixel in full-resolution coordinates.
                x: (c.x as f32 + 0.5) * scale - 0.5,
                y: (c.y as f32 + 0.5) * scale - 0.5,
                level: l.level as u8,
                score: c.score,
                bin: l.descriptors.get(slot).map_or(0, |d| d.1 as u8),
            };
            all.push((slot % PER_CELL, c.score, li, slot, kp));
        }
    }
    // Stable: ties keep level and slot order.
    all.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)));
    all.truncate(max_features);
    all.into_iter().map(|a| (a.2, a.3, a.4)).collect()
}

/// The whole extraction through the CPU twins.
pub fn extract_cpu(rgba: &[u32], width: usize, height: usize, cfg: &FeatureConfig) -> Features {
    extract_cpu_with_pyramid(rgba, width, height, cfg, 0).0
}

/// [`extract_cpu`], also giving back the pyramid it was found on, with at least
/// `pyramid_levels` levels (FHE keeps a key frame's pyramid for its guided search, so it is
/// built once). The features are the same whatever `pyramid_levels` is.
pub fn extract_cpu_with_pyramid(
    rgba: &[u32],
    width: usize,
    height: usize,
    cfg: &FeatureConfig,
    pyramid_levels: usize,
) -> (Features, Pyramid) {
    let detect = cfg.first_level_for(width) + cfg.levels;
    let pyr = pyramid_cpu(rgba, width, height, detect.max(pyramid_levels));
    (extract_cpu_on_pyramid(&pyr, cfg), pyr)
}

/// [`extract_cpu`] on a frame's pyramid already built (with at least the levels `cfg`
/// detects on): a second pass at another threshold needs no second pyramid.
pub fn extract_cpu_on_pyramid(pyr: &Pyramid, cfg: &FeatureConfig) -> Features {
    use rayon::prelude::*;
    let first = cfg.first_level_for(pyr.levels[0].width);
    let detect = first + cfg.levels;
    let table = pattern_table();
    let mut levels = Vec::new();
    let mut smoothed = Vec::new();
    for (l, img) in pyr.levels.iter().enumerate().take(detect).skip(first) {
        let scores = fast_scores_cpu(img, cfg.threshold);
        let candidates = select_cpu(&scores, img.width, img.height, cfg.cell, MARGIN);
        smoothed.push(smooth_cpu(img));
        levels.push(LevelSlots {
            level: l,
            candidates,
            descriptors: Vec::new(),
        });
    }
    // Only the slots the cap keeps are described (the cap reads scores, not descriptors):
    // the same features as describing every slot, as the GPU path does. Data-parallel.
    let kept = cap(&levels, cfg.max_features);
    let offsets: Vec<PatternOffsets> = smoothed
        .iter()
        .map(|s| PatternOffsets::new(&table, s.width))
        .collect();
    let described: Vec<(Descriptor, u32)> = kept
        .par_iter()
        .map(|&(li, slot, _)| {
            let l = &levels[li];
            describe_cpu_by_offsets(
                &pyr.levels[l.level],
                &smoothed[li],
                &l.candidates[slot],
                &table,
                &offsets[li],
            )
        })
        .collect();
    Features {
        keypoints: kept
            .iter()
            .zip(&described)
            .map(|(k, d)| Keypoint {
                bin: d.1 as u8,
                ..k.2
            })
            .collect(),
        descriptors: described.into_iter().map(|d| d.0).collect(),
    }
}

/// One detection level's bindings.
struct GpuLevel {
    level: usize,
    first_slot: usize,
    slots: usize,
    corners: CornerLevel,
    descriptors: DescriptorLevel,
}

/// GPU feature extraction for one frame size; all buffers are created once.
pub struct GpuFeatures {
    /// The settings it was built for.
    pub cfg: FeatureConfig,
    /// The frame's pyramid (FHE's guided search reads it too).
    pub pyramid: GpuPyramid,
    corner_kernels: GpuCorners,
    descriptor_kernels: GpuDescriptors,
    levels: Vec<GpuLevel>,
    candidates: StorageBuffer,
    descriptors: StorageBuffer,
    total_slots: usize,
    readback: ReadbackBuffer,
    _keep: Vec<StorageBuffer>,
}

impl GpuFeatures {
    /// Buffers and bindings for `width` x `height` frames.
    pub fn new(ctx: &GpuContext, width: usize, height: usize, cfg: &FeatureConfig) -> Self {
        let first = cfg.first_level_for(width);
        // Two levels more than detection uses: FHE's coarse-to-fine guided search starts there.
        let pyramid = GpuPyramid::new(ctx, width, height, first + cfg.levels + 2);
        let layout: PyramidLayout = pyramid.layout.clone();
        let corner_kernels = GpuCorners::new(ctx);
        let descriptor_kernels = GpuDescriptors::new(ctx);
        let tmp = StorageBuffer::new(ctx, "smooth tmp", layout.total_words);
        let smooth = StorageBuffer::new(ctx, "smooth", layout.total_words);
        let det_levels: Vec<_> = layout
            .levels
            .iter()
            .enumerate()
            .skip(first)
            .take(cfg.levels)
            .collect();
        let score_words: usize = det_levels.iter().map(|(_, l)| l.width * l.height).sum();
        let total_slots: usize = det_levels
            .iter()
            .map(|(_, l)| {
                let (a, b) = grid(l.width, l.height, cfg.cell);
                a * b * PER_CELL
            })
            .sum();
        let scores = StorageBuffer::new(ctx, "fast scores", score_words);
        let candidates = StorageBuffer::new(ctx, "candidates", CANDIDATE_WORDS * total_slots);
        let descriptors = StorageBuffer::new(ctx, "descriptors", DESCRIPTOR_WORDS * total_slots);
        let table_words = pattern_table();
        let table = StorageBuffer::new(ctx, "brief table", table_words.len());
        table.write(ctx, &table_words);
        let corner_buffers = CornerBuffers {
            pyramid: &pyramid.buffer.buffer,
            scores: &scores.buffer,
            candidates: &candidates.buffer,
        };
        let descriptor_buffers = DescriptorBuffers {
            pyramid: &pyramid.buffer.buffer,
            smooth_tmp: &tmp.buffer,
            smoothed: &smooth.buffer,
            candidates: &candidates.buffer,
            table: &table.buffer,
            descriptors: &descriptors.buffer,
        };
        let mut levels = Vec::new();
        let (mut score_off, mut slot) = (0usize, 0usize);
        for (li, l) in det_levels {
            let (cx, cy) = grid(l.width, l.height, cfg.cell);
            let slots = cx * cy * PER_CELL;
            let corners = corner_kernels.level(
                ctx,
                l,
                cfg.threshold,
                cfg.cell,
                MARGIN,
                score_off,
                slot,
                &corner_buffers,
            );
            let descriptors = descriptor_kernels.level(ctx, l, slot, slots, &descriptor_buffers);
            levels.push(GpuLevel {
                level: li,
                first_slot: slot,
                slots,
                corners,
                descriptors,
            });
            score_off += l.width * l.height;
            slot += slots;
        }
        let keep = vec![tmp, smooth, scores, table];
        let readback = ReadbackBuffer::new(
            ctx,
            "features readback",
            (SLOT_WORDS * total_slots * 4) as u64,
        );
        Self {
            cfg: cfg.clone(),
            pyramid,
            corner_kernels,
            descriptor_kernels,
            levels,
            candidates,
            descriptors,
            total_slots,
            readback,
            _keep: keep,
        }
    }

    /// Records every dispatch of one frame and the copies for its readback.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        rgba: &[u32],
        profiler: Option<&crate::gpu::Profiler>,
    ) {
        self.pyramid.encode_timed(ctx, encoder, rgba, profiler);
        for l in &self.levels {
            self.descriptor_kernels
                .encode_smooth(encoder, &l.descriptors, profiler);
            self.corner_kernels.encode(encoder, &l.corners, profiler);
            self.descriptor_kernels
                .encode_brief(encoder, &l.descriptors, profiler);
        }
        if let Some(p) = profiler {
            p.resolve(encoder);
        }
        let cand_bytes = (CANDIDATE_WORDS * self.total_slots * 4) as u64;
        encoder.copy_buffer_to_buffer(
            &self.candidates.buffer,
            0,
            &self.readback.buffer,
            0,
            cand_bytes,
        );
        encoder.copy_buffer_to_buffer(
            &self.descriptors.buffer,
            0,
            &self.readback.buffer,
            cand_bytes,
            (DESCRIPTOR_WORDS * self.total_slots * 4) as u64,
        );
    }

    /// Extracts the features of one frame (packed RGBA).
    pub fn extract(&self, ctx: &GpuContext, rgba: &[u32]) -> Result<Features, GpuError> {
        let raw = self.run_raw(ctx, rgba, None)?;
        Ok(finish(raw, self.cfg.max_features))
    }

    /// [`Self::extract`], and again at [`FeatureConfig::faint_threshold`] when the frame has
    /// too few features (the CPU twins' [`extract_cpu_with_pyramid`] with the same rule).
    pub fn extract_faint_aware(
        &mut self,
        ctx: &GpuContext,
        rgba: &[u32],
    ) -> Result<Features, GpuError> {
        let f = self.extract(ctx, rgba)?;
        let (w, h) = (self.pyramid.layout.width, self.pyramid.layout.height);
        let Some(faint) = self.cfg.faint(f.keypoints.len(), rgba, w, h) else {
            return Ok(f);
        };
        self.set_threshold(ctx, faint.threshold);
        let again = self.extract(ctx, rgba);
        let threshold = self.cfg.threshold;
        self.set_threshold(ctx, threshold);
        again
    }

    /// FAST's threshold on every level for the frames extracted from now on.
    fn set_threshold(&mut self, ctx: &GpuContext, threshold: u32) {
        for l in &mut self.levels {
            l.corners.set_threshold(ctx, threshold);
        }
    }

    /// As [`Self::extract`], with GPU timestamps per stage written into `profiler`.
    pub fn extract_profiled(
        &self,
        ctx: &GpuContext,
        rgba: &[u32],
        profiler: &crate::gpu::Profiler,
    ) -> Result<Features, GpuError> {
        let raw = self.run_raw(ctx, rgba, Some(profiler))?;
        Ok(finish(raw, self.cfg.max_features))
    }

    /// Per-level slots as the kernels wrote them (tests compare these with the CPU twins).
    fn run_raw(
        &self,
        ctx: &GpuContext,
        rgba: &[u32],
        profiler: Option<&crate::gpu::Profiler>,
    ) -> Result<Vec<LevelSlots>, GpuError> {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("features"),
            });
        self.encode(ctx, &mut encoder, rgba, profiler);
        let mut words = vec![0u32; SLOT_WORDS * self.total_slots];
        self.readback.submit_and_read(ctx, encoder, &mut words)?;
        let (cand, desc) = words.split_at(CANDIDATE_WORDS * self.total_slots);
        let cand: &[CandidateRecord] = bytemuck::cast_slice(cand);
        let desc: &[DescriptorRecord] = bytemuck::cast_slice(desc);
        Ok(self
            .levels
            .iter()
            .map(|l| {
                let candidates = (l.first_slot..l.first_slot + l.slots)
                    .map(|s| Candidate {
                        x: (cand[s].pos & 0xffff) as u16,
                        y: (cand[s].pos >> 16) as u16,
                        score: cand[s].score,
                    })
                    .collect();
                let descriptors = (l.first_slot..l.first_slot + l.slots)
                    .map(|s| (desc[s].bits, desc[s].bin))
                    .collect();
                LevelSlots {
                    level: l.level,
                    candidates,
                    descriptors,
                }
            })
            .collect())
    }

    /// Raw slots for tests: per level (candidates, descriptors with bins).
    #[doc(hidden)]
    pub fn raw_slots(
        &self,
        ctx: &GpuContext,
        rgba: &[u32],
    ) -> Result<Vec<RawLevelSlots>, GpuError> {
        Ok(self
            .run_raw(ctx, rgba, None)?
            .into_iter()
            .map(|l| (l.level, l.candidates, l.descriptors))
            .collect())
    }

    /// Fills the output buffers with a sentinel (tests: proves every element gets written).
    #[doc(hidden)]
    pub fn poison(&self, ctx: &GpuContext) {
        self.candidates.write(
            ctx,
            &vec![0xdead_beefu32; CANDIDATE_WORDS * self.total_slots],
        );
        self.descriptors.write(
            ctx,
            &vec![0xdead_beefu32; DESCRIPTOR_WORDS * self.total_slots],
        );
    }
}

/// CPU twins' raw slots per level, for comparing with [`GpuFeatures::raw_slots`].
#[doc(hidden)]
pub fn raw_slots_cpu(
    rgba: &[u32],
    width: usize,
    height: usize,
    cfg: &FeatureConfig,
) -> Vec<RawLevelSlots> {
    let first = cfg.first_level_for(width);
    let pyr = pyramid_cpu(rgba, width, height, first + cfg.levels);
    let table = pattern_table();
    pyr.levels
        .iter()
        .enumerate()
        .skip(first)
        .map(|(l, img)| {
            let scores = fast_scores_cpu(img, cfg.threshold);
            let candidates = select_cpu(&scores, img.width, img.height, cfg.cell, MARGIN);
            let smooth = smooth_cpu(img);
            let descriptors = candidates
                .iter()
                .map(|c| describe_cpu(img, &smooth, c, &table))
                .collect();
            (l, candidates, descriptors)
        })
        .collect()
}
