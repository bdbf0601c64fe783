//! Camera motion from the boxes themselves, for frames whose pixels say nothing (open water,
//! snow, night, a blank frame) or that have no pixels at all (detections re-tracked from a log).
//! When the camera pans every box moves together: between consecutive frames, a similarity
//! (scale, rotation, translation) fitted to where the tracks are predicted to be (their own
//! velocity applied, in the previous frame's coordinates) and the detections they land on.
//!
//! Robust in two steps: translations voted by candidate pairs (every source against the
//! detections near it), the best one taken as a start; then a few rounds of re-pairing
//! (nearest detection to each moved source, each detection used once) and a weighted
//! least-squares similarity. Each source is weighted by how much its prediction is to be
//! believed: its matches (a velocity from one match is none) and how static it is (a parked car
//! carries the camera's motion and nothing else; a moving one its own too, and it may turn).

use super::lifecycle::{centre, Track, TrackState};
use crate::geometry::{Homography, Ltrb};

/// One box as the fit sees it: its centre, its size and how much it counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxPoint {
    /// Centre, pixels.
    pub x: f64,
    /// Centre, pixels.
    pub y: f64,
    /// The box's size: the square root of its area, pixels.
    pub size: f64,
    /// Class (sources and detections pair only within a class when the tracker is class-aware).
    pub class: i32,
    /// Weight in the vote and the fit (sources); detections count 1.
    pub weight: f64,
}

impl BoxPoint {
    /// The centre and size of `b` with weight 1.
    pub fn of(b: &Ltrb, class: i32) -> Self {
        let (x, y) = centre(b);
        let area = ((b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0)) as f64;
        Self {
            x: x as f64,
            y: y as f64,
            size: area.sqrt().max(1.0),
            class,
            weight: 1.0,
        }
    }
}

/// The camera motion the boxes gave for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxMotion {
    /// H(t-1 -> t), a similarity.
    pub to_prev: Homography,
    /// Sources paired with a detection under it.
    pub inliers: usize,
    /// Sources that took part.
    pub sources: usize,
    /// Root mean square distance of the paired centres under it, pixels.
    pub rms_px: f64,
    /// Its parameters: 4 (a similarity) or 8 (a homography, from [`HOMOGRAPHY_PAIRS`] pairs).
    pub params: usize,
    /// Sources paired with a detection under the image's homography, when one was given to
    /// compare (the same pairing rule): where the image's motion explains far fewer boxes than
    /// this one, the image is wrong (water moving under the camera, features only on objects).
    pub image_support: Option<usize>,
    /// Root mean square distance of the centres under the image's homography over the pairs
    /// this motion made, pixels (with `image`): the fit minimises it over them, so an image
    /// motion that is right comes close to [`Self::rms_px`] and a wrong one does not.
    pub image_rms_px: Option<f64>,
}

/// Fewest pairs that make an estimate: fewer and one object's own motion could pass for the
/// camera's.
pub const MIN_INLIERS: usize = 4;
/// From this many pairs on, a homography is fitted to them (else a similarity).
pub const HOMOGRAPHY_PAIRS: usize = 40;
/// At most this many sources vote (the most believed ones): a crowd of thousands says no more
/// about the camera than a few hundred of its members.
pub const MAX_SOURCES: usize = 400;
/// The most believed sources that propose translations (each its nearest candidates) ...
const PROPOSERS: usize = 40;
/// ... candidate detections per proposer ...
const CANDIDATES: usize = 8;
/// ... and the sources that vote on them (the refinement uses every source): a first round
/// with fewer, then the best few hypotheses again with all of them.
const VOTERS: usize = 150;
/// Voters of the first round.
const FIRST_VOTERS: usize = 40;
/// Hypotheses that go on to the second round.
const FINALISTS: usize = 6;
/// A second translation (half a box or more from the best) with this share of the best one's
/// vote, and pairing this share as many added to the refined motion, makes the estimate
/// ambiguous.
const AMBIGUOUS: f64 = 0.8;
/// How far (a share of the image diagonal) the camera may move a box between two frames.
const SEARCH: f64 = 0.2;
/// A pair agrees with a motion when the moved centre is within this share of the box size.
const TOLERANCE: f64 = 0.35;
/// Sizes of a pair within this ratio of each other (a frame's zoom is small).
const SIZE_RATIO: f64 = 1.5;

/// Whether `s` and `d` may be one object (class, size).
fn compatible(s: &BoxPoint, d: &BoxPoint, class_aware: bool) -> bool {
    let r = s.size / d.size;
    (!class_aware || s.class == d.class) && r < SIZE_RATIO && r > 1.0 / SIZE_RATIO
}

/// Detections bucketed on a square grid over their bounds (cells in one array, each cell's
/// points contiguous), for "which detections are near this point".
struct Grid {
    cell: f64,
    origin: (f64, f64),
    cells: (usize, usize),
    /// Where each cell's points start in `items` (one more entry than cells).
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(points: &[BoxPoint], cell: f64) -> Self {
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
    fn any_near(&self, x: f64, y: f64, r: f64, mut hit: impl FnMut(usize) -> bool) -> bool {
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

    /// Indices of points possibly within `r` of (x, y) (a superset: the cells touched).
    fn near(&self, x: f64, y: f64, r: f64, out: &mut Vec<usize>) {
        out.clear();
        let (nx, ny) = self.cells;
        let Some((gx0, gx1)) = self.span(x - r, x + r, self.origin.0, nx) else {
            return;
        };
        let Some((gy0, gy1)) = self.span(y - r, y + r, self.origin.1, ny) else {
            return;
        };
        for gy in gy0..=gy1 {
            let (a, b) = (self.start[gy * nx + gx0], self.start[gy * nx + gx1 + 1]);
            out.extend(
                self.items[a as usize..b as usize]
                    .iter()
                    .map(|&j| j as usize),
            );
        }
    }
}

/// A similarity x' = a x - b y + tx, y' = b x + a y + ty.
#[derive(Clone, Copy, Debug)]
struct Similarity {
    a: f64,
    b: f64,
    tx: f64,
    ty: f64,
}

impl Similarity {
    fn translation(tx: f64, ty: f64) -> Self {
        Self {
            a: 1.0,
            b: 0.0,
            tx,
            ty,
        }
    }

    fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.a * x - self.b * y + self.tx,
            self.b * x + self.a * y + self.ty,
        )
    }

    fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }

    fn homography(&self) -> Homography {
        Homography::from_row_major(&[
            self.a, -self.b, self.tx, self.b, self.a, self.ty, 0.0, 0.0, 1.0,
        ])
    }
}

/// A source paired with a detection: (source, detection, distance in pixels).
type Pair = (usize, usize, f64);

/// Each source paired with at most one detection under `m` (within `tol` of its size, nearest
/// first, each detection used once): (source, detection, distance).
fn pair_under(
    m: &Similarity,
    src: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    tol: f64,
    class_aware: bool,
) -> Vec<(usize, usize, f64)> {
    let map = |x: f64, y: f64| Some(m.apply(x, y));
    pair_mapped(&map, m.scale(), src, dst, grid, tol, class_aware)
}

/// As [`pair_under`] for any map of points (`None`: the point does not map) whose local scale
/// is about `scale`.
fn pair_mapped(
    map: &dyn Fn(f64, f64) -> Option<(f64, f64)>,
    scale: f64,
    src: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    tol: f64,
    class_aware: bool,
) -> Vec<(usize, usize, f64)> {
    let mut cand = Vec::new();
    let mut near = Vec::new();
    for (i, s) in src.iter().enumerate() {
        let Some((x, y)) = map(s.x, s.y) else {
            continue;
        };
        let r = tol * s.size * scale;
        grid.near(x, y, r, &mut near);
        for &j in &near {
            let d = &dst[j];
            // Squared distances: `hypot` is slow, and this runs for every candidate.
            let d2 = (d.x - x).powi(2) + (d.y - y).powi(2);
            if d2 <= r * r && compatible(s, d, class_aware) {
                cand.push((i, j, d2.sqrt() / s.size));
            }
        }
    }
    cand.sort_by(|p, q| p.2.total_cmp(&q.2).then(p.0.cmp(&q.0)).then(p.1.cmp(&q.1)));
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
fn fit(src: &[BoxPoint], dst: &[BoxPoint], pairs: &[(usize, usize, f64)]) -> Option<Similarity> {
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

/// The camera motion from `src` (where the tracks are predicted, in the previous frame's
/// coordinates) to `dst` (this frame's detections) in an image whose diagonal is `diagonal`
/// pixels; `None` when fewer than [`MIN_INLIERS`] pairs (and fewer than a quarter of the
/// smaller side) agree, or the fit is not a plausible frame-to-frame motion. With `image`, the
/// image's H(t-1 -> t) is scored by the same pairing ([`BoxMotion::image_support`]).
pub fn estimate(
    src: &[BoxPoint],
    dst: &[BoxPoint],
    diagonal: f64,
    class_aware: bool,
    image: Option<&Homography>,
) -> Option<BoxMotion> {
    if src.len() < MIN_INLIERS || dst.len() < MIN_INLIERS {
        return None;
    }
    // The most believed sources (ties by order, so the result is deterministic).
    let mut order: Vec<usize> = (0..src.len()).collect();
    order.sort_by(|&p, &q| src[q].weight.total_cmp(&src[p].weight).then(p.cmp(&q)));
    order.truncate(MAX_SOURCES);
    let src: Vec<BoxPoint> = order.iter().map(|&i| src[i]).collect();
    let median_size = {
        let mut s: Vec<f64> = dst.iter().map(|d| d.size).collect();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let grid = Grid::new(dst, (2.0 * median_size).max(4.0));
    let search = SEARCH * diagonal;
    // Translation hypotheses: each source's nearest candidates.
    let mut near = Vec::new();
    let mut hypotheses = Vec::new();
    for s in src.iter().take(PROPOSERS) {
        grid.near(s.x, s.y, search, &mut near);
        let mut c: Vec<(f64, usize)> = near
            .iter()
            .map(|&j| ((dst[j].x - s.x).powi(2) + (dst[j].y - s.y).powi(2), j))
            .filter(|&(d2, j)| d2 <= search * search && compatible(s, &dst[j], class_aware))
            .collect();
        let by_distance =
            |p: &(f64, usize), q: &(f64, usize)| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1));
        if c.len() > CANDIDATES {
            c.select_nth_unstable_by(CANDIDATES, by_distance);
            c.truncate(CANDIDATES);
        }
        c.sort_by(by_distance);
        hypotheses.extend(
            c.iter()
                .take(CANDIDATES)
                .map(|&(_, j)| (dst[j].x - s.x, dst[j].y - s.y)),
        );
    }
    // Vote: the weight of the sources that land on a detection under each translation.
    let vote = |tx: f64, ty: f64, voters: usize| -> f64 {
        let mut score = 0.0;
        for s in src.iter().take(voters) {
            let (x, y) = (s.x + tx, s.y + ty);
            let r = TOLERANCE * s.size;
            if grid.any_near(x, y, r, |j| {
                (dst[j].x - x).powi(2) + (dst[j].y - y).powi(2) <= r * r
                    && compatible(s, &dst[j], class_aware)
            }) {
                score += s.weight;
            }
        }
        score
    };
    // Static objects all propose the same translation: one vote per pixel of it.
    let mut seen = rustc_hash::FxHashSet::default();
    hypotheses.retain(|&(tx, ty)| seen.insert((tx.round() as i64, ty.round() as i64)));
    let mut first: Vec<(f64, usize)> = hypotheses
        .iter()
        .enumerate()
        .map(|(k, &(tx, ty))| (vote(tx, ty, FIRST_VOTERS), k))
        .collect();
    first.sort_by(|p, q| q.0.total_cmp(&p.0).then(p.1.cmp(&q.1)));
    // The finalists, each at least half a box from the others (a near copy of one is the same
    // answer, not a rival).
    let apart = 0.5 * median_size;
    let mut finalists: Vec<(f64, f64, f64)> = Vec::new();
    for &(_, k) in &first {
        let (tx, ty) = hypotheses[k];
        if finalists
            .iter()
            .all(|f| (f.1 - tx).powi(2) + (f.2 - ty).powi(2) > apart * apart)
        {
            finalists.push((vote(tx, ty, VOTERS), tx, ty));
            if finalists.len() == FINALISTS {
                break;
            }
        }
    }
    finalists.sort_by(|p, q| q.0.total_cmp(&p.0));
    let best = *finalists.first()?;
    // Refinement: pair, fit, again (the tolerance wide at first for a rotation or zoom the
    // translation missed, then tighter).
    let mut m = Similarity::translation(best.1, best.2);
    for tol in [2.0 * TOLERANCE, 1.5 * TOLERANCE, TOLERANCE, TOLERANCE] {
        let pairs = pair_under(&m, &src, dst, &grid, tol, class_aware);
        if pairs.len() < MIN_INLIERS {
            return None;
        }
        m = fit(&src, dst, &pairs)?;
    }
    let mut pairs = pair_under(&m, &src, dst, &grid, TOLERANCE, class_aware);
    // A rival translation that, added to the refined motion, pairs almost as many means a
    // repeating pattern (a lattice of parked cars, a packed crowd): the boxes cannot tell one
    // shift from the other, so they say nothing. (Asked of the refined motion: a turn or a
    // zoom spreads the translations too, which the fit takes up and a lattice shift does not.)
    for r in finalists
        .iter()
        .skip(1)
        .filter(|r| r.0 >= AMBIGUOUS * best.0)
    {
        let (dx, dy) = (r.1 - best.1, r.2 - best.2);
        let shifted = |x: f64, y: f64| {
            let (u, v) = m.apply(x, y);
            Some((u + dx, v + dy))
        };
        let rivals = pair_mapped(
            &shifted,
            m.scale(),
            &src,
            dst,
            &grid,
            TOLERANCE,
            class_aware,
        );
        if rivals.len() as f64 >= AMBIGUOUS * pairs.len() as f64 {
            return None;
        }
    }
    let needed = MIN_INLIERS.max(src.len().min(dst.len()) / 4);
    let scale = m.scale();
    if pairs.len() < needed || !(0.8..=1.25).contains(&scale) {
        return None;
    }
    let mut to_prev = m.homography();
    let mut params = 4;
    // Many pairs spread over the view say more than a similarity: the perspective of a tilted
    // camera (a similarity is 1 px off over a 720p crowd, the image's homography half that).
    if pairs.len() >= HOMOGRAPHY_PAIRS {
        if let Some((h, p)) =
            homography_over(&to_prev, &pairs, &src, dst, &grid, class_aware, diagonal)
        {
            (to_prev, pairs, params) = (h, p, 8);
        }
    }
    let rms_px = (pairs.iter().map(|p| p.2 * p.2).sum::<f64>() / pairs.len() as f64).sqrt();
    let image_support = image.map(|h| {
        let map = |x: f64, y: f64| h.apply(x, y);
        let r = h.0;
        let scale = (r[(0, 0)] * r[(1, 1)] - r[(0, 1)] * r[(1, 0)]).abs().sqrt()
            / r[(2, 2)].abs().max(1e-9);
        pair_mapped(&map, scale, &src, dst, &grid, TOLERANCE, class_aware).len()
    });
    let image_rms_px = image.map(|h| {
        let sum: f64 = pairs
            .iter()
            .map(|&(i, j, _)| match h.apply(src[i].x, src[i].y) {
                Some((x, y)) => (x - dst[j].x).powi(2) + (y - dst[j].y).powi(2),
                None => f64::MAX / pairs.len() as f64,
            })
            .sum();
        (sum / pairs.len() as f64).sqrt()
    });
    to_prev.is_finite().then_some(BoxMotion {
        to_prev,
        inliers: pairs.len(),
        sources: src.len(),
        rms_px,
        params,
        image_support,
        image_rms_px,
    })
}

/// A homography fitted to the pairs the similarity `sim` made (normalised DLT over the centres),
/// re-paired under it; `None` unless it is finite, within a twentieth of the diagonal of `sim`
/// everywhere in view, and pairs at least as many.
#[allow(clippy::too_many_arguments)]
fn homography_over(
    sim: &Homography,
    pairs: &[(usize, usize, f64)],
    src: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    class_aware: bool,
    diagonal: f64,
) -> Option<(Homography, Vec<Pair>)> {
    let a: Vec<(f64, f64)> = pairs.iter().map(|p| (src[p.0].x, src[p.0].y)).collect();
    let b: Vec<(f64, f64)> = pairs.iter().map(|p| (dst[p.1].x, dst[p.1].y)).collect();
    let h = crate::geometry::dlt::dlt(&a, &b)?.normalized();
    if !h.is_finite() {
        return None;
    }
    // The view's extent, from the sources.
    let (w, hgt) = src
        .iter()
        .fold((1.0f64, 1.0f64), |(w, y), s| (w.max(s.x), y.max(s.y)));
    if h.grid_error(sim, w, hgt) > 0.05 * diagonal {
        return None;
    }
    let map = |x: f64, y: f64| h.apply(x, y);
    let again = pair_mapped(&map, 1.0, src, dst, grid, TOLERANCE, class_aware);
    (again.len() >= pairs.len()).then_some((h, again))
}

/// The sources of frame `t`'s estimate: the tracks matched in frame `t - 1`, each at its box
/// predicted for `t` in frame `t - 1`'s coordinates (its own velocity applied), weighted by its
/// matches (up to five) and by how static it is (1 standing still, 1/2 moving a twentieth of its
/// size a frame).
pub fn sources(tracks: &[Track], t: usize, cfg: &super::TrackerConfig) -> Vec<BoxPoint> {
    tracks
        .iter()
        .filter(|tr| t > 0 && tr.frame + 1 == t && tr.state != TrackState::Removed)
        .map(|tr| {
            let mut p = BoxPoint::of(&tr.predicted_own(t, cfg), tr.class);
            let speed = (tr.velocity.0 as f64).hypot(tr.velocity.1 as f64);
            let hits = tr.hits.min(5) as f64 / 5.0;
            p.weight = hits / (1.0 + speed / (0.05 * p.size));
            p
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn point(x: f64, y: f64, size: f64) -> BoxPoint {
        BoxPoint {
            x,
            y,
            size,
            class: 1,
            weight: 1.0,
        }
    }

    fn moved(m: &Similarity, p: &BoxPoint) -> BoxPoint {
        let (x, y) = m.apply(p.x, p.y);
        BoxPoint {
            x,
            y,
            size: p.size * m.scale(),
            ..*p
        }
    }

    #[test]
    fn a_pan_with_a_turn_and_a_zoom_is_found_among_noise_and_false_boxes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(46);
        let truth = Similarity {
            a: 1.02 * 0.03f64.cos(),
            b: 1.02 * 0.03f64.sin(),
            tx: -31.0,
            ty: 12.0,
        };
        let src: Vec<BoxPoint> = (0..60)
            .map(|_| {
                point(
                    rng.random_range(40.0..900.0),
                    rng.random_range(40.0..500.0),
                    rng.random_range(15.0..40.0),
                )
            })
            .collect();
        let mut dst: Vec<BoxPoint> = src
            .iter()
            .map(|p| {
                let mut q = moved(&truth, p);
                q.x += rng.random_range(-1.5..1.5);
                q.y += rng.random_range(-1.5..1.5);
                q
            })
            .collect();
        // A fifth missed, and false boxes where nothing was.
        dst.truncate(48);
        dst.extend((0..20).map(|_| {
            point(
                rng.random_range(0.0..960.0),
                rng.random_range(0.0..540.0),
                25.0,
            )
        }));
        let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
        let err = m.to_prev.grid_error(&truth.homography(), 960.0, 540.0);
        assert!(err < 1.5, "grid error {err} px");
        assert!(m.inliers >= 44, "{m:?}");
    }

    #[test]
    fn the_static_half_carries_the_estimate_when_the_other_half_moves() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pan = Similarity::translation(18.0, -9.0);
        let src: Vec<BoxPoint> = (0..40)
            .map(|_| {
                point(
                    rng.random_range(40.0..900.0),
                    rng.random_range(40.0..500.0),
                    30.0,
                )
            })
            .collect();
        let dst: Vec<BoxPoint> = src
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let mut q = moved(&pan, p);
                if k % 2 == 1 {
                    // Its own motion, in a direction of its own (more than the tolerance).
                    let a = rng.random_range(0.0..std::f64::consts::TAU);
                    q.x += 20.0 * a.cos();
                    q.y += 20.0 * a.sin();
                }
                q
            })
            .collect();
        let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
        let err = m.to_prev.grid_error(&pan.homography(), 960.0, 540.0);
        assert!(err < 0.5, "grid error {err} px");
        assert!((18..=26).contains(&m.inliers), "{m:?}");
    }

    #[test]
    fn a_lattice_shifted_is_ambiguous_and_gives_no_estimate() {
        // Parked cars in rows: shifted by (6, 4), every shift by one spacing matches nearly as
        // many (a row or a column fewer).
        let src: Vec<BoxPoint> = (0..100)
            .map(|k| {
                point(
                    100.0 + 28.0 * (k % 10) as f64,
                    100.0 + 28.0 * (k / 10) as f64,
                    20.0,
                )
            })
            .collect();
        let dst: Vec<BoxPoint> = src
            .iter()
            .map(|p| BoxPoint {
                x: p.x + 6.0,
                y: p.y + 4.0,
                ..*p
            })
            .collect();
        assert_eq!(estimate(&src, &dst, 1101.0, true, None), None);
        // The same boxes scattered (no period): the shift is found.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let src: Vec<BoxPoint> = (0..100)
            .map(|_| {
                point(
                    rng.random_range(40.0..900.0),
                    rng.random_range(40.0..500.0),
                    20.0,
                )
            })
            .collect();
        let dst: Vec<BoxPoint> = src
            .iter()
            .map(|p| BoxPoint {
                x: p.x + 6.0,
                y: p.y + 4.0,
                ..*p
            })
            .collect();
        let m = estimate(&src, &dst, 1101.0, true, None).expect("an estimate");
        assert!(
            m.to_prev.grid_error(
                &Similarity::translation(6.0, 4.0).homography(),
                960.0,
                540.0
            ) < 0.1
        );
    }

    #[test]
    fn too_few_boxes_or_no_agreement_give_no_estimate() {
        let src = [
            point(100.0, 100.0, 20.0),
            point(300.0, 100.0, 20.0),
            point(500.0, 300.0, 20.0),
        ];
        assert_eq!(estimate(&src, &src, 1000.0, true, None), None);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let scatter = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<BoxPoint> {
            (0..30)
                .map(|_| {
                    point(
                        rng.random_range(0.0..960.0),
                        rng.random_range(0.0..540.0),
                        20.0,
                    )
                })
                .collect()
        };
        let (a, b) = (scatter(&mut rng), scatter(&mut rng));
        // Unrelated boxes: chance pairs exist, a quarter of them agreeing does not.
        assert_eq!(estimate(&a, &b, 1101.0, true, None), None);
    }
}
