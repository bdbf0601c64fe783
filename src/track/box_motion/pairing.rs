//! What the camera motion from the boxes is built of: the detections on a grid (which are near
//! a point), the similarity, the pairing of sources with detections under a motion, and the
//! weighted least-squares fit to the pairs.

use super::BoxPoint;
use crate::geometry::Homography;

/// Sizes of a pair within this ratio of each other (a frame's zoom is small).
const SIZE_RATIO: f64 = 1.5;

/// Whether `s` and `d` may be one object (class, size).
pub(super) fn compatible(s: &BoxPoint, d: &BoxPoint, class_aware: bool) -> bool {
    let r = s.size / d.size;
    (!class_aware || s.class == d.class) && r < SIZE_RATIO && r > 1.0 / SIZE_RATIO
}

/// Detections bucketed on a square grid over their bounds (cells in one array, each cell's
/// points contiguous), for "which detections are near this point".
pub(super) struct Grid {
    cell: f64,
    origin: (f64, f64),
    cells: (usize, usize),
    /// Where each cell's points start in `items` (one more entry than cells).
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    pub(super) fn new(points: &[BoxPoint], cell: f64) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points {
            (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
        }
        if points.is_empty() {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        // A frame's detections span a few thousand pixels at most; the cap keeps a wild box
        // from making the array huge.
        let nx = (((x1 - x0) / cell).floor() as usize + 1).min(4096);
        let ny = (((y1 - y0) / cell).floor() as usize + 1).min(4096);
        let key = |p: &BoxPoint| -> usize {
            let gx = (((p.x - x0) / cell) as usize).min(nx - 1);
            let gy = (((p.y - y0) / cell) as usize).min(ny - 1);
            gy * nx + gx
        };
        let mut start = vec![0u32; nx * ny + 1];
        for p in points {
            start[key(p) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; points.len()];
        for (j, p) in points.iter().enumerate() {
            let k = key(p);
            items[fill[k] as usize] = j as u32;
            fill[k] += 1;
        }
        Self {
            cell,
            origin: (x0, y0),
            cells: (nx, ny),
            start,
            items,
        }
    }

    /// The cells (first, last, inclusive) along one axis that a span [lo, hi] touches, or `None`
    /// outside the grid.
    fn span(&self, lo: f64, hi: f64, origin: f64, n: usize) -> Option<(usize, usize)> {
        let a = (lo - origin) / self.cell;
        let b = (hi - origin) / self.cell;
        if b < 0.0 || a >= n as f64 {
            return None;
        }
        // Truncation is the floor here: both are at least 0 once a is clamped.
        let a = if a < 0.0 { 0 } else { a as usize };
        Some((a, (b as usize).min(n - 1)))
    }

    /// Whether any point within the cells `r` around (x, y) passes `hit`.
    pub(super) fn any_near(
        &self,
        x: f64,
        y: f64,
        r: f64,
        mut hit: impl FnMut(usize) -> bool,
    ) -> bool {
        let (nx, ny) = self.cells;
        let Some((gx0, gx1)) = self.span(x - r, x + r, self.origin.0, nx) else {
            return false;
        };
        let Some((gy0, gy1)) = self.span(y - r, y + r, self.origin.1, ny) else {
            return false;
        };
        (gy0..=gy1).any(|gy| {
            let (a, b) = (self.start[gy * nx + gx0], self.start[gy * nx + gx1 + 1]);
            self.items[a as usize..b as usize]
                .iter()
                .any(|&j| hit(j as usize))
        })
    }

    /// Each point possibly within `r` of (x, y) (a superset: the cells touched) handed to
    /// `visit`, cell row by cell row, without a list in between (the vote's inner loops).
    #[inline]
    pub(super) fn for_near(&self, x: f64, y: f64, r: f64, mut visit: impl FnMut(usize)) {
        let (nx, ny) = self.cells;
        let Some((gx0, gx1)) = self.span(x - r, x + r, self.origin.0, nx) else {
            return;
        };
        let Some((gy0, gy1)) = self.span(y - r, y + r, self.origin.1, ny) else {
            return;
        };
        for gy in gy0..=gy1 {
            let (a, b) = (self.start[gy * nx + gx0], self.start[gy * nx + gx1 + 1]);
            for &j in &self.items[a as usize..b as usize] {
                visit(j as usize);
            }
        }
    }
}

/// A similarity x' = a x - b y + tx, y' = b x + a y + ty.
#[derive(Clone, Copy, Debug)]
pub(super) struct Similarity {
    pub(super) a: f64,
    pub(super) b: f64,
    pub(super) tx: f64,
    pub(super) ty: f64,
}

impl Similarity {
    pub(super) fn translation(tx: f64, ty: f64) -> Self {
        Self {
            a: 1.0,
            b: 0.0,
            tx,
            ty,
        }
    }

    pub(super) fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.a * x - self.b * y + self.tx,
            self.b * x + self.a * y + self.ty,
        )
    }

    pub(super) fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }

    pub(super) fn homography(&self) -> Homography {
        Homography::from_row_major(&[
            self.a, -self.b, self.tx, self.b, self.a, self.ty, 0.0, 0.0, 1.0,
        ])
    }
}

/// A source paired with a detection: (source, detection, distance in pixels).
pub(super) type Pair = (usize, usize, f64);

/// Each source paired with at most one detection under `m` (within `tol` of its size, nearest
/// first, each detection used once): (source, detection, distance).
pub(super) fn pair_under(
    m: &Similarity,
    src: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    tol: f64,
    class_aware: bool,
) -> Vec<Pair> {
    let map = |x: f64, y: f64| Some(m.apply(x, y));
    pair_mapped(&map, m.scale(), src, dst, grid, tol, class_aware)
}

/// As [`pair_under`] for any map of points (`None`: the point does not map) whose local scale
/// is about `scale`.
pub(super) fn pair_mapped(
    map: &dyn Fn(f64, f64) -> Option<(f64, f64)>,
    scale: f64,
    src: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    tol: f64,
    class_aware: bool,
) -> Vec<Pair> {
    let mut cand = Vec::new();
    for (i, s) in src.iter().enumerate() {
        let Some((x, y)) = map(s.x, s.y) else {
            continue;
        };
        let r = tol * s.size * scale;
        grid.for_near(x, y, r, |j| {
            let d = &dst[j];
            // Squared distances: `hypot` is slow, and this runs for every candidate.
            let d2 = (d.x - x).powi(2) + (d.y - y).powi(2);
            if d2 <= r * r && compatible(s, d, class_aware) {
                cand.push((i, j, d2.sqrt() / s.size));
            }
        });
    }
    // (source, detection) is unique: an unstable sort gives the same order.
    cand.sort_unstable_by(|p, q| p.2.total_cmp(&q.2).then(p.0.cmp(&q.0)).then(p.1.cmp(&q.1)));
    let (mut used_s, mut used_d) = (vec![false; src.len()], vec![false; dst.len()]);
    let mut pairs = Vec::new();
    for (i, j, rel) in cand {
        if !used_s[i] && !used_d[j] {
            used_s[i] = true;
            used_d[j] = true;
            pairs.push((i, j, rel * src[i].size));
        }
    }
    pairs
}

/// Weighted least-squares similarity over `pairs`; a translation only where the sources are
/// too close together to say anything of rotation and scale.
pub(super) fn fit(src: &[BoxPoint], dst: &[BoxPoint], pairs: &[Pair]) -> Option<Similarity> {
    let wsum: f64 = pairs.iter().map(|p| src[p.0].weight).sum();
    if wsum <= 0.0 {
        return None;
    }
    let (mut sx, mut sy, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
    for &(i, j, _) in pairs {
        let w = src[i].weight / wsum;
        sx += w * src[i].x;
        sy += w * src[i].y;
        dx += w * dst[j].x;
        dy += w * dst[j].y;
    }
    let (mut a, mut b, mut den) = (0.0, 0.0, 0.0);
    for &(i, j, _) in pairs {
        let w = src[i].weight / wsum;
        let (px, py) = (src[i].x - sx, src[i].y - sy);
        let (qx, qy) = (dst[j].x - dx, dst[j].y - dy);
        a += w * (px * qx + py * qy);
        b += w * (px * qy - py * qx);
        den += w * (px * px + py * py);
    }
    // Spread below a few box sizes: rotation and scale are noise; keep the translation.
    let size = pairs.iter().map(|p| src[p.0].size).sum::<f64>() / pairs.len() as f64;
    let (a, b) = if den.sqrt() < 3.0 * size {
        (1.0, 0.0)
    } else {
        (a / den, b / den)
    };
    let m = Similarity {
        a,
        b,
        tx: dx - a * sx + b * sy,
        ty: dy - b * sx - a * sy,
    };
    [m.a, m.b, m.tx, m.ty]
        .iter()
        .all(|v| v.is_finite())
        .then_some(m)
}
