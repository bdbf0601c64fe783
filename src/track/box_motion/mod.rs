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

mod pairing;
#[cfg(test)]
mod tests;

use super::lifecycle::{centre, Track, TrackState};
use crate::geometry::{Homography, Ltrb};
use pairing::{compatible, fit, pair_mapped, pair_under, Grid, Pair, Similarity};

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
    /// Root mean square distance of the centres over the pairs the image's homography makes
    /// itself (with `image`; `None` where it pairs none): beside [`Self::rms_px`], two motions
    /// judged alike, each by the pairs it chose.
    pub image_pairs_rms_px: Option<f64>,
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
    // (Keys are unique, so an unstable sort gives the same order, here and below.)
    order.sort_unstable_by(|&p, &q| src[q].weight.total_cmp(&src[p].weight).then(p.cmp(&q)));
    order.truncate(MAX_SOURCES);
    let src: Vec<BoxPoint> = order.iter().map(|&i| src[i]).collect();
    let median_size = {
        let mut s: Vec<f64> = dst.iter().map(|d| d.size).collect();
        let middle = s.len() / 2;
        *s.select_nth_unstable_by(middle, f64::total_cmp).1
    };
    let grid = Grid::new(dst, (2.0 * median_size).max(4.0));
    let search = SEARCH * diagonal;
    // Translation hypotheses: each source's nearest candidates, looked for within a radius
    // doubled up to the search's until it holds enough of them (those found within r are
    // nearer than any beyond it, so the nearest are the same as over the whole search).
    let mut hypotheses = Vec::new();
    let mut c: Vec<(f64, usize)> = Vec::new();
    let first_radius = (4.0 * median_size).max(search / 8.0).min(search);
    for s in src.iter().take(PROPOSERS) {
        let mut r = first_radius;
        loop {
            c.clear();
            grid.for_near(s.x, s.y, r, |j| {
                let d2 = (dst[j].x - s.x).powi(2) + (dst[j].y - s.y).powi(2);
                if d2 <= r * r && compatible(s, &dst[j], class_aware) {
                    c.push((d2, j));
                }
            });
            // (Written so that a search that is not a number ends the loop too.)
            if c.len() >= CANDIDATES || !(r < search) {
                break;
            }
            r = (2.0 * r).min(search);
        }
        let by_distance =
            |p: &(f64, usize), q: &(f64, usize)| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1));
        if c.len() > CANDIDATES {
            c.select_nth_unstable_by(CANDIDATES, by_distance);
            c.truncate(CANDIDATES);
        }
        c.sort_unstable_by(by_distance);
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
    let mut seen =
        rustc_hash::FxHashSet::with_capacity_and_hasher(hypotheses.len(), Default::default());
    hypotheses.retain(|&(tx, ty)| seen.insert((tx.round() as i64, ty.round() as i64)));
    let mut first: Vec<(f64, usize)> = first_round(
        &src[..src.len().min(FIRST_VOTERS)],
        dst,
        &grid,
        &hypotheses,
        search,
        class_aware,
    )
    .into_iter()
    .enumerate()
    .map(|(k, score)| (score, k))
    .collect();
    first.sort_unstable_by(|p, q| q.0.total_cmp(&p.0).then(p.1.cmp(&q.1)));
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
    let image_pairs = image.map(|h| {
        let map = |x: f64, y: f64| h.apply(x, y);
        let r = h.0;
        let scale = (r[(0, 0)] * r[(1, 1)] - r[(0, 1)] * r[(1, 0)]).abs().sqrt()
            / r[(2, 2)].abs().max(1e-9);
        pair_mapped(&map, scale, &src, dst, &grid, TOLERANCE, class_aware)
    });
    let image_support = image_pairs.as_ref().map(Vec::len);
    let image_pairs_rms_px = image_pairs
        .filter(|p| !p.is_empty())
        .map(|p| (p.iter().map(|q| q.2 * q.2).sum::<f64>() / p.len() as f64).sqrt());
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
        image_pairs_rms_px,
    })
}

/// The first round's vote on every translation of `hypotheses`, by `voters` (at most 64): each
/// voter's weight where, moved by the translation, it lands on a compatible detection within
/// [`TOLERANCE`] of its size, summed in voter order — the vote of [`estimate`]'s second round,
/// computed from the other side: each voter's detections within reach (`search` and its
/// tolerance) are its displacements, and the translations near each displacement (on a grid
/// of their own) are tested, instead of a grid query per voter and translation (12,800 a frame
/// for 40 voters and 320 translations: most of a frameless run's time). The same test on the
/// same numbers: the votes are equal bit for bit.
fn first_round(
    voters: &[BoxPoint],
    dst: &[BoxPoint],
    grid: &Grid,
    hypotheses: &[(f64, f64)],
    search: f64,
    class_aware: bool,
) -> Vec<f64> {
    debug_assert!(voters.len() <= 64);
    // The translations on a grid of their own, cells about a voter's reach wide (and no more
    // than 256 across the search, so that tiny boxes in a large frame do not make it huge).
    let points: Vec<BoxPoint> = hypotheses
        .iter()
        .map(|&(x, y)| BoxPoint {
            x,
            y,
            size: 1.0,
            class: 0,
            weight: 1.0,
        })
        .collect();
    let reach = voters.iter().map(|s| TOLERANCE * s.size).sum::<f64>() / voters.len().max(1) as f64;
    let by_place = Grid::new(&points, (2.0 * reach).max(search / 128.0).max(1.0));
    // Which voters land on a detection, per translation.
    let mut hits = vec![0u64; hypotheses.len()];
    for (v, s) in voters.iter().enumerate() {
        let r = TOLERANCE * s.size;
        // Every detection a translation within `search` can bring the voter onto (a pixel
        // more: the cells touched are a superset anyway).
        grid.for_near(s.x, s.y, search + r + 1.0, |j| {
            let d = &dst[j];
            if !compatible(s, d, class_aware) {
                return;
            }
            // The translations within r of this displacement (the cells touched, a hair wider
            // than the test below can accept), then the test itself as the vote writes it.
            by_place.for_near(d.x - s.x, d.y - s.y, r + 1e-6, |k| {
                if hits[k] >> v & 1 == 1 {
                    return;
                }
                let (tx, ty) = hypotheses[k];
                let (x, y) = (s.x + tx, s.y + ty);
                if (d.x - x).powi(2) + (d.y - y).powi(2) <= r * r {
                    hits[k] |= 1 << v;
                }
            });
        });
    }
    // Each translation's voters summed in voter order, over the set bits alone.
    hits.iter()
        .map(|&h| {
            let (mut score, mut bits) = (0.0, h);
            while bits != 0 {
                score += voters[bits.trailing_zeros() as usize].weight;
                bits &= bits - 1;
            }
            score
        })
        .collect()
}

/// A homography fitted to the pairs the similarity `sim` made (normalised DLT over the centres),
/// re-paired under it; `None` unless it is finite, within a twentieth of the diagonal of `sim`
/// everywhere in view, and pairs at least as many.
#[allow(clippy::too_many_arguments)]
fn homography_over(
    sim: &Homography,
    pairs: &[Pair],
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
