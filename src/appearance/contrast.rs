//! How bright a frame's picture is and how much it varies (`track.appearance_min_contrast`,
//! `features.faint_darker_than`): a dark or flat frame (night, open water) describes noise, not
//! objects, to the appearance descriptor, and its corners are faint to FAST.

/// The mean and the standard deviation of a packed RGBA frame's luminance (BT.601, 0-255) over
/// every fourth pixel of every fourth row; (0, 0) for an empty frame. The spread is
/// `appearance_min_contrast`'s measure, the mean `features.faint_darker_than`'s.
pub fn luminance_stats(rgba: &[u32], w: usize, h: usize) -> (f64, f64) {
    let (mut n, mut sum, mut sum2) = (0u64, 0.0f64, 0.0f64);
    for y in (0..h).step_by(4) {
        for x in (0..w).step_by(4) {
            let Some(&p) = rgba.get(y * w + x) else {
                continue;
            };
            let [r, g, b, _] = p.to_le_bytes();
            let l = 0.299 * r as f64 + 0.587 * g as f64 + 0.114 * b as f64;
            n += 1;
            sum += l;
            sum2 += l * l;
        }
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = sum / n as f64;
    (mean, (sum2 / n as f64 - mean * mean).max(0.0).sqrt())
}

/// The standard deviation of [`luminance_stats`] (`appearance_min_contrast`).
pub fn luminance_spread(rgba: &[u32], w: usize, h: usize) -> f64 {
    luminance_stats(rgba, w, h).1
}

#[cfg(test)]
mod tests {
    use super::{luminance_spread, luminance_stats};

    #[test]
    fn the_spread_of_flat_and_two_tone_frames() {
        let grey = u32::from_le_bytes([90, 90, 90, 255]);
        assert_eq!(luminance_stats(&[grey; 64 * 32], 64, 32), (90.0, 0.0));
        // Black and white in alternating blocks of four columns: every sampled pixel is one
        // or the other, half each, so the spread is half the range.
        let white = u32::from_le_bytes([255, 255, 255, 255]);
        let black = u32::from_le_bytes([0, 0, 0, 255]);
        let frame: Vec<u32> = (0..64 * 32)
            .map(|i| if (i % 64) / 4 % 2 == 0 { black } else { white })
            .collect();
        let (mean, spread) = luminance_stats(&frame, 64, 32);
        assert!((mean - 127.5).abs() < 1e-9 && (spread - 127.5).abs() < 1e-9);
        assert_eq!(luminance_spread(&frame, 64, 32), spread);
        assert_eq!(luminance_spread(&[], 0, 0), 0.0);
        // A frame shorter than its size says (a caller's mistake) reads what is there.
        assert_eq!(luminance_spread(&[grey; 10], 64, 32), 0.0);
    }
}
