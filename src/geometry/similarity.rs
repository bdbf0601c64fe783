//! A least-squares similarity (scale, rotation, translation) between point sets, robust to a
//! few outliers: the stand-in when a key-frame homography estimate fails.

use super::dlt::Point;
use super::Homography;

/// Least-squares similarity mapping `src` onto `dst`, with two rounds of outlier removal
/// (residuals above three times the median, at least 2 px, are dropped). `None` with fewer than
/// three points or when the points coincide.
pub fn fit_similarity(src: &[Point], dst: &[Point]) -> Option<Homography> {
    let mut idx: Vec<usize> = (0..src.len()).collect();
    let mut h = None;
    for _ in 0..3 {
        if idx.len() < 3 {
            return h;
        }
        let n = idx.len() as f64;
        let (mut sx, mut sy, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
        for &i in &idx {
            sx += src[i].0 / n;
            sy += src[i].1 / n;
            dx += dst[i].0 / n;
            dy += dst[i].1 / n;
        }
        let (mut a, mut b, mut den) = (0.0, 0.0, 0.0);
        for &i in &idx {
            let (px, py) = (src[i].0 - sx, src[i].1 - sy);
            let (qx, qy) = (dst[i].0 - dx, dst[i].1 - dy);
            a += px * qx + py * qy;
            b += px * qy - py * qx;
            den += px * px + py * py;
        }
        if den <= 1e-9 {
            return h;
        }
        let (a, b) = (a / den, b / den);
        let m = Homography::from_row_major(&[
            a,
            -b,
            dx - a * sx + b * sy,
            b,
            a,
            dy - b * sx - a * sy,
            0.0,
            0.0,
            1.0,
        ]);
        let mut res: Vec<(f64, usize)> = idx
            .iter()
            .map(|&i| {
                let p = m.apply(src[i].0, src[i].1).unwrap_or((f64::MAX, f64::MAX));
                (
                    ((p.0 - dst[i].0).powi(2) + (p.1 - dst[i].1).powi(2)).sqrt(),
                    i,
                )
            })
            .collect();
        res.sort_by(|x, y| x.0.total_cmp(&y.0));
        let cut = (3.0 * res[res.len() / 2].0).max(2.0);
        idx = res.iter().filter(|r| r.0 <= cut).map(|r| r.1).collect();
        h = Some(m);
    }
    h
}
