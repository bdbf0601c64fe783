//! Scripted flights: one camera pose per frame for each preset.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::camera::Pose;

/// A camera flight: how the drone moves over the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Preset {
    /// Hovering: small jitter of position and attitude.
    Hover,
    /// Yawing in place while drifting forward slowly.
    Turn,
    /// Climbing and descending, so the scene zooms.
    Climb,
    /// Fast sideways translation with an oblique view.
    Pan,
    /// Circling a point while looking at it: strong perspective change.
    Orbit,
    /// Abrupt random changes of velocity, yaw, climb and tilt, with shake.
    Jerky,
    /// Not a drone: a camera carried along a pedestrian street at 5 m (a camera pole, or a
    /// walkway above the street: the renderer's view must stay below the horizon), walking
    /// forward at 1.4 m/s with its steps' bob and sway and a wandering look, over people only
    /// (the street scene: big near, small far, hiding each other).
    /// Not in [`Preset::ALL`].
    Walk,
}

impl Preset {
    /// Every drone flight (the walking camera, [`Preset::Walk`], films a street scene of its
    /// own and is asked for by name).
    pub const ALL: [Preset; 6] = [
        Preset::Hover,
        Preset::Turn,
        Preset::Climb,
        Preset::Pan,
        Preset::Orbit,
        Preset::Jerky,
    ];

    /// The preset's name (`hover`, `turn`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Preset::Hover => "hover",
            Preset::Turn => "turn",
            Preset::Climb => "climb",
            Preset::Pan => "pan",
            Preset::Orbit => "orbit",
            Preset::Jerky => "jerky",
            Preset::Walk => "walk",
        }
    }
}

/// A smooth random signal in [-1, 1]: three sinusoids of random frequency and phase.
struct Wobble {
    parts: [(f64, f64, f64); 3],
}

impl Wobble {
    fn new(rng: &mut ChaCha8Rng, min_hz: f64, max_hz: f64) -> Self {
        let mut part = || {
            (
                rng.random_range(min_hz..max_hz) * std::f64::consts::TAU,
                rng.random_range(0.0..std::f64::consts::TAU),
                rng.random_range(0.5..1.0),
            )
        };
        let parts = [part(), part(), part()];
        Self { parts }
    }
    fn at(&self, t: f64) -> f64 {
        let total: f64 = self.parts.iter().map(|p| p.2).sum();
        self.parts
            .iter()
            .map(|(w, ph, a)| a * (w * t + ph).sin())
            .sum::<f64>()
            / total
    }
}

/// Poses of `frames` frames at `fps`. The tilt never lets the image's top edge reach the
/// horizon, so every pixel sees the ground.
pub fn poses(preset: Preset, seed: u64, frames: usize, fps: f64, vfov: f64) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x666c_6967_6874);
    let max_tilt = (80f64.to_radians() - vfov / 2.0).max(0.0);
    let jitter: Vec<Wobble> = (0..6).map(|_| Wobble::new(&mut rng, 0.2, 1.5)).collect();
    let yaw0 = rng.random_range(0.0..std::f64::consts::TAU);
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let dt = 1.0 / fps;
    let mut out = Vec::with_capacity(frames);
    // State integrated by the jerky preset.
    let mut pos = Vector3::new(0.0, 0.0, 55.0);
    let (mut yaw, mut tilt) = (yaw0, 30f64.to_radians());
    let (mut vel, mut yaw_rate, mut climb, mut tilt_target) =
        (Vector3::zeros(), 0.0f64, 0.0f64, tilt);
    let mut next_change = 0.0;
    for i in 0..frames {
        let t = i as f64 * dt;
        let j = |k: usize| jitter[k].at(t);
        let pose = match preset {
            Preset::Hover => Pose {
                position: Vector3::new(0.4 * j(0), 0.4 * j(1), 55.0 + 0.3 * j(2)),
                yaw: yaw0 + 0.6f64.to_radians() * j(3),
                tilt: 25f64.to_radians() + 0.5f64.to_radians() * j(4),
                roll: 0.4f64.to_radians() * j(5),
            },
            Preset::Turn => {
                let yaw = yaw0 + sign * 18f64.to_radians() * t;
                Pose {
                    position: Vector3::new(
                        1.0 * t * yaw0.cos() + 0.2 * j(0),
                        1.0 * t * yaw0.sin() + 0.2 * j(1),
                        60.0 + 0.2 * j(2),
                    ),
                    yaw,
                    tilt: 30f64.to_radians() + 0.5f64.to_radians() * j(4),
                    roll: 0.3f64.to_radians() * j(5),
                }
            }
            Preset::Climb => {
                let alt = 60.0 - 25.0 * (std::f64::consts::TAU * t / 16.0).cos();
                Pose {
                    position: Vector3::new(0.3 * j(0), 0.3 * j(1), alt),
                    yaw: yaw0 + 3f64.to_radians() * t,
                    tilt: 20f64.to_radians() + 0.5f64.to_radians() * j(4),
                    roll: 0.3f64.to_radians() * j(5),
                }
            }
            Preset::Pan => {
                // Fly sideways (perpendicular to the view heading) at 14 m/s.
                let side = Vector3::new(yaw0.sin(), -yaw0.cos(), 0.0) * sign;
                Pose {
                    position: side * 14.0 * t + Vector3::new(0.3 * j(0), 0.3 * j(1), 50.0),
                    yaw: yaw0 + 1f64.to_radians() * j(3),
                    tilt: 45f64.to_radians().min(max_tilt) + 0.5f64.to_radians() * j(4),
                    roll: 0.5f64.to_radians() * j(5),
                }
            }
            Preset::Orbit => {
                let (radius, alt) = (55.0, 45.0);
                let ang = yaw0 + sign * 14f64.to_radians() * t;
                let position = Vector3::new(radius * ang.cos(), radius * ang.sin(), alt);
                // Look at the orbit centre.
                let yaw = (-position.y).atan2(-position.x);
                Pose {
                    position,
                    yaw,
                    tilt: (radius / alt).atan().min(max_tilt),
                    roll: 0.3f64.to_radians() * j(5),
                }
            }
            Preset::Jerky => {
                if t >= next_change {
                    next_change = t + rng.random_range(0.3..1.2);
                    let speed = rng.random_range(0.0..10.0);
                    let dir = rng.random_range(0.0..std::f64::consts::TAU);
                    vel = Vector3::new(speed * dir.cos(), speed * dir.sin(), 0.0);
                    yaw_rate = rng.random_range(-30f64..30.0).to_radians();
                    climb = rng.random_range(-4.0..4.0);
                    tilt_target = rng
                        .random_range(10f64..max_tilt.to_degrees().min(45.0))
                        .to_radians();
                }
                pos += vel * dt;
                pos.z = (pos.z + climb * dt).clamp(30.0, 100.0);
                yaw += yaw_rate * dt;
                // Tilt slews towards its target at up to 18 degrees a second: a gimbal move, not a step.
                tilt += (tilt_target - tilt).clamp(-0.6f64.to_radians(), 0.6f64.to_radians());
                let shake = 1.2f64.to_radians();
                Pose {
                    position: pos + Vector3::new(0.3 * j(0), 0.3 * j(1), 0.3 * j(2)),
                    yaw: yaw + shake * j(3),
                    tilt: (tilt + shake * j(4)).clamp(0.0, max_tilt),
                    roll: shake * j(5),
                }
            }
            Preset::Walk => {
                // Steps at 1.8 Hz bob the camera and pitch it; each stride sways and rolls it.
                let forward = Vector3::new(yaw0.cos(), yaw0.sin(), 0.0);
                let side = Vector3::new(yaw0.sin(), -yaw0.cos(), 0.0);
                let step = (std::f64::consts::TAU * 1.8 * t).sin();
                let stride = (std::f64::consts::TAU * 0.9 * t).sin();
                Pose {
                    position: forward * 1.4 * t
                        + side * (0.03 * stride + 0.1 * j(0))
                        + Vector3::new(0.0, 0.0, 5.0 + 0.04 * step),
                    yaw: yaw0 + 5f64.to_radians() * j(3),
                    tilt: (62f64.to_radians()
                        + 1f64.to_radians() * step
                        + 2f64.to_radians() * j(4))
                    .min(max_tilt),
                    roll: 1.5f64.to_radians() * stride + 0.5f64.to_radians() * j(5),
                }
            }
        };
        out.push(pose);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The walking camera walks: 1.4 m/s forward along its first heading, 5 m up with its
    /// steps' bob of a few centimetres, its view kept below the horizon.
    #[test]
    fn the_walking_camera_walks_at_a_walkers_pace_below_the_horizon() {
        let vfov = 36f64.to_radians();
        let p = poses(Preset::Walk, 3, 90, 30.0, vfov);
        let (first, last) = (p[0], p[89]);
        let heading = Vector3::new(first.yaw.cos(), first.yaw.sin(), 0.0);
        let walked = (last.position - first.position).dot(&heading);
        assert!((walked - 1.4 * 89.0 / 30.0).abs() < 0.25, "{walked}");
        for q in &p {
            assert!(
                (q.position.z - 5.0).abs() <= 0.04 + 1e-9,
                "{}",
                q.position.z
            );
            assert!(q.tilt <= 80f64.to_radians() - vfov / 2.0 + 1e-12);
        }
        assert!(!Preset::ALL.contains(&Preset::Walk));
        assert_eq!(Preset::Walk.name(), "walk");
    }
}
