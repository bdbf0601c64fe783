//! A constant-velocity Kalman filter over a box (centre, width, height and their rates), with
//! process and measurement noise proportional to the box size (BoT-SORT's choice: a 200 px
//! truck jitters more in pixels than a 20 px pedestrian).
//!
//! The state lives in the coordinates of one frame (the frame of the track's last update):
//! [`BoxKalman::carried`] carries it into another frame's coordinates through the homography
//! between them, so camera motion never enters the velocity (stabilized coordinates).

use nalgebra::{SMatrix, SVector};

use crate::geometry::{Homography, Ltrb};

/// `[cx, cy, w, h, vx, vy, vw, vh]`.
pub(crate) type State = SVector<f64, 8>;
/// A covariance, or a linear map of states.
pub(crate) type Cov = SMatrix<f64, 8, 8>;
type Meas = SVector<f64, 4>;

/// Position noise, in box sizes per frame (BoT-SORT's `_std_weight_position`).
const STD_POSITION: f64 = 1.0 / 20.0;
/// Velocity noise, in box sizes per frame per frame (BoT-SORT's `_std_weight_velocity`).
const STD_VELOCITY: f64 = 1.0 / 160.0;
/// Smallest measurement noise, pixels: a detector's boxes are never better than about a pixel or
/// two, however small the object (size-proportional noise alone would make a 10 px box's
/// prediction far too sure of itself).
const MIN_MEASUREMENT_STD: f64 = 2.0;
/// The 95% point of the chi-square distribution with 4 degrees of freedom (DeepSORT's gate).
pub const CHI2_95_4DOF: f32 = 9.4877;

/// The noise of a filter, each a standard deviation in box sizes (width for x and w, height for
/// y and h): how far the true box may move per frame, how fast its velocity changes, and how
/// far a detection may be from the true box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Process noise of position and size, box sizes per frame.
    pub position: f64,
    /// Process noise of the rates, box sizes per frame per frame.
    pub velocity: f64,
    /// Measurement noise, box sizes (never below 2 pixels).
    pub measurement: f64,
    /// Standard deviation of a new filter's velocity, box sizes per frame (its mean is 0).
    pub initial_velocity: f64,
}

impl Noise {
    /// The association filter's noise (BoT-SORT's weights).
    pub const ASSOCIATION: Noise = Noise {
        position: STD_POSITION,
        velocity: STD_VELOCITY,
        measurement: STD_POSITION,
        initial_velocity: 10.0 * STD_VELOCITY,
    };
}

/// A Kalman filter over `[cx, cy, w, h, vx, vy, vw, vh]` (pixels, pixels per frame).
#[derive(Clone, Debug, PartialEq)]
pub struct BoxKalman {
    pub(crate) mean: State,
    pub(crate) cov: Cov,
    noise: Noise,
}

/// Centre and size of a box.
fn measurement(b: &Ltrb) -> Meas {
    Meas::new(
        0.5 * (b[0] + b[2]) as f64,
        0.5 * (b[1] + b[3]) as f64,
        ((b[2] - b[0]) as f64).max(1.0),
        ((b[3] - b[1]) as f64).max(1.0),
    )
}

/// Measurement noise of a box of size `w` x `h` (`std`: box sizes).
fn measurement_noise(w: f64, h: f64, std: f64) -> SMatrix<f64, 4, 4> {
    let (sw, sh) = (
        (std * w).max(MIN_MEASUREMENT_STD),
        (std * h).max(MIN_MEASUREMENT_STD),
    );
    let s = [sw, sh, sw, sh];
    SMatrix::<f64, 4, 4>::from_diagonal(&SVector::<f64, 4>::from_iterator(s.iter().map(|v| v * v)))
}

/// A linear map of states with at most two entries in a row, as the transition and the
/// homography's local map are, applied without the dense product's zero terms.
///
/// The same numbers as nalgebra's dense product, which sums a row's terms in column order,
/// the first term as it is: with every entry finite, a zero term (±0) added to a sum leaves
/// it unchanged, so the sum is the non-zero terms' in that order. A result of exactly zero is
/// taken as +0, which the dense sum gives too wherever a variance on the diagonal is positive
/// (a test compares them bit for bit on random filters).
#[derive(Clone, Copy)]
struct SparseMap {
    /// Per row: (column, value) of up to two entries, ascending by column; `len` are used.
    rows: [[(usize, f64); 2]; 8],
    len: [usize; 8],
}

impl SparseMap {
    /// The constant-velocity transition over `g` frames: x' = x + g v.
    fn transition(g: f64) -> Self {
        let mut m = SparseMap {
            rows: [[(0, 0.0); 2]; 8],
            len: [1; 8],
        };
        for i in 0..8 {
            m.rows[i][0] = (i, 1.0);
        }
        for i in 0..4 {
            m.rows[i][1] = (i + 4, g);
            m.len[i] = 2;
        }
        m
    }

    /// The map of [`BoxKalman::carried_with_map`]: the centre (and its rate) through the
    /// 2x2 Jacobian `j`, the sizes (and theirs) scaled by `sx`, `sy`.
    fn local(j: [[f64; 2]; 2], sx: f64, sy: f64) -> Self {
        let mut m = SparseMap {
            rows: [[(0, 0.0); 2]; 8],
            len: [1; 8],
        };
        for base in [0, 4] {
            m.rows[base] = [(base, j[0][0]), (base + 1, j[0][1])];
            m.rows[base + 1] = [(base, j[1][0]), (base + 1, j[1][1])];
            m.len[base] = 2;
            m.len[base + 1] = 2;
            m.rows[base + 2][0] = (base + 2, sx);
            m.rows[base + 3][0] = (base + 3, sy);
        }
        m
    }

    /// Row `i` of this map dotted with `value(k)`, in the dense product's order.
    #[inline(always)]
    fn dot(&self, i: usize, value: impl Fn(usize) -> f64) -> f64 {
        let row = &self.rows[i];
        let mut y = row[0].1 * value(row[0].0);
        if self.len[i] == 2 {
            y += row[1].1 * value(row[1].0);
        }
        y + 0.0
    }

    /// This map times `v`.
    fn apply(&self, v: &State) -> State {
        State::from_fn(|i, _| self.dot(i, |k| v[k]))
    }

    /// This map times `p` times its transpose, as `(m * p) * m.transpose()`.
    fn sandwich(&self, p: &Cov) -> Cov {
        let mp = Cov::from_fn(|i, j| self.dot(i, |k| p[(k, j)]));
        Cov::from_fn(|i, j| self.dot(j, |k| mp[(i, k)]))
    }

    /// The dense matrix.
    fn dense(&self) -> Cov {
        let mut a = Cov::zeros();
        for i in 0..8 {
            for &(k, v) in &self.rows[i][..self.len[i]] {
                a[(i, k)] = v;
            }
        }
        a
    }
}

/// Squared Mahalanobis distance of residual `y` under the inverted innovation covariance
/// `s_inv`; infinity-free: a singular covariance gives `f32::MAX`.
fn distance2_from(y: &Meas, s_inv: Option<SMatrix<f64, 4, 4>>) -> f32 {
    match s_inv {
        Some(s_inv) => {
            let d = (y.transpose() * s_inv * y)[0];
            if d.is_finite() {
                d.max(0.0).min(f32::MAX as f64) as f32
            } else {
                f32::MAX
            }
        }
        None => f32::MAX,
    }
}

/// A filter's prediction with its innovation covariance inverted once, to gate many boxes
/// ([`BoxKalman::prepared`]).
pub(crate) struct PreparedGate<'a> {
    kf: &'a BoxKalman,
    s_inv: Option<SMatrix<f64, 4, 4>>,
}

impl PreparedGate<'_> {
    /// [`BoxKalman::distance2`] of box `b`.
    pub(crate) fn distance2(&self, b: &Ltrb) -> f32 {
        distance2_from(&self.kf.residual(b), self.s_inv)
    }

    /// The prediction's box.
    pub(crate) fn ltrb(&self) -> Ltrb {
        self.kf.ltrb()
    }
}

impl BoxKalman {
    /// A filter started at box `b`, velocity zero and uncertain, with the association noise.
    pub fn new(b: &Ltrb) -> Self {
        Self::with_noise(b, Noise::ASSOCIATION)
    }

    /// A filter started at box `b` (its mean is `b` exactly), velocity zero and uncertain.
    pub fn with_noise(b: &Ltrb, noise: Noise) -> Self {
        let z = measurement(b);
        let (w, h) = (z[2], z[3]);
        let mut mean = State::zeros();
        mean.fixed_rows_mut::<4>(0).copy_from(&z);
        let (p, v) = (2.0 * noise.measurement, noise.initial_velocity);
        let std = [p * w, p * h, p * w, p * h, v * w, v * h, v * w, v * h];
        let cov = Cov::from_diagonal(&State::from_iterator(std.iter().map(|v| v * v)));
        Self { mean, cov, noise }
    }

    /// Centre velocity, pixels per frame.
    pub fn velocity(&self) -> (f32, f32) {
        (self.mean[4] as f32, self.mean[5] as f32)
    }

    /// The box of the state's mean.
    pub fn ltrb(&self) -> Ltrb {
        let (cx, cy, w, h) = (self.mean[0], self.mean[1], self.mean[2], self.mean[3]);
        [
            (cx - w / 2.0) as f32,
            (cy - h / 2.0) as f32,
            (cx + w / 2.0) as f32,
            (cy + h / 2.0) as f32,
        ]
    }

    /// Advances the state by `frames` frames (closed form of as many constant-velocity steps,
    /// the process noise taken at the current size).
    pub fn predict(&mut self, frames: usize) {
        if frames == 0 {
            return;
        }
        let g = frames as f64;
        let f = SparseMap::transition(g);
        let (w, h) = (self.mean[2].max(1.0), self.mean[3].max(1.0));
        let size = [w, h, w, h];
        // Sum over the g steps of F^k Q F^kT, per coordinate: position variance qp*g +
        // qv*sum(k^2), cross term qv*sum(k), velocity variance qv*g (k = 0..g-1).
        let sum_k = g * (g - 1.0) / 2.0;
        let sum_k2 = (g - 1.0) * g * (2.0 * g - 1.0) / 6.0;
        let mut q = Cov::zeros();
        for k in 0..4 {
            let qp = (self.noise.position * size[k]).powi(2);
            let qv = (self.noise.velocity * size[k]).powi(2);
            q[(k, k)] = qp * g + qv * sum_k2;
            q[(k, k + 4)] = qv * sum_k;
            q[(k + 4, k)] = qv * sum_k;
            q[(k + 4, k + 4)] = qv * g;
        }
        self.mean = f.apply(&self.mean);
        self.cov = f.sandwich(&self.cov) + q;
        self.keep_sane();
    }

    /// The measurement's innovation and its covariance.
    fn innovation(&self, b: &Ltrb) -> (Meas, SMatrix<f64, 4, 4>) {
        (self.residual(b), self.innovation_cov())
    }

    /// The measurement's residual from the state's box.
    fn residual(&self, b: &Ltrb) -> Meas {
        measurement(b) - self.mean.fixed_rows::<4>(0)
    }

    /// The innovation covariance (the same for every box).
    fn innovation_cov(&self) -> SMatrix<f64, 4, 4> {
        let r = measurement_noise(
            self.mean[2].max(1.0),
            self.mean[3].max(1.0),
            self.noise.measurement,
        );
        self.cov.fixed_view::<4, 4>(0, 0) + r
    }

    /// This prediction prepared to gate many boxes: [`Self::distance2`] with the innovation
    /// covariance inverted once instead of once a box (the same numbers).
    pub(crate) fn prepared(&self) -> PreparedGate<'_> {
        PreparedGate {
            kf: self,
            s_inv: self.innovation_cov().try_inverse(),
        }
    }

    /// Corrects the state with the observed box `b`.
    pub fn update(&mut self, b: &Ltrb) {
        let (y, s) = self.innovation(b);
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        // K = P H^T S^-1, with H = [I 0].
        let pht = self.cov.fixed_view::<8, 4>(0, 0).into_owned();
        let k = pht * s_inv;
        self.mean += k * y;
        self.cov -= k * pht.transpose();
        // Symmetric against rounding.
        self.cov = 0.5 * (self.cov + self.cov.transpose());
        self.keep_sane();
    }

    /// Squared Mahalanobis distance of box `b` from the state (4 degrees of freedom);
    /// infinity-free: a singular covariance gives `f32::MAX`.
    pub fn distance2(&self, b: &Ltrb) -> f32 {
        distance2_from(&self.residual(b), self.innovation_cov().try_inverse())
    }

    /// The state carried into another frame's coordinates by `h` (this frame -> that one):
    /// the centre is mapped, sizes scale with the box's projected size, and velocities and the
    /// covariance go through the homography's local linear map at the centre. `None` when the
    /// centre does not map (behind the camera).
    pub fn carried(&self, h: &Homography) -> Option<Self> {
        self.carried_by(h).map(|(kf, _)| kf)
    }

    /// As [`Self::carried`], with the linear map of states it applied (the Jacobian of the
    /// carry, for a smoother's backward pass).
    pub(crate) fn carried_with_map(&self, h: &Homography) -> Option<(Self, Cov)> {
        self.carried_by(h).map(|(kf, map)| (kf, map.dense()))
    }

    /// The carry itself and its sparse map (made dense only where a smoother asks for it).
    fn carried_by(&self, h: &Homography) -> Option<(Self, SparseMap)> {
        let (cx, cy) = (self.mean[0], self.mean[1]);
        let c = h.apply(cx, cy)?;
        // Local linear map by central differences of one pixel.
        let px = h.apply(cx + 1.0, cy)?;
        let mx = h.apply(cx - 1.0, cy)?;
        let py = h.apply(cx, cy + 1.0)?;
        let my = h.apply(cx, cy - 1.0)?;
        let j = [
            [(px.0 - mx.0) / 2.0, (py.0 - my.0) / 2.0],
            [(px.1 - mx.1) / 2.0, (py.1 - my.1) / 2.0],
        ];
        // Axis-aligned box sizes scale by the lengths of the mapped axes.
        let sx = (j[0][0].powi(2) + j[1][0].powi(2)).sqrt();
        let sy = (j[0][1].powi(2) + j[1][1].powi(2)).sqrt();
        let map = SparseMap::local(j, sx, sy);
        let mut mean = map.apply(&self.mean);
        mean[0] = c.0;
        mean[1] = c.1;
        let out = Self {
            mean,
            cov: map.sandwich(&self.cov),
            noise: self.noise,
        };
        (out.mean.iter().all(|v| v.is_finite()) && out.cov.iter().all(|v| v.is_finite()))
            .then_some((out, map))
    }

    /// The constant-velocity transition over `frames` frames.
    pub(crate) fn transition(frames: usize) -> Cov {
        let mut f = Cov::identity();
        for k in 0..4 {
            f[(k, k + 4)] = frames as f64;
        }
        f
    }

    /// Sizes stay at least one pixel, the state finite (a degenerate update restarts it).
    fn keep_sane(&mut self) {
        self.mean[2] = self.mean[2].max(1.0);
        self.mean[3] = self.mean[3].max(1.0);
        if !(self.mean.iter().all(|v| v.is_finite()) && self.cov.iter().all(|v| v.is_finite())) {
            *self = Self::with_noise(&[0.0, 0.0, 1.0, 1.0], self.noise);
        }
    }
}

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
fn within_groups(c: &Cov) -> bool {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Numbers uniform in [0, 1) from a xorshift generator started at `seed`.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn sparse_maps_give_the_dense_products_to_the_bit() {
        let mut rnd = uniform(0x853c_49e6_748f_ea9bu64);
        let same = |a: &Cov, b: &Cov, what: &str| {
            for (x, y) in a.iter().zip(b.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "{what}: {x} vs {y}");
            }
        };
        let mut checked = 0;
        for _ in 0..300 {
            // A filter as tracking makes them: started, predicted, updated, carried.
            let x = 1200.0 * rnd() as f32;
            let y = 700.0 * rnd() as f32;
            let b: Ltrb = [
                x,
                y,
                x + 5.0 + 60.0 * rnd() as f32,
                y + 5.0 + 60.0 * rnd() as f32,
            ];
            let mut kf = BoxKalman::new(&b);
            for step in 0..6 {
                let g = 1 + (rnd() * 4.0) as usize;
                let f = SparseMap::transition(g as f64);
                let dense = f.dense();
                assert_eq!(dense, BoxKalman::transition(g));
                same(
                    &f.sandwich(&kf.cov),
                    &(dense * kf.cov * dense.transpose()),
                    "F P F'",
                );
                let m = f.apply(&kf.mean);
                let want = dense * kf.mean;
                assert!(m
                    .iter()
                    .zip(want.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                let j = [
                    [0.9 + 0.2 * rnd(), 0.2 * rnd() - 0.1],
                    [0.2 * rnd() - 0.1, 0.9 + 0.2 * rnd()],
                ];
                let local = SparseMap::local(j, 0.9 + 0.2 * rnd(), 0.9 + 0.2 * rnd());
                let a = local.dense();
                same(
                    &local.sandwich(&kf.cov),
                    &(a * kf.cov * a.transpose()),
                    "A P A'",
                );
                kf.predict(g);
                let d = [
                    (rnd() * 6.0 - 3.0) as f32,
                    (rnd() * 6.0 - 3.0) as f32,
                    (rnd() * 2.0) as f32,
                ];
                if step % 3 != 2 {
                    let m = kf.ltrb();
                    kf.update(&[m[0] + d[0], m[1] + d[1], m[2] + d[0] + d[2], m[3] + d[1]]);
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 1800);
    }

    #[test]
    fn filters_keep_their_groups_apart_and_grouped_smoother_gains_equal_dense_ones() {
        let mut rnd = uniform(0x2545_f491_4f6c_dd1du64);
        let (mut updates, mut gains) = (0, 0);
        for _ in 0..200 {
            let (x, y) = (1200.0 * rnd() as f32, 700.0 * rnd() as f32);
            let b: Ltrb = [
                x,
                y,
                x + 5.0 + 80.0 * rnd() as f32,
                y + 5.0 + 80.0 * rnd() as f32,
            ];
            let mut kf = BoxKalman::new(&b);
            for _ in 0..8 {
                // Carried through a random local map (rotation and zoom), predicted, updated.
                let (a, z) = (0.2 * rnd() - 0.1, 0.9 + 0.2 * rnd());
                let map = SparseMap::local(
                    [[z * a.cos(), -z * a.sin()], [z * a.sin(), z * a.cos()]],
                    z,
                    z,
                );
                let before = kf.clone();
                kf.mean = map.apply(&kf.mean);
                kf.cov = map.sandwich(&kf.cov);
                let mut pred = kf.clone();
                pred.predict(1);
                let m = BoxKalman::transition(1) * map.dense();
                let dense = before.cov * m.transpose() * pred.cov.try_inverse().expect("pd");
                let grouped = smoother_gain(&before.cov, &m, &pred.cov).expect("finite");
                for (g, d) in grouped.iter().zip(dense.iter()) {
                    assert!((g - d).abs() <= 1e-9 * (1.0 + d.abs()), "gain {g} vs {d}");
                }
                gains += 1;
                kf = pred;
                let mb = kf.ltrb();
                let d = [(rnd() * 8.0 - 4.0) as f32, (rnd() * 8.0 - 4.0) as f32];
                let obs = [mb[0] + d[0], mb[1] + d[1], mb[2] + 2.0 * d[0], mb[3] - d[1]];
                kf.update(&obs);
                // Started, carried, predicted and updated: still zero between groups.
                assert!(within_groups(&kf.cov), "the filter keeps its groups apart");
                updates += 1;
            }
        }
        assert_eq!((updates, gains), (1600, 1600));
        // A covariance coupling the groups takes the dense path, to the bit.
        let mut p = BoxKalman::new(&[10.0, 10.0, 50.0, 40.0]).cov;
        p[(0, 2)] = 3.0;
        p[(2, 0)] = 3.0;
        assert!(!within_groups(&p));
        let m = BoxKalman::transition(1);
        let pred = SparseMap::transition(1.0).sandwich(&p) + Cov::identity();
        let dense = p * m.transpose() * pred.try_inverse().expect("pd");
        assert_eq!(smoother_gain(&p, &m, &pred), Some(dense));
    }

    fn shifted(b: Ltrb, dx: f32, dy: f32) -> Ltrb {
        [b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy]
    }

    #[test]
    fn learns_a_constant_velocity() {
        let b0: Ltrb = [100.0, 100.0, 140.0, 120.0];
        let mut kf = BoxKalman::new(&b0);
        for t in 1..40 {
            kf.predict(1);
            kf.update(&shifted(b0, 3.0 * t as f32, -(t as f32)));
        }
        let (vx, vy) = kf.velocity();
        assert!(
            (vx - 3.0).abs() < 0.05 && (vy + 1.0).abs() < 0.05,
            "{vx} {vy}"
        );
    }

    #[test]
    fn closed_form_prediction_equals_single_steps_at_constant_size() {
        let b0: Ltrb = [10.0, 20.0, 50.0, 60.0];
        let mut a = BoxKalman::new(&b0);
        a.update(&shifted(b0, 2.0, 1.0));
        let mut b = a.clone();
        a.predict(5);
        for _ in 0..5 {
            b.predict(1);
        }
        for (x, y) in a.mean.iter().zip(b.mean.iter()) {
            assert!((x - y).abs() < 1e-9);
        }
        for (x, y) in a.cov.iter().zip(b.cov.iter()) {
            assert!((x - y).abs() < 1e-9 * x.abs().max(1.0), "{x} {y}");
        }
    }

    #[test]
    fn gate_separates_near_from_far_and_grows_with_time() {
        let b0: Ltrb = [100.0, 100.0, 140.0, 140.0];
        let mut kf = BoxKalman::new(&b0);
        for _ in 0..10 {
            kf.predict(1);
            kf.update(&b0);
        }
        let mut one = kf.clone();
        one.predict(1);
        assert!(one.distance2(&shifted(b0, 1.0, 0.0)) < CHI2_95_4DOF);
        assert!(one.distance2(&shifted(b0, 40.0, 0.0)) > CHI2_95_4DOF);
        let mut many = kf.clone();
        many.predict(30);
        assert!(many.distance2(&shifted(b0, 20.0, 0.0)) < one.distance2(&shifted(b0, 20.0, 0.0)));
    }

    #[test]
    fn carried_through_a_translation_and_zoom() {
        // Large enough that the noise is size-proportional (above the pixel floor).
        let b0: Ltrb = [100.0, 100.0, 500.0, 300.0];
        let mut kf = BoxKalman::new(&b0);
        for t in 1..20 {
            kf.predict(1);
            kf.update(&shifted(b0, 2.0 * t as f32, 0.0));
        }
        // Zoom 2 about the origin, then shift by (5, 7).
        let h = Homography::from_rows([[2.0, 0.0, 5.0], [0.0, 2.0, 7.0], [0.0, 0.0, 1.0]]);
        let c = kf.carried(&h).unwrap();
        let (b, cb) = (kf.ltrb(), c.ltrb());
        assert!((cb[0] - (2.0 * b[0] + 5.0)).abs() < 1e-3);
        assert!((cb[3] - (2.0 * b[3] + 7.0)).abs() < 1e-3);
        assert!((c.velocity().0 - 2.0 * kf.velocity().0).abs() < 1e-4);
        // The distance of the same box, carried, is unchanged (it is a change of coordinates).
        let probe = shifted(b0, 41.0, 2.0);
        let probe_c = crate::geometry::project_ltrb(&h, &probe).unwrap();
        assert!((kf.distance2(&probe) - c.distance2(&probe_c)).abs() < 0.05 * kf.distance2(&probe));
    }

    #[test]
    fn degenerate_inputs_stay_finite() {
        let mut kf = BoxKalman::new(&[0.0, 0.0, 0.0, 0.0]);
        kf.predict(1000);
        kf.update(&[f32::MAX, 0.0, f32::MAX, 1.0]);
        assert!(kf.ltrb().iter().all(|v| v.is_finite()));
        assert!(kf.distance2(&[0.0, 0.0, 1.0, 1.0]).is_finite());
    }
}
