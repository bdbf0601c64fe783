//! Numbers of results files written with two decimals, trailing zeros dropped (`12.5`, `3`,
//! `0.07`), exactly as `format!("{x:.2}")` trimmed writes them but without its general
//! machinery: a run without frames spent 7% of its time formatting its rows.

/// Appends `x` with at most two decimals and no trailing zeros (`-0` written `0`): the digits of
/// `format!("{x:.2}")` (the binary value rounded exactly, a tie to even), trimmed.
pub fn push_two_decimals(out: &mut String, x: f64) {
    use std::fmt::Write;
    match hundredths(x) {
        Some((negative, n)) => {
            let (whole, frac) = (n / 100, (n % 100) as u8);
            if negative && n != 0 {
                out.push('-');
            }
            let _ = write!(out, "{whole}");
            if frac != 0 {
                out.push('.');
                out.push((b'0' + frac / 10) as char);
                if frac % 10 != 0 {
                    out.push((b'0' + frac % 10) as char);
                }
            }
        }
        None => out.push_str(&reference(x)),
    }
}

/// `|x| * 100` rounded to the nearest integer exactly (a tie to even) and the sign; `None` for
/// what the fast path does not take (not finite, or 10^15 and more).
fn hundredths(x: f64) -> Option<(bool, u64)> {
    if !x.is_finite() || x.abs() >= 1e15 {
        return None;
    }
    let bits = x.to_bits();
    let negative = bits >> 63 == 1;
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1 << 52) - 1);
    // x = m * 2^e exactly.
    let (m, e) = match exp {
        0 => (frac, -1074),
        _ => (frac | 1 << 52, exp - 1075),
    };
    let num = m as u128 * 100;
    let n = if e >= 0 {
        num << e
    } else {
        let k = (-e) as u32;
        if k >= 127 {
            // Below 2^-70: hundredths round to 0.
            0
        } else {
            let q = num >> k;
            let r = num & ((1u128 << k) - 1);
            let half = 1u128 << (k - 1);
            q + u128::from(r > half || (r == half && q & 1 == 1))
        }
    };
    Some((negative, n as u64))
}

/// The general path (and the definition the fast one is tested against).
fn reference(x: f64) -> String {
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn fast(x: f64) -> String {
        let mut s = String::new();
        push_two_decimals(&mut s, x);
        s
    }

    #[test]
    fn every_kind_of_number_is_written_as_format_writes_it() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4707);
        let mut checked = 0;
        let mut check = |x: f64| {
            assert_eq!(fast(x), reference(x), "{x:e} ({:#x})", x.to_bits());
            checked += 1;
        };
        // Exact ties (multiples of 1/8 end in 5 at the third decimal), their neighbours, and
        // the values that print as whole numbers, signs both ways.
        for k in -20_000i64..20_000 {
            let x = k as f64 / 8.0;
            for y in [
                x,
                f64::from_bits(x.to_bits() + 1),
                f64::from_bits(x.to_bits().wrapping_sub(1)),
            ] {
                check(y);
                check(-y);
            }
        }
        // Box coordinates and scores as a tracker writes them, and wide and tiny magnitudes.
        for _ in 0..300_000 {
            check(rng.random_range(-2000.0..4000.0));
            check(rng.random_range(0.0..1.0f32) as f64);
            check(rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-30..15)));
            check(f64::from_bits(rng.random::<u64>()));
        }
        for x in [
            0.0,
            -0.0,
            0.005,
            -0.005,
            0.015,
            1e15,
            -1e15,
            9.99e14,
            1e300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.994999,
            0.995,
            99.995,
            1.0 / 3.0,
        ] {
            check(x);
        }
        assert!(checked > 1_000_000);
    }
}
