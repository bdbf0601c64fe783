//! Tracking a whole sequence (offline FHE with look-ahead) and the embedding API (`Tracker`,
//! online FHE, one frame in, tracks out).

use std::time::Instant;

use super::config::TrackerConfig;
use super::core::{Track, TrackerCore};
use crate::features::pyramid::pack_rgba;
use crate::fhe::{FheConfig, FheEngine, FheError, Interp, Mode};
use crate::geometry::boxes::project_ltwh;
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuError};
use crate::geometry::BoxLTWH;
use crate::detection::Detection;
use crate::detection::TrackRow;
use crate::io::{FramePrefetcher, Sequence};

/// Everything `homview track` needs to know.
#[derive(Clone, Debug)]
pub struct TrackOptions {
    pub tracker: TrackerConfig,
    pub fhe: FheConfig,
    /// false: the paper's "w/o FHE": frames between key frames take the time-interpolated
    /// key homography, no measurement.
    pub use_fhe: bool,
    /// External embeddings replacing the built-in VCIL descriptor.
    pub embeddings: Option<std::sync::Arc<crate::appearance::embeddings::Embeddings>>,
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self {
            tracker: TrackerConfig::default(),
            fhe: FheConfig::default(),
            use_fhe: true,
            embeddings: None,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct TrackSummary {
    pub frames: usize,
    pub seconds: f64,
    pub fallbacks: usize,
    /// Milliseconds per frame: waiting for decoded frames, homographies (HE + FHE), HMF,
    /// assignment.
    pub ms_decode: f64,
    pub ms_homography: f64,
    pub ms_hmf: f64,
    pub ms_assign: f64,
    /// Appearance descriptors (VCIL).
    pub ms_appearance: f64,
    pub tracks: u32,
}

impl TrackSummary {
    pub fn fps(&self) -> f64 {
        self.frames as f64 / self.seconds.max(1e-9)
    }
}

fn to_row(frame: usize, t: &Track) -> TrackRow {
    TrackRow {
        frame: frame as u32 + 1,
        id: t.id,
        bbox: BoxLTWH::from_ltrb(&t.bbox),
        score: t.score,
        class: t.class,
    }
}

/// Tracks one sequence folder: its `det/det.txt` detections, frames decoded on a prefetch
/// thread, offline FHE, HMF association. Returns MOTChallenge result rows.
pub fn track_sequence(
    compute: &Compute,
    seq: &Sequence,
    opts: &TrackOptions,
    bar: &indicatif::ProgressBar,
) -> Result<(Vec<TrackRow>, TrackSummary), FheError> {
    let start = Instant::now();
    let n = seq.len();
    let det_path = seq.det_path.as_ref().ok_or_else(|| {
        crate::io::IoError::invalid(&seq.dir, "no det/det.txt: HomView tracks given detections")
    })?;
    let mut dets: Vec<Vec<Detection>> = vec![Vec::new(); n];
    for d in crate::io::read_detections(det_path, Some(n as u32))?.rows {
        dets[d.frame as usize - 1].push(d);
    }
    let mut fcfg = opts.fhe.clone();
    if !opts.use_fhe {
        fcfg.interp = Interp::Time;
    }
    fcfg.mode = Mode::Offline;
    let (w, h) = (seq.width as usize, seq.height as usize);
    let mut engine = FheEngine::new(compute, fcfg, w, h);
    let mut core = TrackerCore::new(opts.tracker.clone());
    core.set_frame_size(w, h);
    let mut rows = Vec::new();
    // H(t-1 -> t) of every frame, for the gap interpolation.
    let mut frame_to_prev = vec![Homography::identity(); n];
    let mut summary = TrackSummary {
        frames: n,
        ..Default::default()
    };
    // Without HMF the frames are never looked at: no decoding, no homographies.
    if !opts.tracker.hmf {
        for (t, d) in dets.iter().enumerate() {
            let ta = Instant::now();
            for tr in core.step(compute, t, &Homography::identity(), d)? {
                rows.push(to_row(t, tr));
            }
            summary.ms_hmf += core.times.hmf;
            summary.ms_assign += ta.elapsed().as_secs_f64() * 1e3 - core.times.hmf;
            bar.inc(1);
        }
    } else {
        let mut frames = FramePrefetcher::new(seq.frames.clone(), Some((seq.width, seq.height)), 8);
        let frame_to_prev = &mut frame_to_prev;
        let mut describer = crate::appearance::Describer::new(compute);
        let mut view = (0f32, 0f32);
        let vcil = opts.tracker.vcil;
        let embeddings = opts.embeddings.clone();
        let mut feed = |emitted: Vec<crate::fhe::Emitted>,
                        rows: &mut Vec<TrackRow>,
                        summary: &mut TrackSummary|
         -> Result<(), GpuError> {
            for e in emitted {
                frame_to_prev[e.index] = e.to_prev;
                summary.ms_homography += e.diag.ms;
                if e.diag.source.is_fallback() {
                    summary.fallbacks += 1;
                }
                // The camera's view of this frame, for VCIL's rectification and view slots.
                let (rot, zoom) = crate::appearance::view_change(&e.to_prev, w, h);
                view = (view.0 + rot, view.1 + zoom);
                let tv = Instant::now();
                let app: Option<Vec<Vec<f32>>> = if !vcil {
                    None
                } else if let Some(emb) = &embeddings {
                    let f = e.index as u32 + 1;
                    Some(
                        dets[e.index]
                            .iter()
                            .map(|d| emb.get(f, &d.bbox).map(<[f32]>::to_vec).unwrap_or_default())
                            .collect(),
                    )
                } else {
                    let boxes: Vec<crate::geometry::Ltrb> = dets[e.index].iter().map(|d| d.bbox.to_ltrb()).collect();
                    Some(describer.describe(compute, &e.rgba, w, h, &boxes, view.0)?)
                };
                summary.ms_appearance += tv.elapsed().as_secs_f64() * 1e3;
                let ta = Instant::now();
                for tr in core.step_with_appearance(
                    compute,
                    e.index,
                    &e.to_prev,
                    &dets[e.index],
                    app.as_deref(),
                    view,
                )? {
                    rows.push(to_row(e.index, tr));
                }
                summary.ms_hmf += core.times.hmf;
                summary.ms_assign += ta.elapsed().as_secs_f64() * 1e3 - core.times.hmf;
                bar.inc(1);
            }
            Ok(())
        };
        for i in 0..n {
            let td = Instant::now();
            let frame = frames.next().ok_or_else(|| {
                crate::io::IoError::invalid(&seq.frames[i], "frame decoder stopped")
            })??;
            summary.ms_decode += td.elapsed().as_secs_f64() * 1e3;
            let rgba = pack_rgba(&frame.rgba);
            let boxes = dets[i].iter().map(|d| d.bbox).collect();
            let out = engine.push(i, rgba, boxes)?;
            feed(out, &mut rows, &mut summary)?;
        }
        let out = engine.finish()?;
        feed(out, &mut rows, &mut summary)?;
    }
    summary.seconds = start.elapsed().as_secs_f64();
    let nf = n.max(1) as f64;
    summary.ms_decode /= nf;
    summary.ms_homography /= nf;
    summary.ms_hmf /= nf;
    summary.ms_assign /= nf;
    summary.ms_appearance /= nf;
    summary.tracks = rows.iter().map(|r| r.id).max().unwrap_or(0);
    if opts.tracker.interpolate_gaps > 0 {
        rows = interpolate_gaps(
            rows,
            &frame_to_prev,
            opts.tracker.interpolate_gaps,
            w as f64,
            h as f64,
        );
    }
    rows.sort_by_key(|r| (r.frame, r.id));
    Ok((rows, summary))
}

/// Fills gaps of at most `max_gap` frames inside each track: both ends are projected into the
/// missing frame through the homographies and blended linearly (camera motion removed, so the
/// blend follows the object, not the camera). Boxes whose centre falls outside the frame are not
/// added.
pub fn interpolate_gaps(
    mut rows: Vec<TrackRow>,
    to_prev: &[Homography],
    max_gap: usize,
    width: f64,
    height: f64,
) -> Vec<TrackRow> {
    rows.sort_by_key(|r| (r.id, r.frame));
    let mut out = Vec::with_capacity(rows.len());
    // H(a -> b) for a < b from the per-frame homographies.
    let forward = |a: usize, b: usize| -> Homography {
        let mut h = Homography::identity();
        for k in a + 1..=b {
            h = to_prev[k].after(&h);
        }
        h
    };
    for i in 0..rows.len() {
        out.push(rows[i]);
        if i + 1 == rows.len() || rows[i + 1].id != rows[i].id {
            continue;
        }
        let (a, b) = (rows[i], rows[i + 1]);
        let (fa, fb) = (a.frame as usize - 1, b.frame as usize - 1);
        let gap = fb - fa;
        if gap < 2 || gap > max_gap + 1 {
            continue;
        }
        for u in fa + 1..fb {
            let ha = forward(fa, u);
            let Some(hb) = forward(u, fb).inverse() else {
                continue;
            };
            let (Some(pa), Some(pb)) = (project_ltwh(&ha, &a.bbox), project_ltwh(&hb, &b.bbox)) else {
                continue;
            };
            let s = (u - fa) as f64 / gap as f64;
            let q: Vec<f64> = (0..4).map(|k| pa[k] + (pb[k] - pa[k]) * s).collect();
            let (cx, cy) = (0.5 * (q[0] + q[2]), 0.5 * (q[1] + q[3]));
            if !(cx >= 0.0 && cy >= 0.0 && cx < width && cy < height)
                || q[2] <= q[0]
                || q[3] <= q[1]
            {
                continue;
            }
            out.push(TrackRow {
                frame: u as u32 + 1,
                id: a.id,
                bbox: BoxLTWH {
                    left: q[0],
                    top: q[1],
                    width: q[2] - q[0],
                    height: q[3] - q[1],
                },
                score: a.score.min(b.score),
                class: a.class,
            });
        }
    }
    out
}

/// The tracker for embedding: one frame and its detections in, the frame's tracks out.
/// Camera motion comes from online FHE (no look-ahead), so the answer is immediate.
///
/// ```no_run
/// use homview::gpu::{Backend, Compute};
/// use homview::geometry::BoxLTWH;
/// use homview::Detection;
/// use homview::track::{Tracker, TrackerConfig};
///
/// let compute = Compute::open(Backend::Auto, None).unwrap();
/// let (w, h) = (1280, 720);
/// let mut tracker = Tracker::new(&compute, TrackerConfig::default(), w, h);
/// let frame = vec![0u8; w * h * 4]; // RGBA8, from your camera
/// let dets = vec![Detection {
///     frame: 1,
///     bbox: BoxLTWH { left: 100.0, top: 80.0, width: 40.0, height: 24.0 },
///     score: 0.9,
///     class: 4,
/// }];
/// for track in tracker.step(&frame, &dets).unwrap() {
///     println!("id {} at {:?}", track.id, track.bbox);
/// }
/// ```
pub struct Tracker<'a> {
    compute: &'a Compute,
    engine: FheEngine<'a>,
    core: TrackerCore,
    index: usize,
    describer: crate::appearance::Describer,
    view: (f32, f32),
    size: (usize, usize),
}

impl<'a> Tracker<'a> {
    pub fn new(compute: &'a Compute, config: TrackerConfig, width: usize, height: usize) -> Self {
        let fhe = FheConfig {
            mode: Mode::Online,
            ..FheConfig::default()
        };
        Self {
            compute,
            engine: FheEngine::new(compute, fhe, width, height),
            core: {
                let mut c = TrackerCore::new(config);
                c.set_frame_size(width, height);
                c
            },
            index: 0,
            describer: crate::appearance::Describer::new(compute),
            view: (0.0, 0.0),
            size: (width, height),
        }
    }

    /// Tracks one RGBA8 frame (`width * height * 4` bytes) with its detections.
    pub fn step(&mut self, rgba: &[u8], detections: &[Detection]) -> Result<&[Track], GpuError> {
        let boxes = detections.iter().map(|d| d.bbox).collect();
        let packed = pack_rgba(rgba);
        let emitted = self.engine.push(self.index, packed.clone(), boxes)?;
        let to_prev = emitted
            .last()
            .map(|e| e.to_prev)
            .unwrap_or_else(Homography::identity);
        let t = self.index;
        self.index += 1;
        let (w, h) = self.size;
        let (rot, zoom) = crate::appearance::view_change(&to_prev, w, h);
        self.view = (self.view.0 + rot, self.view.1 + zoom);
        let app = if self.core.cfg.vcil {
            let boxes: Vec<crate::geometry::Ltrb> = detections.iter().map(|d| d.bbox.to_ltrb()).collect();
            Some(
                self.describer
                    .describe(self.compute, &packed, w, h, &boxes, self.view.0)?,
            )
        } else {
            None
        };
        self.core.step_with_appearance(
            self.compute,
            t,
            &to_prev,
            detections,
            app.as_deref(),
            self.view,
        )
    }
}
