//! How well a detection's box fits its track's (the `appearance_fit` gate on VCIL's view slots).

use crate::geometry::Ltrb;

/// How well two boxes agree in size: the smaller area over the larger (1 for equal areas, and
/// when neither has any).
pub fn box_fit(a: &Ltrb, b: &Ltrb) -> f32 {
    let area = |q: &Ltrb| ((q[2] - q[0]) * (q[3] - q[1])).max(0.0);
    let (x, y) = (area(a), area(b));
    if x.max(y) > 0.0 {
        x.min(y) / x.max(y)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::box_fit;

    #[test]
    fn a_loose_box_fits_less_than_a_tight_one() {
        let object = [100.0, 100.0, 110.0, 120.0];
        assert_eq!(box_fit(&object, &object), 1.0);
        // 13% taller and 10% wider on each side (a weak detector's loose box): about 0.8.
        let loose = [99.5, 98.7, 110.5, 121.3];
        let f = box_fit(&object, &loose);
        assert!((f - 0.805).abs() < 0.01, "{f}");
        assert_eq!(box_fit(&loose, &object), f, "symmetric");
        // The upper half (a part): 0.5.
        assert_eq!(box_fit(&object, &[100.0, 100.0, 110.0, 110.0]), 0.5);
        assert_eq!(box_fit(&[0.0; 4], &[0.0; 4]), 1.0);
    }
}
