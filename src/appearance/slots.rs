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

/// [`cosine`] of `d` with each of up to four slots' descriptors, into `out`: the four sums run
/// side by side (each in `cosine`'s order, so the same values), which hides the latency of a
/// single sum's chain of additions.
fn cosines4(slots: &[Slot], d: &[f32], out: &mut [f32]) {
    let n = slots.len().min(4);
    // Slots of other lengths than `d` (never made by the tracker) take the plain path.
    if n < 4 || slots[..n].iter().any(|s| s.descriptor.len() != d.len()) {
        for (o, s) in out.iter_mut().zip(&slots[..n]) {
            *o = cosine(&s.descriptor, d);
        }
        return;
    }
    let len = d.len();
    let a: [&[f32]; 4] = std::array::from_fn(|k| &slots[k].descriptor[..len]);
    let (mut dot, mut na) = ([0f32; 4], [0f32; 4]);
    let mut nb = 0f32;
    for i in 0..len {
        let y = d[i];
        for k in 0..4 {
            let x = a[k][i];
            dot[k] += x * y;
            na[k] += x * x;
        }
        nb += y * y;
    }
    for k in 0..4 {
        out[k] = if na[k] > 0.0 && nb > 0.0 {
            dot[k] / (na[k].sqrt() * nb.sqrt())
        } else {
            0.0
        };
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

/// Softmax-attention average of the similarities `sims` at `temperature` (`w`: scratch of the
/// same length).
fn attention(sims: &[f32], w: &mut [f32], temperature: f32) -> f32 {
    let m = sims.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    for (a, s) in w.iter_mut().zip(sims) {
        *a = ((s - m) / temperature).exp();
    }
    let z: f32 = w.iter().sum();
    sims.iter().zip(w.iter()).map(|(s, a)| s * a / z).sum()
}

impl ViewSlots {
    /// Attention-weighted similarity of `d` to the track's views; `None` without any view.
    pub fn similarity(&self, d: &[f32], cfg: &SlotConfig) -> Option<f32> {
        if self.slots.is_empty() {
            return None;
        }
        // Called for every candidate pair of a crowd: the usual few slots on the stack, their
        // cosines four at a time (independent sums, each in `cosine`'s order: the same bits).
        const ON_STACK: usize = 16;
        let n = self.slots.len();
        // One scratch for the cosines and their weights: on the stack for up to 16 slots.
        let (mut stack, mut heap) = ([0f32; 2 * ON_STACK], Vec::new());
        let scratch: &mut [f32] = if n > ON_STACK {
            heap.resize(2 * n, 0.0);
            &mut heap
        } else {
            &mut stack[..2 * n]
        };
        let (sims, w) = scratch.split_at_mut(n);
        for (chunk, out) in self.slots.chunks(4).zip(sims.chunks_mut(4)) {
            cosines4(chunk, d, out);
        }
        Some(attention(sims, w, cfg.temperature))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The similarity as it was written first (a cosine per slot, then the attention): what
    /// the stack arrays and the four-at-a-time cosines must equal bit for bit.
    fn reference(slots: &ViewSlots, d: &[f32], cfg: &SlotConfig) -> Option<f32> {
        if slots.slots.is_empty() {
            return None;
        }
        let sims: Vec<f32> = slots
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

    #[test]
    fn similarity_equals_the_reference_bit_for_bit() {
        let mut state = 0x0123_4567_89ab_cdefu64 ^ std::process::id() as u64;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let cfg = SlotConfig::default();
        for n in 0..=20 {
            for _ in 0..20 {
                let slots = ViewSlots {
                    slots: (0..n)
                        .map(|_| Slot {
                            descriptor: (0..56).map(|_| rnd() - 0.3).collect(),
                            view: (0.0, 0.0),
                            uses: 1,
                        })
                        .collect(),
                };
                let d: Vec<f32> = (0..56).map(|_| rnd()).collect();
                let (got, want) = (slots.similarity(&d, &cfg), reference(&slots, &d, &cfg));
                assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{n} slots");
                assert_eq!(got.is_some(), n > 0);
            }
        }
        // A zero descriptor: cosine 0 on both paths.
        let one = ViewSlots {
            slots: vec![
                Slot {
                    descriptor: vec![0.0; 56],
                    view: (0.0, 0.0),
                    uses: 1,
                };
                5
            ],
        };
        let d = vec![0.5; 56];
        assert_eq!(
            one.similarity(&d, &cfg).map(f32::to_bits),
            reference(&one, &d, &cfg).map(f32::to_bits)
        );
    }
}
