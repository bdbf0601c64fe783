//! A constant-velocity Kalman filter over a box (centre, width, height and their rates), with
//! process and measurement noise proportional to the box size (BoT-SORT's choice: a 200 px
//! truck jitters more in pixels than a 20 px pedestrian).
//!
//! The state lives in the coordinates of one frame (the frame of the track's last update):
//! [`BoxKalman::carried`] carries it into another frame's coordinates through the homography
//! between them, so camera motion never enters the velocity (stabilized coordinates).

use nalgebra::{SMatrix, SVector};

use crate::geometry::{Homography, Ltrb};

mod gain;
pub(crate) use gain::smoother_gain;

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

#[cfg(test)]
mod tests;
