//! Axis-aligned boxes in the two forms HomView uses — left, top, width, height in f64 pixels
//! ([`BoxLTWH`], the file formats) and left, top, right, bottom in f32 ([`Ltrb`], the GPU
//! kernels) — and the one way a box goes through a homography ([`project_bounds`]).

use super::Homography;

/// An axis-aligned box in pixels: left, top, width, height.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BoxLTWH {
    /// Left edge, pixels.
    pub left: f64,
    /// Top edge, pixels.
    pub top: f64,
    /// Width, pixels.
    pub width: f64,
    /// Height, pixels.
    pub height: f64,
}

impl BoxLTWH {
    /// Right edge.
    pub fn right(&self) -> f64 {
        self.left + self.width
    }
    /// Bottom edge.
    pub fn bottom(&self) -> f64 {
        self.top + self.height
    }
    /// Area; zero for negative sizes.
    pub fn area(&self) -> f64 {
        self.width.max(0.0) * self.height.max(0.0)
    }
    /// Intersection over union with `o` (0 when both are empty).
    pub fn iou(&self, o: &BoxLTWH) -> f64 {
        let iw = (self.right().min(o.right()) - self.left.max(o.left)).max(0.0);
        let ih = (self.bottom().min(o.bottom()) - self.top.max(o.top)).max(0.0);
        let inter = iw * ih;
        let union = self.area() + o.area() - inter;
        if union > 0.0 {
            inter / union
        } else {
            0.0
        }
    }

    /// The same box as left, top, right, bottom in f32.
    pub fn to_ltrb(&self) -> Ltrb {
        [
            self.left as f32,
            self.top as f32,
            (self.left + self.width) as f32,
            (self.top + self.height) as f32,
        ]
    }

    /// A box from f32 left, top, right, bottom.
    pub fn from_ltrb(b: &Ltrb) -> Self {
        Self {
            left: b[0] as f64,
            top: b[1] as f64,
            width: (b[2] - b[0]) as f64,
            height: (b[3] - b[1]) as f64,
        }
    }
}

/// A box as left, top, right, bottom (f32 pixels), the layout of the GPU kernels.
pub type Ltrb = [f32; 4];

/// The axis-aligned bounds (min x, min y, max x, max y) of points.
pub fn bounds_of(points: impl Iterator<Item = (f64, f64)> + Clone) -> [f64; 4] {
    let xs = points.clone().map(|p| p.0);
    let ys = points.map(|p| p.1);
    [
        xs.clone().fold(f64::INFINITY, f64::min),
        ys.clone().fold(f64::INFINITY, f64::min),
        xs.fold(f64::NEG_INFINITY, f64::max),
        ys.fold(f64::NEG_INFINITY, f64::max),
    ]
}

/// The bounds of box `[left, top, right, bottom]` after its four corners go through `h`;
/// `None` when a corner goes behind the horizon or the bounds are not finite.
pub fn project_bounds(h: &Homography, b: [f64; 4]) -> Option<[f64; 4]> {
    let mut corners = [(0f64, 0f64); 4];
    for (k, (x, y)) in [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])]
        .into_iter()
        .enumerate()
    {
        corners[k] = h.apply(x, y)?;
    }
    let r = bounds_of(corners.into_iter());
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// [`project_bounds`] for an f32 box; `None` also when the result overflows f32.
pub fn project_ltrb(h: &Homography, b: &Ltrb) -> Option<Ltrb> {
    let r = project_bounds(h, b.map(f64::from))?.map(|v| v as f32);
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// [`project_bounds`] for a [`BoxLTWH`], as f64 left, top, right, bottom.
pub fn project_ltwh(h: &Homography, b: &BoxLTWH) -> Option<[f64; 4]> {
    project_bounds(h, [b.left, b.top, b.right(), b.bottom()])
}

/// Box `b` clipped to a `image` = (width, height) frame, as detectors clip their boxes; `b`
/// itself when nothing of it is inside.
pub fn clipped(b: &Ltrb, image: (f32, f32)) -> Ltrb {
    let c = [
        b[0].max(0.0),
        b[1].max(0.0),
        b[2].min(image.0),
        b[3].min(image.1),
    ];
    if c[2] > c[0] && c[3] > c[1] {
        c
    } else {
        *b
    }
}
