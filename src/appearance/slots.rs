//! View slots: each track keeps a few descriptors seen under different views (keyed by the
//! rotation and scale of the camera when they were seen). A new descriptor attends over the
//! slots (softmax of cosine similarity over a temperature); the track-to-detection similarity is
//! the attention-weighted similarity. The slot of the nearest view is updated by a moving average
//! when the descriptor is similar enough, else a new view takes a slot (the least used goes).

/// One view of a track: a descriptor and the camera's view when it was seen.
#[derive(Clone, Debug, PartialEq)]
pub struct Slot {
    /// The (moving-average) descriptor, L2-normalized.
    pub descriptor: Vec<f32>,
    /// Camera rotation (radians) and zoom (log scale) when this view was seen.
    pub view: (f32, f32),
    /// How often the slot was matched or updated (the least used is replaced first).
    pub uses: u32,
}

/// Settings of the view slots.
#[derive(Clone, Debug, PartialEq)]
pub struct SlotConfig {
    /// Slots per track.
    pub slots: usize,
    /// Softmax temperature of the attention over slots.
    pub temperature: f32,
    /// Moving-average weight of a new descriptor in its slot.
    pub momentum: f32,
    /// A descriptor at least this similar to the nearest view's slot updates it.
    pub same_view_similarity: f32,
    /// Views closer than this (radians of rotation, or log-scale units) are the same view.
    pub view_radius: f32,
}

impl Default for SlotConfig {
    fn default() -> Self {
        Self {
            slots: 4,
            temperature: 0.1,
            momentum: 0.2,
            same_view_similarity: 0.7,
            view_radius: 0.35,
        }
    }
}

/// Cosine similarity; 0 when either vector is zero.
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let (mut d, mut na, mut nb) = (0f32, 0f32, 0f32);
    for (x, y) in a.iter().zip(b) {
        d += x * y;
        na += x * x;
        nb += y * y;
    }
    if na > 0.0 && nb > 0.0 {
        d / (na.sqrt() * nb.sqrt())
    } else {
        0.0
    }
}

fn normalize(v: &mut [f32]) {
    let n: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 {
        for x in v.iter_mut() {
            *x /= n;
        }
    }
}

/// A track's view slots.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewSlots {
    /// The slots, at most `SlotConfig::slots`.
    pub slots: Vec<Slot>,
}

impl ViewSlots {
    /// Attention-weighted similarity of `d` to the track's views; `None` without any view.
    pub fn similarity(&self, d: &[f32], cfg: &SlotConfig) -> Option<f32> {
        if self.slots.is_empty() {
            return None;
        }
        let sims: Vec<f32> = self
            .slots
            .iter()
            .map(|s| cosine(&s.descriptor, d))
            .collect();
        let m = sims.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        let w: Vec<f32> = sims
            .iter()
            .map(|s| ((s - m) / cfg.temperature).exp())
            .collect();
        let z: f32 = w.iter().sum();
        Some(sims.iter().zip(&w).map(|(s, a)| s * a / z).sum())
    }

    /// Adds a descriptor seen under `view`.
    pub fn update(&mut self, d: &[f32], view: (f32, f32), cfg: &SlotConfig) {
        let dist = |v: (f32, f32)| {
            let mut dr = (v.0 - view.0).abs() % std::f32::consts::TAU;
            if dr > std::f32::consts::PI {
                dr = std::f32::consts::TAU - dr;
            }
            dr.max((v.1 - view.1).abs())
        };
        let nearest = self
            .slots
            .iter()
            .enumerate()
            .min_by(|a, b| dist(a.1.view).total_cmp(&dist(b.1.view)))
            .map(|(i, _)| i);
        if let Some(i) = nearest {
            let s = &mut self.slots[i];
            if dist(s.view) <= cfg.view_radius
                && cosine(&s.descriptor, d) >= cfg.same_view_similarity
            {
                for (x, y) in s.descriptor.iter_mut().zip(d) {
                    *x = (1.0 - cfg.momentum) * *x + cfg.momentum * y;
                }
                normalize(&mut s.descriptor);
                s.uses += 1;
                return;
            }
        }
        let slot = Slot {
            descriptor: d.to_vec(),
            view,
            uses: 1,
        };
        if self.slots.len() < cfg.slots {
            self.slots.push(slot);
        } else if let Some((i, _)) = self.slots.iter().enumerate().min_by_key(|(_, s)| s.uses) {
            self.slots[i] = slot;
        }
    }
}
