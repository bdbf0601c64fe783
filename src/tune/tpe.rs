//! The Tree-structured Parzen Estimator (Bergstra et al. 2011, Optuna's default sampler): the
//! finished trials are split into the best `GAMMA` and the rest; for each setting a Parzen
//! density of each group is fitted on the unit interval (a Gaussian per trial, widths from the
//! neighbours' spacing, plus a flat prior), candidates are drawn from the good density, and
//! the one with the highest good/bad ratio is tried. The first trials are drawn uniformly.

use super::space::{Kind, Param, Value};

/// Share of finished trials taken as good.
const GAMMA: f64 = 0.25;
/// Trials drawn uniformly before the densities are used.
pub const STARTUP: usize = 5;
/// Candidates drawn from the good density per setting.
const CANDIDATES: usize = 24;

/// A small deterministic generator (xorshift64*), seeded per search for reproducible runs.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// Uniform on [0, 1).
    pub fn unit(&mut self) -> f64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        (x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let (a, b) = (self.unit().max(1e-300), self.unit());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// A Parzen density on [0, 1]: Gaussians at `points` with widths from their spacing, and a
/// flat prior of the weight of one point.
struct Parzen {
    points: Vec<f64>,
    widths: Vec<f64>,
}

impl Parzen {
    fn new(mut points: Vec<f64>) -> Self {
        points.sort_by(f64::total_cmp);
        let n = points.len();
        let widths = (0..n)
            .map(|k| {
                let left = if k == 0 {
                    points[k]
                } else {
                    points[k] - points[k - 1]
                };
                let right = if k + 1 == n {
                    1.0 - points[k]
                } else {
                    points[k + 1] - points[k]
                };
                // Optuna's "magic clip": never narrower than 1 / min(100, 1 + n), so a
                // cluster of good points does not stop the search from looking around it.
                left.max(right)
                    .clamp(1.0 / (1.0 + n as f64).min(100.0), 1.0)
            })
            .collect();
        Self { points, widths }
    }

    fn density(&self, x: f64) -> f64 {
        let n = self.points.len() as f64;
        let mut d = 1.0; // the flat prior, weight 1
        for (p, w) in self.points.iter().zip(&self.widths) {
            let z = (x - p) / w;
            d += (-0.5 * z * z).exp() / (w * (std::f64::consts::TAU).sqrt());
        }
        d / (n + 1.0)
    }

    fn sample(&self, rng: &mut Rng) -> f64 {
        let k = (rng.unit() * (self.points.len() + 1) as f64) as usize;
        if k >= self.points.len() {
            return rng.unit();
        }
        (self.points[k] + self.widths[k] * rng.normal()).clamp(0.0, 1.0)
    }
}

/// The next trial's values, given the finished trials' values and objectives (higher is
/// better).
pub fn suggest(space: &[Param], done: &[(Vec<Value>, f64)], rng: &mut Rng) -> Vec<Value> {
    if done.len() < STARTUP {
        return space.iter().map(|p| p.kind.at(rng.unit())).collect();
    }
    let mut order: Vec<usize> = (0..done.len()).collect();
    order.sort_by(|&a, &b| done[b].1.total_cmp(&done[a].1));
    let n_good = ((done.len() as f64 * GAMMA).ceil() as usize).max(1);
    let (good, bad) = order.split_at(n_good);
    space
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let unit = |set: &[usize]| -> Vec<f64> {
                set.iter().map(|&t| done[t].0[i].unit(&p.kind)).collect()
            };
            if p.kind == Kind::Bool {
                // Counts with a prior of one each way.
                let share = |set: &[usize]| {
                    (unit(set).iter().filter(|&&u| u >= 0.5).count() as f64 + 1.0)
                        / (set.len() as f64 + 2.0)
                };
                let (g, b) = (share(good), share(bad));
                let ratio_true = g / b;
                let ratio_false = (1.0 - g) / (1.0 - b);
                return Value::Bool(ratio_true >= ratio_false);
            }
            let (l, g) = (Parzen::new(unit(good)), Parzen::new(unit(bad)));
            let best = (0..CANDIDATES)
                .map(|_| l.sample(rng))
                .max_by(|&a, &b| {
                    (l.density(a) / g.density(a)).total_cmp(&(l.density(b) / g.density(b)))
                })
                .unwrap_or(0.5);
            p.kind.at(best)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sampler_moves_towards_the_best_region_and_beats_random_search() {
        // A bowl with its best at 0.8 on one setting and 0.2 on the other.
        let space = vec![
            Param {
                name: "a".into(),
                kind: Kind::Float { lo: 0.0, hi: 1.0 },
            },
            Param {
                name: "b".into(),
                kind: Kind::Int { lo: 0, hi: 100 },
            },
        ];
        let f = |v: &[Value]| {
            let a = v[0].unit(&space[0].kind);
            let b = v[1].unit(&space[1].kind);
            -((a - 0.8).powi(2) + (b - 0.2).powi(2))
        };
        let (mut tpe_wins, runs) = (0, 10);
        for seed in 0..runs {
            let mut rng = Rng::new(seed);
            let mut done: Vec<(Vec<Value>, f64)> = Vec::new();
            for _ in 0..30 {
                let v = suggest(&space, &done, &mut rng);
                let y = f(&v);
                done.push((v, y));
            }
            let tpe_best = done.iter().map(|d| d.1).fold(f64::MIN, f64::max);
            let mut rng = Rng::new(seed + 1000);
            let random_best = (0..30)
                .map(|_| {
                    let v: Vec<Value> = space.iter().map(|p| p.kind.at(rng.unit())).collect();
                    f(&v)
                })
                .fold(f64::MIN, f64::max);
            tpe_wins += (tpe_best >= random_best) as usize;
            assert!(tpe_best > -0.01, "seed {seed}: best {tpe_best}");
        }
        assert!(
            tpe_wins >= 7,
            "TPE beat random search in {tpe_wins} of {runs} runs"
        );
    }
}
