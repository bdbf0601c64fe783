//! HMF, the homographic matching filter (`shaders/hmf.wgsl`): the pairwise matrix of
//! (IoU(H(s->t) B_track, B_det) + IoU(H(t->s) B_det, B_track)) / 2 for tracks last seen in frame s
//! and detections of frame t, with exact quadrilateral-box IoU. The CPU twin uses f32 in the same
//! order of operations as the kernel; the GPU wrappers are in `gpu.rs`, [`Hmf`] picks one.

mod gpu;

use crate::geometry::Homography;
use crate::gpu::{Batch, GpuError, Pending};

pub use crate::geometry::Ltrb;
pub use gpu::{finish, GpuHmf, GpuHmfPairs, TILE};

/// One track's input: its box in its own frame and the homographies to and from the current.
/// Also the kernel's per-track record (`TrackRecord` in `shaders/hmf.wgsl`, checked field by
/// field through naga), uploaded as it is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TrackInput {
    /// The track's box in its own frame s.
    pub bbox: Ltrb,
    /// H(s -> t), row-major.
    pub fwd: [f32; 9],
    /// H(t -> s), row-major.
    pub bwd: [f32; 9],
}

impl TrackInput {
    /// A track with box `bbox` in frame s and `fwd` = H(s -> t) (its inverse is computed here).
    pub fn new(bbox: Ltrb, fwd: &Homography) -> Self {
        let inv = fwd.inverse().unwrap_or_else(Homography::identity);
        let f = fwd.normalized().to_row_major().map(|v| v as f32);
        let b = inv.to_row_major().map(|v| v as f32);
        Self {
            bbox,
            fwd: f,
            bwd: b,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Quad {
    p: [(f32, f32); 4],
    ok: bool,
}

fn cross2(o: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

fn finite(v: (f32, f32)) -> bool {
    v.0.abs() < 1e30 && v.1.abs() < 1e30
}

/// Projects a box's corners (l,t), (r,t), (r,b), (l,b). Not `ok` when a corner is at or behind
/// the horizon, non-finite, or the quad is not convex with the box's orientation.
fn project_box(h: &[f32; 9], b: &Ltrb) -> Quad {
    let corners = [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])];
    let mut q = Quad {
        p: [(0.0, 0.0); 4],
        ok: true,
    };
    let mut ws = [0f32; 4];
    let mut uv = [(0f32, 0f32); 4];
    for (k, (x, y)) in corners.iter().enumerate() {
        let u = h[0] * x + h[1] * y + h[2];
        let v = h[3] * x + h[4] * y + h[5];
        let w = h[6] * x + h[7] * y + h[8];
        ws[k] = w;
        uv[k] = (u, v);
    }
    if !ws.iter().all(|&w| w > 1e-6) {
        q.ok = false;
        return q;
    }
    for k in 0..4 {
        q.p[k] = (uv[k].0 / ws[k], uv[k].1 / ws[k]);
    }
    q.ok = q.p.iter().all(|&v| finite(v))
        && cross2(q.p[0], q.p[1], q.p[2]) > 0.0
        && cross2(q.p[1], q.p[2], q.p[3]) > 0.0
        && cross2(q.p[2], q.p[3], q.p[0]) > 0.0
        && cross2(q.p[3], q.p[0], q.p[1]) > 0.0;
    q
}

fn shoelace4(q: &Quad) -> f32 {
    let p = &q.p;
    0.5 * ((p[0].0 * p[1].1 - p[1].0 * p[0].1)
        + (p[1].0 * p[2].1 - p[2].0 * p[1].1)
        + (p[2].0 * p[3].1 - p[3].0 * p[2].1)
        + (p[3].0 * p[0].1 - p[0].0 * p[3].1))
}

fn inside(v: (f32, f32), k: usize, b: &Ltrb) -> f32 {
    match k {
        0 => v.0 - b[0],
        1 => b[2] - v.0,
        2 => v.1 - b[1],
        _ => b[3] - v.1,
    }
}

fn clipped_area(q: &Quad, b: &Ltrb) -> f32 {
    // Sutherland-Hodgman against the box's four sides, at most 8 vertices kept (as the kernel),
    // in fixed arrays: no allocation per pair.
    let mut poly = [(0f32, 0f32); 8];
    poly[..4].copy_from_slice(&q.p);
    let mut n = 4;
    for k in 0..4 {
        let mut next = [(0f32, 0f32); 8];
        let mut m = 0;
        for i in 0..n {
            let a = poly[i];
            let c = poly[(i + 1) % n];
            let da = inside(a, k, b);
            let dc = inside(c, k, b);
            if da >= 0.0 && m < 8 {
                next[m] = a;
                m += 1;
            }
            if (da >= 0.0) != (dc >= 0.0) && m < 8 {
                let s = da / (da - dc);
                next[m] = (a.0 + (c.0 - a.0) * s, a.1 + (c.1 - a.1) * s);
                m += 1;
            }
        }
        poly = next;
        n = m;
        if n < 3 {
            return 0.0;
        }
    }
    let mut area = 0.0f32;
    for i in 0..n {
        let (a, c) = (poly[i], poly[(i + 1) % n]);
        area += a.0 * c.1 - c.0 * a.1;
    }
    (0.5 * area).max(0.0)
}

/// A projected quad with its bounding box, so a pair whose boxes cannot overlap costs two
/// comparisons.
#[derive(Clone, Copy, Debug)]
struct Bounded {
    q: Quad,
    lo: (f32, f32),
    hi: (f32, f32),
}

impl Bounded {
    fn new(q: Quad) -> Self {
        let lo = q.p.iter().fold((f32::INFINITY, f32::INFINITY), |a, p| {
            (a.0.min(p.0), a.1.min(p.1))
        });
        let hi =
            q.p.iter()
                .fold((f32::NEG_INFINITY, f32::NEG_INFINITY), |a, p| {
                    (a.0.max(p.0), a.1.max(p.1))
                });
        Self { q, lo, hi }
    }
}

/// Exact IoU of a projected quad with an axis-aligned box (0 for a degenerate projection).
fn quad_iou(q: &Quad, b: &Ltrb) -> f32 {
    bounded_iou(&Bounded::new(*q), b)
}

/// [`quad_iou`] with the quad's bounding box known.
fn bounded_iou(bq: &Bounded, b: &Ltrb) -> f32 {
    let q = &bq.q;
    if !q.ok {
        return 0.0;
    }
    // Most pairs are far apart: no overlap of the bounding boxes, no clipping needed.
    let (lo, hi) = (bq.lo, bq.hi);
    if hi.0 <= b[0] || hi.1 <= b[1] || lo.0 >= b[2] || lo.1 >= b[3] {
        return 0.0;
    }
    // Areas relative to the box's top-left corner, as the kernel (shaders/hmf.wgsl says why).
    let (ox, oy) = (b[0], b[1]);
    let rel = Quad {
        p: q.p.map(|(x, y)| (x - ox, y - oy)),
        ok: true,
    };
    let size = (b[2] - ox, b[3] - oy);
    let inter = clipped_area(&rel, &[0.0, 0.0, size.0, size.1]);
    let uni = shoelace4(&rel) + size.0 * size.1 - inter;
    if !(uni > 0.0) {
        return 0.0;
    }
    (inter / uni).clamp(0.0, 1.0)
}

/// HMF of one pair.
pub fn hmf_pair(t: &TrackInput, d: &Ltrb) -> f32 {
    let fwd = project_box(&t.fwd, &t.bbox);
    let bwd = project_box(&t.bwd, d);
    0.5 * (quad_iou(&fwd, d) + quad_iou(&bwd, &t.bbox))
}

/// CPU twin of `hmf.wgsl`: tracks x detections, row-major.
pub fn hmf_matrix_cpu(tracks: &[TrackInput], dets: &[Ltrb]) -> Vec<f32> {
    let mut out = Vec::with_capacity(tracks.len() * dets.len());
    for t in tracks {
        for d in dets {
            out.push(hmf_pair(t, d));
        }
    }
    out
}

/// CPU twin of `hmf.wgsl`'s `pairs_main`: HMF of each (track, detection) pair, bit for bit
/// [`hmf_pair`]'s values. Each track's forward quad is projected once, not once per pair.
pub fn hmf_pairs_cpu(tracks: &[TrackInput], dets: &[Ltrb], pairs: &[(u32, u32)]) -> Vec<f32> {
    use rayon::prelude::*;
    // Only the tracks that have a pair (a lost one far from every detection has none).
    let mut used = vec![false; tracks.len()];
    for &(i, _) in pairs {
        used[i as usize] = true;
    }
    let fwd: Vec<Option<Bounded>> = tracks
        .par_iter()
        .zip(used)
        .with_min_len(256)
        .map(|(t, u)| u.then(|| Bounded::new(project_box(&t.fwd, &t.bbox))))
        .collect();
    // Most tracks were last seen in the same frame (the one before), so they share H(t -> s):
    // each detection's backward quad under that homography is projected once, not once per
    // pair (the same function of the same numbers, so the same bits).
    let shared = most_common_bwd(tracks, pairs);
    let mut wanted = vec![false; dets.len()];
    if let Some(h) = &shared {
        for &(i, j) in pairs {
            if same_bits(&tracks[i as usize].bwd, h) {
                wanted[j as usize] = true;
            }
        }
    }
    let bwd_shared: Vec<Option<Bounded>> = dets
        .par_iter()
        .zip(wanted)
        .with_min_len(256)
        .map(|(d, w)| w.then(|| Bounded::new(project_box(shared.as_ref().unwrap_or(&[0.0; 9]), d))))
        .collect();
    // Pairs are independent: data-parallel, the same values as one at a time.
    pairs
        .par_iter()
        .with_min_len(1024)
        .map(|&(i, j)| {
            let (t, d) = (&tracks[i as usize], &dets[j as usize]);
            let f = fwd[i as usize].as_ref().map_or(0.0, |f| bounded_iou(f, d));
            let b = match (&bwd_shared[j as usize], shared.as_ref()) {
                (Some(b), Some(h)) if same_bits(&t.bwd, h) => bounded_iou(b, &t.bbox),
                _ => bounded_iou(&Bounded::new(project_box(&t.bwd, d)), &t.bbox),
            };
            0.5 * (f + b)
        })
        .collect()
}

/// Whether two homographies are the same bits (-0 and 0 apart, NaN equal to itself).
fn same_bits(a: &[f32; 9], b: &[f32; 9]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The backward homography (H(t -> s)) most of the pairs' tracks have, bit for bit: theirs
/// is the frame before's when the tracker runs frame by frame. `None` without pairs.
fn most_common_bwd(tracks: &[TrackInput], pairs: &[(u32, u32)]) -> Option<[f32; 9]> {
    let mut counts: Vec<([f32; 9], usize)> = Vec::new();
    for &(i, _) in pairs.iter().step_by(pairs.len() / 64 + 1) {
        let h = tracks[i as usize].bwd;
        match counts.iter_mut().find(|c| same_bits(&c.0, &h)) {
            Some(c) => c.1 += 1,
            None => counts.push((h, 1)),
        }
    }
    counts.into_iter().max_by_key(|c| c.1).map(|c| c.0)
}

/// Plain IoU of two axis-aligned boxes (the `--no-hmf` ablation).
pub fn iou(a: &Ltrb, b: &Ltrb) -> f32 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if uni > 0.0 {
        inter / uni
    } else {
        0.0
    }
}

/// HMF on the backend chosen once: the GPU kernels (the dense matrix and the candidate pairs,
/// each built on first use) or the CPU twins. Stage code records into a [`Batch`] and reads
/// with [`finish`] after it ran, on either backend.
pub enum Hmf {
    /// The WGSL kernels.
    Gpu {
        /// The matrix kernel's wrapper.
        dense: Option<Box<GpuHmf>>,
        /// The pairs kernel's wrapper.
        pairs: Option<Box<GpuHmfPairs>>,
    },
    /// The CPU twins.
    Cpu,
}

impl Hmf {
    /// HMF on `compute`.
    pub fn new(compute: &crate::gpu::Compute) -> Self {
        match compute.gpu() {
            Some(_) => Hmf::Gpu {
                dense: None,
                pairs: None,
            },
            None => Hmf::Cpu,
        }
    }

    /// The tracks x detections matrix, row-major.
    pub fn matrix(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        match (self, batch.gpu().cloned()) {
            (Hmf::Gpu { dense, .. }, Some(ctx)) => dense
                .get_or_insert_with(|| Box::new(GpuHmf::new(&ctx)))
                .encode(batch, tracks, dets),
            _ => Ok(Pending::Ready(hmf_matrix_cpu(tracks, dets))),
        }
    }

    /// The HMF of each (track, detection) pair, in order.
    pub fn pairs(
        &mut self,
        batch: &mut Batch,
        tracks: &[TrackInput],
        dets: &[Ltrb],
        pairs: &[(u32, u32)],
    ) -> Result<Pending<Vec<f32>>, GpuError> {
        match (self, batch.gpu().cloned()) {
            (Hmf::Gpu { pairs: p, .. }, Some(ctx)) => p
                .get_or_insert_with(|| Box::new(GpuHmfPairs::new(&ctx)))
                .encode(batch, tracks, dets, pairs),
            _ => Ok(Pending::Ready(hmf_pairs_cpu(tracks, dets, pairs))),
        }
    }
}
