//! Association and the track lifecycle: ByteTrack's two stages on HMF, tentative tracks, lost
//! tracks re-identified through H(t, s) for a buffer of frames, a real linear assignment.

use super::config::TrackerConfig;
use crate::assign::linear_sum_assignment;
use crate::fhe::HomographyChain;
use crate::geometry::{project_ltrb, Homography};
use crate::gpu::{Compute, GpuError};
use crate::hmf::{hmf_matrix_cpu, iou, GpuHmf, Ltrb, TrackInput};
use crate::detection::Detection;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrackState {
    /// Started, not yet confirmed by a second match; not reported.
    Tentative,
    /// Matched in the current frame.
    Tracked,
    /// Not matched lately; kept for `lost_buffer` frames.
    Lost,
}

/// A track. Its box lives in the coordinates of the frame where it was last updated.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// 1-based identity (0 while tentative).
    pub id: u32,
    pub class: i32,
    pub bbox: Ltrb,
    /// Frame (0-based) of the last update.
    pub frame: usize,
    pub score: f32,
    pub state: TrackState,
    pub hits: u32,
    /// Frames lost while the projected box was in view.
    pub lost_in_view: u32,
    /// Centre velocity, pixels per frame in the coordinates of `frame`, camera motion removed.
    pub velocity: (f32, f32),
    /// VCIL view slots.
    pub slots: crate::appearance::slots::ViewSlots,
}

impl Track {
    fn centre(b: &Ltrb) -> (f32, f32) {
        (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]))
    }

    /// The track's box in frame `t`'s coordinates... before projection: moved by its velocity
    /// over the gap (in its own frame) and grown with the time lost.
    fn predicted_own(&self, t: usize, cfg: &TrackerConfig) -> Ltrb {
        let gap = (t - self.frame) as f32;
        let mut b = self.bbox;
        if cfg.velocity {
            b[0] += self.velocity.0 * gap;
            b[2] += self.velocity.0 * gap;
            b[1] += self.velocity.1 * gap;
            b[3] += self.velocity.1 * gap;
        }
        if gap > 1.0 && cfg.lost_growth > 0.0 {
            let g = 1.0 + cfg.lost_growth * (gap - 1.0);
            let (cx, cy) = Self::centre(&b);
            let (hw, hh) = (0.5 * (b[2] - b[0]) * g, 0.5 * (b[3] - b[1]) * g);
            b = [cx - hw, cy - hh, cx + hw, cy + hh];
        }
        b
    }
}

/// Assignment with a cost limit (as lapjv's `cost_limit`): a row or column may stay unmatched
/// at half the limit, so no pair above the limit is forced. Returns accepted (row, col) pairs.
fn assign_with_limit(cost: &[f32], rows: usize, cols: usize, limit: f32) -> Vec<(usize, usize)> {
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    let n = rows + cols;
    let big = 1e6f64;
    let mut c = vec![0f64; n * n];
    for r in 0..n {
        for k in 0..n {
            c[r * n + k] = if r < rows && k < cols {
                let v = cost[r * cols + k] as f64;
                if v <= limit as f64 {
                    v
                } else {
                    big
                }
            } else if r < rows {
                if k - cols == r {
                    limit as f64 / 2.0
                } else {
                    big
                }
            } else if k < cols {
                if r - rows == k {
                    limit as f64 / 2.0
                } else {
                    big
                }
            } else {
                0.0
            };
        }
    }
    linear_sum_assignment(&c, n, n)
        .into_iter()
        .filter(|&(r, k)| r < rows && k < cols && cost[r * cols + k] <= limit)
        .collect()
}

/// Timings of one step, milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepTimes {
    pub hmf: f64,
    pub assign: f64,
}

/// The tracking core: feed it each frame's detections with H(t-1 -> t).
pub struct TrackerCore {
    pub cfg: TrackerConfig,
    tracks: Vec<Track>,
    chain: HomographyChain,
    next_id: u32,
    frame: Option<usize>,
    gpu_hmf: Option<GpuHmf>,
    output: Vec<Track>,
    /// Classes of the current frame's detections.
    det_class: Vec<i32>,
    frame_size: Option<(f32, f32)>,
    pub times: StepTimes,
}

impl TrackerCore {
    pub fn new(cfg: TrackerConfig) -> Self {
        let window = cfg.lost_buffer.max(cfg.offscreen_buffer) + 2;
        Self {
            cfg,
            tracks: Vec::new(),
            chain: HomographyChain::new(window),
            next_id: 1,
            frame: None,
            gpu_hmf: None,
            output: Vec::new(),
            det_class: Vec::new(),
            times: StepTimes::default(),
            frame_size: None,
        }
    }

    /// The frame size, so lost tracks out of view do not age (see `offscreen_buffer`).
    pub fn set_frame_size(&mut self, width: usize, height: usize) {
        self.frame_size = Some((width as f32, height as f32));
    }

    /// The HMF (or plain IoU) matrix of `tracks` against `dets` in frame `t`.
    fn similarity(
        &mut self,
        compute: &Compute,
        idx: &[usize],
        dets: &[(usize, Ltrb)],
        t: usize,
    ) -> Result<Vec<f32>, GpuError> {
        let (nt, nd) = (idx.len(), dets.len());
        if nt == 0 || nd == 0 {
            return Ok(Vec::new());
        }
        let boxes: Vec<Ltrb> = dets.iter().map(|d| d.1).collect();
        let mut sim = if self.cfg.hmf {
            let inputs: Vec<TrackInput> = idx
                .iter()
                .map(|&i| {
                    let tr = &self.tracks[i];
                    let h = self
                        .chain
                        .between(tr.frame, t)
                        .unwrap_or_else(Homography::identity);
                    TrackInput::new(tr.predicted_own(t, &self.cfg), &h)
                })
                .collect();
            match compute {
                Compute::Gpu(ctx) => {
                    let g = self.gpu_hmf.get_or_insert_with(|| GpuHmf::new(ctx));
                    g.compute(ctx, &inputs, &boxes)?
                }
                Compute::Cpu => hmf_matrix_cpu(&inputs, &boxes),
            }
        } else {
            let mut m = Vec::with_capacity(nt * nd);
            for &i in idx {
                let p = self.tracks[i].predicted_own(t, &self.cfg);
                for b in &boxes {
                    m.push(iou(&p, b));
                }
            }
            m
        };
        if self.cfg.class_aware {
            for (r, &i) in idx.iter().enumerate() {
                for (c, d) in dets.iter().enumerate() {
                    if self.tracks[i].class != self.det_class[d.0] {
                        sim[r * nd + c] = 0.0;
                    }
                }
            }
        }
        Ok(sim)
    }

    fn update(&mut self, i: usize, det: &Detection, b: Ltrb, t: usize) {
        let cfg = self.cfg.clone();
        let h = self
            .chain
            .between(self.tracks[i].frame, t)
            .unwrap_or_else(Homography::identity);
        let tr = &mut self.tracks[i];
        let gap = (t - tr.frame).max(1) as f32;
        // Where the old box lands in frame t with camera motion only: the rest is object motion.
        if let Some(old) = project_ltrb(&h, &tr.bbox) {
            let (oc, nc) = (Track::centre(&old), Track::centre(&b));
            let v = ((nc.0 - oc.0) / gap, (nc.1 - oc.1) / gap);
            // Carry the old velocity into frame t's coordinates (the homography's local map).
            let c0 = Track::centre(&tr.bbox);
            let moved = h
                .apply((c0.0 + tr.velocity.0) as f64, (c0.1 + tr.velocity.1) as f64)
                .map(|p| (p.0 as f32 - oc.0, p.1 as f32 - oc.1))
                .unwrap_or(tr.velocity);
            let g = if tr.hits <= 1 { 1.0 } else { cfg.velocity_gain };
            tr.velocity = (moved.0 + g * (v.0 - moved.0), moved.1 + g * (v.1 - moved.1));
            if cfg.box_smoothing > 0.0 {
                let s = cfg.box_smoothing;
                let pred = [
                    old[0] + moved.0,
                    old[1] + moved.1,
                    old[2] + moved.0,
                    old[3] + moved.1,
                ];
                let mut nb = b;
                for k in 0..4 {
                    nb[k] = (1.0 - s) * b[k] + s * pred[k];
                }
                tr.bbox = nb;
            } else {
                tr.bbox = b;
            }
        } else {
            tr.bbox = b;
            tr.velocity = (0.0, 0.0);
        }
        tr.frame = t;
        tr.score = det.score;
        tr.hits += 1;
        tr.lost_in_view = 0;
        if tr.state == TrackState::Tentative || tr.id == 0 {
            tr.id = self.next_id;
            self.next_id += 1;
        }
        tr.state = TrackState::Tracked;
    }

    /// Processes frame `t` (0-based, in order) whose camera motion from the previous frame is
    /// `to_prev`. Returns the tracks reported for this frame.
    pub fn step(
        &mut self,
        compute: &Compute,
        t: usize,
        to_prev: &Homography,
        detections: &[Detection],
    ) -> Result<&[Track], GpuError> {
        self.step_with_appearance(compute, t, to_prev, detections, None, (0.0, 0.0))
    }

    /// As [`Self::step`], with one appearance vector per detection (VCIL; an empty vector means
    /// none) and the camera's view of this frame (accumulated rotation, log zoom).
    pub fn step_with_appearance(
        &mut self,
        compute: &Compute,
        t: usize,
        to_prev: &Homography,
        detections: &[Detection],
        appearance: Option<&[Vec<f32>]>,
        view: (f32, f32),
    ) -> Result<&[Track], GpuError> {
        let appearance = if self.cfg.vcil { appearance } else { None };
        let slot_cfg = self.cfg.slot_config();
        self.chain.push(t, to_prev);
        let first = self.frame.is_none();
        self.frame = Some(t);
        let cfg = self.cfg.clone();
        self.det_class = detections.iter().map(|d| d.class).collect();
        let all: Vec<(usize, Ltrb)> = detections
            .iter()
            .enumerate()
            .filter(|(_, d)| {
                d.score >= cfg.low_score
                    && (d.bbox.width * d.bbox.height) as f32 >= cfg.min_box_area
            })
            .map(|(i, d)| (i, d.bbox.to_ltrb()))
            .collect();
        // Positions in `all` of the high- and low-score detections.
        let high_pos: Vec<usize> = (0..all.len())
            .filter(|&k| detections[all[k].0].score >= cfg.high_score)
            .collect();
        let low_pos: Vec<usize> = (0..all.len())
            .filter(|&k| detections[all[k].0].score < cfg.high_score)
            .collect();
        let high: Vec<(usize, Ltrb)> = high_pos.iter().map(|&k| all[k]).collect();
        let low: Vec<(usize, Ltrb)> = low_pos.iter().map(|&k| all[k]).collect();
        let t_hmf = std::time::Instant::now();
        let mut assign_ms = 0.0;
        // One HMF matrix per frame (every track against every detection, one GPU round trip);
        // the stages below read their blocks of it.
        let every: Vec<usize> = (0..self.tracks.len()).collect();
        let full = self.similarity(compute, &every, &all, t)?;
        let na = all.len();
        // VCIL: the first stage adds an appearance bonus where HMF says the boxes are near, or,
        // for a lost track, where the detection lies near its projected centre.
        let fused = match appearance {
            Some(app) => self.fuse_appearance(&full, &all, app, t),
            None => full.clone(),
        };
        let block_of = |m: &Vec<f32>, rows: &[usize], cols: &[usize]| -> Vec<f32> {
            let mut out = Vec::with_capacity(rows.len() * cols.len());
            for &r in rows {
                for &c in cols {
                    out.push(m[r * na + c]);
                }
            }
            out
        };
        let block = |rows: &[usize], cols: &[usize]| block_of(&full, rows, cols);
        let hmf_ms = t_hmf.elapsed().as_secs_f64() * 1e3;

        // Stage 1: high-score detections against tracked and lost tracks.
        let pool: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| self.tracks[i].state != TrackState::Tentative)
            .collect();
        let sim = block_of(&fused, &pool, &high_pos);
        let ta = std::time::Instant::now();
        let cost: Vec<f32> = sim.iter().map(|s| 1.0 - s).collect();
        let m1 = assign_with_limit(&cost, pool.len(), high.len(), 1.0 - cfg.match_high);
        assign_ms += ta.elapsed().as_secs_f64() * 1e3;
        let mut det_used = vec![false; high.len()];
        let mut track_used = vec![false; self.tracks.len()];
        for &(r, c) in &m1 {
            let (i, (di, b)) = (pool[r], high[c]);
            self.update(i, &detections[di], b, t);
            self.observe(i, di, appearance, view, &slot_cfg);
            det_used[c] = true;
            track_used[i] = true;
        }
        // Stage 2: low-score detections against the tracks tracked last frame and still unmatched.
        let rest: Vec<usize> = pool
            .iter()
            .copied()
            .filter(|&i| !track_used[i] && self.tracks[i].state == TrackState::Tracked)
            .collect();
        let sim2 = block(&rest, &low_pos);
        let cost2: Vec<f32> = sim2.iter().map(|s| 1.0 - s).collect();
        for (r, c) in assign_with_limit(&cost2, rest.len(), low.len(), 1.0 - cfg.match_low) {
            let (i, (di, b)) = (rest[r], low[c]);
            self.update(i, &detections[di], b, t);
            self.observe(i, di, appearance, view, &slot_cfg);
            track_used[i] = true;
        }
        for i in 0..self.tracks.len() {
            if !track_used[i] && self.tracks[i].state == TrackState::Tracked {
                self.tracks[i].state = TrackState::Lost;
            }
        }
        // Tentative tracks against the high-score detections left.
        let tentative: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| self.tracks[i].state == TrackState::Tentative)
            .collect();
        let left: Vec<usize> = (0..high.len()).filter(|&c| !det_used[c]).collect();
        let left_dets: Vec<(usize, Ltrb)> = left.iter().map(|&c| high[c]).collect();
        let left_pos: Vec<usize> = left.iter().map(|&c| high_pos[c]).collect();
        let sim3 = block(&tentative, &left_pos);
        let cost3: Vec<f32> = sim3.iter().map(|s| 1.0 - s).collect();
        let mut remove = vec![false; self.tracks.len()];
        let mut tent_used = vec![false; tentative.len()];
        for (r, c) in assign_with_limit(
            &cost3,
            tentative.len(),
            left_dets.len(),
            1.0 - cfg.match_tentative,
        ) {
            let (i, (di, b)) = (tentative[r], left_dets[c]);
            self.update(i, &detections[di], b, t);
            self.observe(i, di, appearance, view, &slot_cfg);
            det_used[left[c]] = true;
            tent_used[r] = true;
        }
        for (r, &i) in tentative.iter().enumerate() {
            if !tent_used[r] {
                remove[i] = true;
            }
        }
        // New tracks from unmatched confident detections.
        for (c, &(di, b)) in high.iter().enumerate() {
            if det_used[c] || detections[di].score < cfg.new_track_score {
                continue;
            }
            let mut tr = Track {
                id: 0,
                class: detections[di].class,
                bbox: b,
                frame: t,
                score: detections[di].score,
                state: TrackState::Tentative,
                hits: 1,
                lost_in_view: 0,
                velocity: (0.0, 0.0),
                slots: Default::default(),
            };
            if let Some(d) = appearance.and_then(|a| a.get(di)).filter(|d| !d.is_empty()) {
                tr.slots.update(d, view, &slot_cfg);
            }
            if first {
                tr.id = self.next_id;
                self.next_id += 1;
                tr.state = TrackState::Tracked;
            }
            self.tracks.push(tr);
            remove.push(false);
        }
        // Lost too long: removed. With `offscreen_buffer`, only frames in which the lost
        // track's box projects into the view count against `lost_buffer`.
        for i in 0..self.tracks.len() {
            if self.tracks[i].state != TrackState::Lost {
                continue;
            }
            let tr = &self.tracks[i];
            let in_view = match (cfg.offscreen_buffer, self.frame_size) {
                (0, _) | (_, None) => true,
                (_, Some((w, h))) => self
                    .chain
                    .between(tr.frame, t)
                    .and_then(|hh| project_ltrb(&hh, &tr.bbox))
                    .is_none_or(|b| b[2] > 0.0 && b[3] > 0.0 && b[0] < w && b[1] < h),
            };
            if in_view {
                self.tracks[i].lost_in_view += 1;
            }
            let tr = &self.tracks[i];
            if tr.lost_in_view as usize > cfg.lost_buffer
                || t - tr.frame > cfg.lost_buffer.max(cfg.offscreen_buffer)
            {
                remove[i] = true;
            }
        }
        let mut k = 0;
        self.tracks.retain(|_| {
            let keep = !remove[k];
            k += 1;
            keep
        });
        self.output = self
            .tracks
            .iter()
            .filter(|tr| tr.state == TrackState::Tracked && tr.frame == t)
            .cloned()
            .collect();
        self.times = StepTimes {
            hmf: hmf_ms,
            assign: assign_ms,
        };
        Ok(&self.output)
    }

    /// Appearance bonus on the HMF matrix (rows: every track; columns: `all`).
    fn fuse_appearance(
        &self,
        full: &[f32],
        all: &[(usize, Ltrb)],
        app: &[Vec<f32>],
        t: usize,
    ) -> Vec<f32> {
        let cfg = &self.cfg;
        let slot_cfg = cfg.slot_config();
        let na = all.len();
        let mut out = full.to_vec();
        for (r, tr) in self.tracks.iter().enumerate() {
            if tr.slots.slots.is_empty() {
                continue;
            }
            let lost = tr.state == TrackState::Lost;
            let gap = (t - tr.frame) as f32;
            // The lost track's centre in frame t, and its gate radius.
            let proj = if lost {
                self.chain
                    .between(tr.frame, t)
                    .and_then(|h| project_ltrb(&h, &tr.bbox))
                    .map(|b| {
                        (
                            Track::centre(&b),
                            ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt(),
                        )
                    })
            } else {
                None
            };
            for (c, &(di, b)) in all.iter().enumerate() {
                let Some(d) = app.get(di).filter(|d| !d.is_empty()) else {
                    continue;
                };
                if cfg.class_aware && tr.class != self.det_class[di] {
                    continue;
                }
                let near = full[r * na + c] >= cfg.appearance_gate
                    || proj.is_some_and(|(pc, diag)| {
                        let dc = Track::centre(&b);
                        let dist = ((dc.0 - pc.0).powi(2) + (dc.1 - pc.1).powi(2)).sqrt();
                        dist <= diag * (cfg.reid_radius + cfg.reid_growth * gap)
                    });
                if !near {
                    continue;
                }
                if let Some(sim) = tr.slots.similarity(d, &slot_cfg) {
                    let bonus = ((sim - cfg.appearance_threshold)
                        / (1.0 - cfg.appearance_threshold))
                        .clamp(0.0, 1.0);
                    out[r * na + c] += cfg.appearance_weight * bonus;
                }
            }
        }
        out
    }

    /// Adds the matched detection's appearance to the track's view slots.
    fn observe(
        &mut self,
        i: usize,
        di: usize,
        appearance: Option<&[Vec<f32>]>,
        view: (f32, f32),
        cfg: &crate::appearance::slots::SlotConfig,
    ) {
        if let Some(d) = appearance.and_then(|a| a.get(di)).filter(|d| !d.is_empty()) {
            self.tracks[i].slots.update(d, view, cfg);
        }
    }

    /// All live tracks (tracked, lost and tentative).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }
}
