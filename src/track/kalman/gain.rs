//! The Rauch-Tung-Striebel smoother's gain, group by group: no step of the box filter couples
//! the centre, the width and the height, so the gain is a 4x4 and two 2x2 inverses instead of
//! an 8x8 one.

use nalgebra::SMatrix;

use super::Cov;

/// The state's coordinates in the groups no step of the filter ever couples: the centre and
/// its rate (the homography's local map mixes x and y), the width and its rate, the height and
/// its rate. Every covariance the filter makes is zero between groups (the start is diagonal;
/// the transition, the local map, the process noise and the update each stay within a group).
const GROUPS: ([usize; 4], [usize; 2], [usize; 2]) = ([0, 1, 4, 5], [2, 6], [3, 7]);

/// The group of coordinate `i` (0, 1 or 2).
const fn group_of(i: usize) -> usize {
    match i {
        0 | 1 | 4 | 5 => 0,
        2 | 6 => 1,
        _ => 2,
    }
}

/// The (row, column) entries of a covariance between groups (40 of 64), row by row.
const fn between_entries() -> [(usize, usize); 40] {
    let mut out = [(0, 0); 40];
    let (mut n, mut i) = (0, 0);
    while i < 8 {
        let mut j = 0;
        while j < 8 {
            if group_of(i) != group_of(j) {
                out[n] = (i, j);
                n += 1;
            }
            j += 1;
        }
        i += 1;
    }
    out
}

/// Entries between groups.
const BETWEEN: [(usize, usize); 40] = between_entries();

/// Whether `c` is zero between groups ([`GROUPS`]).
pub(super) fn within_groups(c: &Cov) -> bool {
    BETWEEN.iter().all(|&(i, j)| c[(i, j)] == 0.0)
}

/// One group's part of the smoother's gain, `p m^T pred^-1` on coordinates `g`, written into
/// `out`; `false` where its predicted covariance does not invert.
fn group_gain<const N: usize>(g: [usize; N], p: &Cov, m: &Cov, pred: &Cov, out: &mut Cov) -> bool
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let part = |c: &Cov| SMatrix::<f64, N, N>::from_fn(|i, j| c[(g[i], g[j])]);
    let Some(inv) = part(pred).try_inverse() else {
        return false;
    };
    let gain = part(p) * part(m).transpose() * inv;
    for i in 0..N {
        for j in 0..N {
            out[(g[i], g[j])] = gain[(i, j)];
        }
    }
    true
}

/// The Rauch-Tung-Striebel gain `p m^T pred^-1` of a step from filtered covariance `p` through
/// the state map `m` to the predicted covariance `pred`; `None` where `pred` does not invert or
/// the gain is not finite. Where all three are zero between [`GROUPS`] (as the filter makes
/// them) the gain is too, and it is computed group by group: a 4x4 and two 2x2 inverses instead
/// of an 8x8 one (the same gain to rounding; most of a frameless run's smoothing time).
pub(crate) fn smoother_gain(p: &Cov, m: &Cov, pred: &Cov) -> Option<Cov> {
    let gain = if within_groups(pred) && within_groups(p) && within_groups(m) {
        let mut out = Cov::zeros();
        let ok = group_gain(GROUPS.0, p, m, pred, &mut out)
            && group_gain(GROUPS.1, p, m, pred, &mut out)
            && group_gain(GROUPS.2, p, m, pred, &mut out);
        ok.then_some(out)?
    } else {
        p * m.transpose() * pred.try_inverse()?
    };
    gain.iter().all(|v| v.is_finite()).then_some(gain)
}
