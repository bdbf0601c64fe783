//! An endless synthetic detection source for endurance runs: objects that appear, cross a
//! 640x480 view in straight lines and leave, forever, deterministic from a fixed seed. No
//! pixels: it feeds the detection-only tracker (HMF and VCIL off) millions of frames fast.

use crate::detection::Detection;
use crate::geometry::BoxLTWH;

/// An endless scene: `n` objects, each crossing a 640x480 view in a straight line for 40 to
/// 200 frames, then replaced by a new one; detections every frame but 1 in 10 missed.
pub struct EndlessScene {
    state: u64,
    /// Per object: x, y, velocity x, velocity y, frames left.
    objects: Vec<(f64, f64, f64, f64, u32)>,
}

impl EndlessScene {
    /// A scene of `n` objects at a time.
    pub fn new(n: usize) -> Self {
        let mut s = Self {
            state: 0x9e37_79b9_7f4a_7c15,
            objects: Vec::new(),
        };
        for _ in 0..n {
            let o = s.spawn();
            s.objects.push(o);
        }
        s
    }
    fn next(&mut self) -> f64 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        (self.state >> 11) as f64 / (1u64 << 53) as f64
    }
    fn spawn(&mut self) -> (f64, f64, f64, f64, u32) {
        let (x, y) = (40.0 + 560.0 * self.next(), 40.0 + 400.0 * self.next());
        let (vx, vy) = (4.0 * self.next() - 2.0, 4.0 * self.next() - 2.0);
        (x, y, vx, vy, 40 + (160.0 * self.next()) as u32)
    }
    /// The next frame's detections (their `frame` field 0: the tracker numbers frames).
    pub fn frame(&mut self) -> Vec<Detection> {
        let mut out = Vec::new();
        for k in 0..self.objects.len() {
            let o = &mut self.objects[k];
            o.0 += o.2;
            o.1 += o.3;
            o.4 = o.4.saturating_sub(1);
            let (x, y, left) = (o.0, o.1, o.4);
            if left == 0 || !(0.0..600.0).contains(&x) || !(0.0..440.0).contains(&y) {
                self.objects[k] = self.spawn();
                continue;
            }
            if self.next() < 0.1 {
                continue;
            }
            out.push(Detection {
                frame: 0,
                bbox: BoxLTWH {
                    left: x + self.next() - 0.5,
                    top: y + self.next() - 0.5,
                    width: 30.0,
                    height: 20.0,
                },
                score: 0.6 + 0.4 * self.next() as f32,
                class: 4,
            });
        }
        out
    }
}
