//! Key-frame homography estimation (HE): features on the GPU (or the CPU twins), Hamming 2-NN
//! matching on the GPU, ratio test and mutual check, masking of detection boxes, RANSAC and the
//! validity gates on the host. A failed estimate carries its reason and is never `ok`.

use crate::features::brief::Descriptor;
use crate::features::extractor::{
    extract_cpu_on_pyramid, extract_cpu_with_pyramid, FeatureConfig, Features, GpuFeatures,
};
use crate::features::matcher::{filter_matches, match_cpu, GpuMatcher};
use crate::features::pyramid::Pyramid;
use crate::geometry::dlt::Point;
use crate::geometry::ransac::{ransac, RansacConfig};
use crate::geometry::similarity::fit_similarity;
use crate::geometry::validity::{Gates, Rejection};
use crate::geometry::BoxLTWH;
use crate::geometry::Homography;
use crate::gpu::{Compute, GpuContext, GpuError};

/// Settings of key-frame homography estimation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeConfig {
    /// Corners and descriptors (the `[features]` table of the settings file).
    #[serde(skip)]
    pub features: FeatureConfig,
    /// Lowe's ratio: best distance must be below `ratio` times the second best.
    pub ratio: f32,
    /// Largest Hamming distance of an accepted match (of 256 bits).
    pub max_distance: u32,
    /// RANSAC inlier threshold at 1280x720, scaled with the image diagonal.
    pub threshold_px_720p: f64,
    /// Detection boxes are dilated by this fraction before masking keypoints.
    pub box_dilation: f64,
    /// When an estimate is rejected (the `[gates]` table of the settings file).
    #[serde(skip)]
    pub gates: Gates,
}

impl Default for HeConfig {
    fn default() -> Self {
        Self {
            features: FeatureConfig::default(),
            ratio: 0.85,
            max_distance: 80,
            threshold_px_720p: 2.5,
            box_dilation: 0.1,
            gates: Gates::default(),
        }
    }
}

/// The result of one estimate. `h` is the identity when `ok` is false.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The homography from frame a to frame b (the identity when rejected).
    pub h: Homography,
    /// RANSAC inliers.
    pub inliers: usize,
    /// Matches after the ratio test and the mutual check.
    pub matches: usize,
    /// Why the estimate was rejected, if it was.
    pub rejection: Option<Rejection>,
    /// The matched points (pixels of a, pixels of b) and which of them are RANSAC inliers.
    pub correspondences: Vec<((f64, f64), (f64, f64))>,
    /// Which correspondences are RANSAC inliers.
    pub inlier_mask: Vec<bool>,
}

impl Estimate {
    /// True when the estimate passed every gate.
    pub fn ok(&self) -> bool {
        self.rejection.is_none()
    }

    /// The RANSAC inliers' positions in frame a (`in_b` false) or frame b (`in_b` true).
    pub fn inlier_points(&self, in_b: bool) -> Vec<Point> {
        self.correspondences
            .iter()
            .zip(&self.inlier_mask)
            .filter(|(_, &m)| m)
            .map(|(c, _)| if in_b { c.1 } else { c.0 })
            .collect()
    }

    /// A similarity fitted to all the matches, the stand-in for a failed estimate — but only
    /// when the evidence is trustworthy: gated like a real estimate (enough matches within
    /// `threshold` px, a large enough share of them, and the geometric gates for a
    /// `width` x `height` frame). Matches on noise fit some similarity; they do not pass.
    pub fn similarity(
        &self,
        gates: &Gates,
        threshold: f64,
        width: usize,
        height: usize,
    ) -> Option<Homography> {
        let src: Vec<Point> = self.correspondences.iter().map(|c| c.0).collect();
        let dst: Vec<Point> = self.correspondences.iter().map(|c| c.1).collect();
        let h = fit_similarity(&src, &dst).filter(Homography::is_finite)?;
        let support = src
            .iter()
            .zip(&dst)
            .filter(|(a, b)| {
                h.apply(a.0, a.1).is_some_and(|p| {
                    ((p.0 - b.0).powi(2) + (p.1 - b.1).powi(2)).sqrt() <= threshold
                })
            })
            .count();
        gates
            .check(&h, width as f64, height as f64, support, src.len())
            .is_ok()
            .then_some(h)
    }

    fn failed(matches: usize, inliers: usize, why: Rejection) -> Self {
        Self {
            h: Homography::identity(),
            inliers,
            matches,
            rejection: Some(why),
            correspondences: Vec::new(),
            inlier_mask: Vec::new(),
        }
    }
}

/// The feature pipeline and matcher for one frame size on the GPU.
struct GpuBuilt {
    features: GpuFeatures,
    matcher: GpuMatcher,
    size: (usize, usize),
}

/// Where HE's kernels run, chosen once: the GPU (buffers built for the first frame size, again
/// when it changes) or the CPU twins.
enum Backend {
    Gpu {
        ctx: GpuContext,
        built: Option<Box<GpuBuilt>>,
    },
    Cpu,
}

/// Estimates homographies between frames of one size, reusing its GPU buffers.
pub struct KeyframeEstimator<'a> {
    backend: Backend,
    /// The settings in use.
    pub cfg: HeConfig,
    _compute: std::marker::PhantomData<&'a Compute>,
}

/// Keeps the features outside every box (dilated) — unless that would leave fewer than a
/// quarter of them: then the detections are most of the scene (a parking lot, a crowd seen from
/// above), mostly static, and RANSAC is left to reject the ones that move.
pub fn mask_boxes(f: &Features, boxes: &[BoxLTWH], dilation: f64) -> Features {
    if boxes.is_empty() {
        return f.clone();
    }
    let dilated: Vec<[f64; 4]> = boxes
        .iter()
        .map(|b| {
            let (dx, dy) = (b.width * dilation / 2.0, b.height * dilation / 2.0);
            [b.left - dx, b.top - dy, b.right() + dx, b.bottom() + dy]
        })
        .collect();
    let grid = BoxGrid::new(&dilated);
    let mut out = Features::default();
    for (k, d) in f.keypoints.iter().zip(&f.descriptors) {
        if !grid.covers(&dilated, k.x as f64, k.y as f64) {
            out.keypoints.push(*k);
            out.descriptors.push(*d);
        }
    }
    if out.keypoints.len() * 4 < f.keypoints.len() {
        return f.clone();
    }
    out
}

/// Boxes bucketed by 64-pixel cells, so a point is tested only against the boxes that reach
/// its cell (a crowd has thousands); boxes spanning many cells are tested for every point.
/// The same answer as testing every box.
struct BoxGrid {
    cells: std::collections::HashMap<(i64, i64), Vec<u32>>,
    wide: Vec<u32>,
}

impl BoxGrid {
    const CELL: f64 = 64.0;

    fn new(boxes: &[[f64; 4]]) -> Self {
        let mut g = BoxGrid {
            cells: Default::default(),
            wide: Vec::new(),
        };
        let cell = |v: f64| (v / Self::CELL).floor() as i64;
        for (i, b) in boxes.iter().enumerate() {
            let (x0, x1, y0, y1) = (cell(b[0]), cell(b[2]), cell(b[1]), cell(b[3]));
            let fits = b.iter().all(|v| v.is_finite() && v.abs() < 1e9);
            if !fits || (x1 - x0 + 1) * (y1 - y0 + 1) > 64 {
                g.wide.push(i as u32);
                continue;
            }
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    g.cells.entry((cx, cy)).or_default().push(i as u32);
                }
            }
        }
        g
    }

    /// Whether a box contains (x, y) (edges included).
    fn covers(&self, boxes: &[[f64; 4]], x: f64, y: f64) -> bool {
        let inside = |&i: &u32| {
            let b = &boxes[i as usize];
            x >= b[0] && x <= b[2] && y >= b[1] && y <= b[3]
        };
        let key = (
            (x / Self::CELL).floor() as i64,
            (y / Self::CELL).floor() as i64,
        );
        self.wide.iter().any(inside) || self.cells.get(&key).is_some_and(|l| l.iter().any(inside))
    }
}

impl<'a> KeyframeEstimator<'a> {
    /// An estimator on `compute`; GPU buffers are built on the first frame.
    pub fn new(compute: &'a Compute, cfg: HeConfig) -> Self {
        let backend = match compute.gpu() {
            Some(ctx) => Backend::Gpu {
                ctx: ctx.clone(),
                built: None,
            },
            None => Backend::Cpu,
        };
        Self {
            backend,
            cfg,
            _compute: std::marker::PhantomData,
        }
    }

    /// Features of one frame (packed RGBA, `width * height` pixels).
    pub fn features(
        &mut self,
        rgba: &[u32],
        width: usize,
        height: usize,
    ) -> Result<Features, GpuError> {
        Ok(self.features_with_pyramid(rgba, width, height, 0)?.0)
    }

    /// [`Self::features`], and on the CPU twins the pyramid they were found on, with at least
    /// `pyramid_levels` levels (on the GPU the pyramid stays in its buffer: `None`).
    pub fn features_with_pyramid(
        &mut self,
        rgba: &[u32],
        width: usize,
        height: usize,
        pyramid_levels: usize,
    ) -> Result<(Features, Option<Pyramid>), GpuError> {
        match &mut self.backend {
            // Frames beyond what this GPU can bind go through the CPU twins (same results).
            Backend::Gpu { ctx, built } if ctx.fits(width * height * 4) => {
                if built.as_ref().is_none_or(|b| b.size != (width, height)) {
                    *built = Some(Box::new(GpuBuilt {
                        features: GpuFeatures::new(ctx, width, height, &self.cfg.features),
                        matcher: GpuMatcher::new(ctx, self.cfg.features.max_features),
                        size: (width, height),
                    }));
                }
                match built {
                    Some(b) => Ok((b.features.extract_faint_aware(ctx, rgba)?, None)),
                    None => Err(GpuError::Internal("HE features not built")),
                }
            }
            _ => {
                let cfg = &self.cfg.features;
                let (f, p) = extract_cpu_with_pyramid(rgba, width, height, cfg, pyramid_levels);
                // Too few features: the frame's corners are faint (see `faint_threshold`).
                let f = match cfg.faint(f.keypoints.len(), rgba, width, height) {
                    Some(faint) => extract_cpu_on_pyramid(&p, &faint),
                    None => f,
                };
                Ok((f, Some(p)))
            }
        }
    }

    /// The GPU feature pipeline of the current frame size, once `features` has run on the GPU.
    pub fn gpu_features(&self) -> Option<&GpuFeatures> {
        match &self.backend {
            Backend::Gpu { built: Some(b), .. } => Some(&b.features),
            _ => None,
        }
    }

    fn nearest(
        &mut self,
        q: &[Descriptor],
        t: &[Descriptor],
    ) -> Result<Vec<crate::features::matcher::Nearest>, GpuError> {
        match &self.backend {
            Backend::Gpu {
                ctx,
                built: Some(b),
            } if q.len() <= b.matcher.capacity && t.len() <= b.matcher.capacity => {
                b.matcher.run(ctx, q, t)
            }
            _ => Ok(match_cpu(q, t)),
        }
    }

    /// Homography mapping pixels of frame `a` (`width` x `height`) to frame `b`, leaving out
    /// keypoints inside the given detection boxes.
    pub fn estimate(
        &mut self,
        a: &Features,
        b: &Features,
        boxes_a: &[BoxLTWH],
        boxes_b: &[BoxLTWH],
        width: usize,
        height: usize,
    ) -> Result<Estimate, GpuError> {
        let a = mask_boxes(a, boxes_a, self.cfg.box_dilation);
        let b = mask_boxes(b, boxes_b, self.cfg.box_dilation);
        let fwd = self.nearest(&a.descriptors, &b.descriptors)?;
        let pairs = filter_matches(
            &fwd,
            &a.descriptors,
            &b.descriptors,
            self.cfg.ratio,
            self.cfg.max_distance,
        );
        let src: Vec<(f64, f64)> = pairs
            .iter()
            .map(|&(i, _)| (a.keypoints[i].x as f64, a.keypoints[i].y as f64))
            .collect();
        let dst: Vec<(f64, f64)> = pairs
            .iter()
            .map(|&(_, j)| (b.keypoints[j].x as f64, b.keypoints[j].y as f64))
            .collect();
        let gates = &self.cfg.gates;
        if pairs.len() < gates.min_matches.max(4) {
            return Ok(Estimate::failed(
                pairs.len(),
                0,
                Rejection::TooFewMatches {
                    matches: pairs.len(),
                    needed: gates.min_matches.max(4),
                },
            ));
        }
        let rc = RansacConfig::for_size(width, height, self.cfg.threshold_px_720p);
        let Some(r) = ransac(&src, &dst, &rc) else {
            return Ok(Estimate::failed(
                pairs.len(),
                0,
                Rejection::TooFewInliers {
                    inliers: 0,
                    needed: gates.min_inliers,
                },
            ));
        };
        let correspondences: Vec<_> = src.into_iter().zip(dst).collect();
        match gates.check(&r.h, width as f64, height as f64, r.count, pairs.len()) {
            Ok(()) => Ok(Estimate {
                h: r.h,
                inliers: r.count,
                matches: pairs.len(),
                rejection: None,
                correspondences,
                inlier_mask: r.inliers,
            }),
            Err(why) => {
                let mut e = Estimate::failed(pairs.len(), r.count, why);
                e.correspondences = correspondences;
                e.inlier_mask = r.inliers;
                Ok(e)
            }
        }
    }
}
