//! Numbers and fields as text, for the CSV, Markdown and HTML outputs. Each writer states its
//! precision; what a non-finite value (or a missing one) is written as is the caller's choice
//! (`NaN` in data files, empty in tables meant for spreadsheets, `–` in the report).

/// `v` with `decimals` digits after the point; `missing` when `v` is not finite.
pub fn fixed(v: f64, decimals: usize, missing: &str) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        missing.to_string()
    }
}

/// Appends `v` with `decimals` (at most 9) digits after the point, exactly as `{v:.decimals$}`
/// writes it (the exact binary value rounded half to even), without going through the
/// formatter: `v = m·2ᵉ`, so `v·10ᵈ = m·10ᵈ·2ᵉ` is an exact `u128` shifted right by `−e` bits,
/// and the bits shifted out decide the rounding. Values of `|v| ≥ 2⁵²` and non-finite ones go
/// through `write!`.
pub(crate) fn push_fixed(s: &mut String, v: f64, decimals: u32) {
    use std::fmt::Write;
    debug_assert!(decimals <= 9);
    let bits = v.to_bits();
    let negative = bits >> 63 == 1;
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    // v = m · 2^e with m an integer
    let (m, e) = if exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp - 1075)
    };
    if exp == 0x7ff || e >= 0 || decimals > 9 {
        let d = decimals as usize;
        let _ = write!(s, "{v:.d$}");
        return;
    }
    let scale = 10u128.pow(decimals);
    let n = u128::from(m) * scale;
    let shift = (-e) as u32;
    let q = if shift >= 128 {
        // below 2^-75 · 10^-9 the value rounds to 0 (n < 2^73 < 2^(shift-1))
        0
    } else {
        let q = n >> shift;
        let r = n & ((1u128 << shift) - 1);
        let half = 1u128 << (shift - 1);
        if r > half || (r == half && q & 1 == 1) {
            q + 1
        } else {
            q
        }
    };
    if negative {
        s.push('-');
    }
    let (int, fr) = (q / scale, q % scale);
    // |v| < 2^52, so the integer part fits a u64 (and the fraction is below 10^9)
    push_uint(s, int as u64);
    if decimals > 0 {
        s.push('.');
        push_digits(s, fr as u64, decimals);
    }
}

/// Appends the decimal digits of `n`, exactly as `{n}` writes it.
pub(crate) fn push_uint(s: &mut String, n: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    let mut n = n;
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    // ASCII digits only
    s.push_str(std::str::from_utf8(&buf[i..]).unwrap_or_default());
}

/// Appends `n` as exactly `width` (at most 20) digits, zero-padded on the left (`n` must have
/// no more digits).
fn push_digits(s: &mut String, n: u64, width: u32) {
    let mut buf = [b'0'; 20];
    let width = (width as usize).min(buf.len());
    let mut n = n;
    for d in buf[..width].iter_mut().rev() {
        *d = b'0' + (n % 10) as u8;
        n /= 10;
    }
    s.push_str(std::str::from_utf8(&buf[..width]).unwrap_or_default());
}

/// Appends `v` in scientific notation with `decimals` (at most 9) digits after the point of the
/// mantissa, exactly as `{v:.decimals$e}` writes it (`1.234560e-5`: the exact binary value
/// rounded half to even to `decimals + 1` significant digits, the exponent without a sign when
/// not negative and without padding), without going through the formatter: with `d` the
/// decimal exponent of `|v| = m·2ᵉ`, `|v|·10^(decimals − d) = m·10^(decimals − d)·2ᵉ` is an
/// exact `u128` shifted right by `−e` bits. Zero, non-finite values and those whose scaled
/// value does not fit (`|v| ≥ 10^(decimals+1)`, or below about 1e-16) go through `write!`.
pub(crate) fn push_scientific(s: &mut String, v: f64, decimals: u32) {
    use std::fmt::Write;
    let bits = v.to_bits();
    let negative = bits >> 63 == 1;
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    let (m, e) = if exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp - 1075)
    };
    let fallback = |s: &mut String| {
        let d = decimals as usize;
        let _ = write!(s, "{v:.d$e}");
    };
    if exp == 0x7ff || m == 0 || e >= 0 || decimals > 9 {
        return fallback(s);
    }
    let p = decimals as i32;
    let lo = 10u128.pow(decimals);
    let hi = lo * 10;
    // the decimal exponent: estimated, then corrected by the truncated scaled value
    let mut d = v.abs().log10().floor() as i32;
    let shift = (-e) as u32;
    for _ in 0..3 {
        let t = p - d;
        // m < 2^53 and 10^t < 2^75 keep m·10^t below 2^128
        if !(0..=22).contains(&t) || shift >= 128 {
            return fallback(s);
        }
        let n = u128::from(m) * 10u128.pow(t as u32);
        let q = n >> shift;
        if q < lo {
            d -= 1;
            continue;
        }
        if q >= hi {
            d += 1;
            continue;
        }
        let r = n & ((1u128 << shift) - 1);
        let half = 1u128 << (shift - 1);
        let mut q = if r > half || (r == half && q & 1 == 1) {
            q + 1
        } else {
            q
        };
        if q == hi {
            q = lo;
            d += 1;
        }
        if negative {
            s.push('-');
        }
        push_uint(s, (q / lo) as u64);
        if decimals > 0 {
            s.push('.');
            push_digits(s, (q % lo) as u64, decimals);
        }
        s.push('e');
        if d < 0 {
            s.push('-');
        }
        push_uint(s, u64::from(d.unsigned_abs()));
        return;
    }
    fallback(s)
}

/// `v` in scientific notation with `decimals` digits after the point of the mantissa
/// (`decimals + 1` significant digits); `missing` when `v` is not finite.
#[cfg(test)]
pub fn scientific(v: f64, decimals: usize, missing: &str) -> String {
    if v.is_finite() {
        format!("{v:.decimals$e}")
    } else {
        missing.to_string()
    }
}

/// The shortest text that reads back as `v` (Rust's `Display`); `inf` / `-inf` for infinities
/// and empty for NaN.
pub fn shortest(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else if v.is_nan() {
        String::new()
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

/// `v` with `digits` significant digits ("NaN" when not finite).
pub fn significant(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "NaN".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Four significant digits for people to read: trailing zeros dropped, `1.234e-4` style below
/// 1e-3 and from 1e5 on.
pub(crate) fn sig4(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        return format!("{v:.3e}");
    }
    let d = (3 - v.abs().max(1e-300).log10().floor() as i32).max(0) as usize;
    let t = format!("{v:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// A CSV field (RFC 4180): quoted, with inner quotes doubled, when it holds a comma, a quote
/// or a line break; as it is otherwise.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`push_fixed`] writes what the formatter writes: random values over many magnitudes,
    /// halfway cases (dyadic values with more digits than kept), subnormals, zeros of both
    /// signs, and values that round up to the next integer.
    #[test]
    fn push_fixed_matches_the_formatter() {
        let mut rng = crate::rng::Rng::new(11);
        let mut values = vec![
            0.0,
            -0.0,
            1.0 / 128.0,
            -3.0 / 128.0,
            0.5,
            2.5,
            0.9999995,
            5e-324,
        ];
        values.extend(
            (1..2000).map(|k| k as f64 / 1024.0 / 1024.0 * if k % 2 == 0 { 1.0 } else { -1.0 }),
        );
        // exact ties: k/128 at 6 decimals, k/1024 at 9, k/2 at 0 (odd k)
        values.extend(
            (1..1000).flat_map(|k| [k as f64 / 128.0, -(k as f64) / 1024.0, k as f64 / 2.0]),
        );
        for _ in 0..200_000 {
            let mag = 10f64.powf(rng.uniform() * 24.0 - 14.0);
            values.push(if rng.uniform() < 0.5 { -mag } else { mag });
        }
        values.extend([
            1e15,
            -4.5e15,
            9.007_199_254_740_993e15,
            f64::NAN,
            f64::INFINITY,
        ]);
        for d in [0u32, 1, 3, 6, 9] {
            for &v in &values {
                let mut s = String::new();
                push_fixed(&mut s, v, d);
                let want = format!("{v:.*}", d as usize);
                assert_eq!(s, want, "{v:e} with {d} decimals");
            }
        }
    }

    /// [`push_scientific`] and [`push_uint`] write what the formatter writes: random values
    /// over many magnitudes (σ of strains and of displacements among them), powers of ten and
    /// the values just beside them, halfway cases, values that round up to the next power of
    /// ten, subnormals, zeros and non-finite values.
    #[test]
    fn push_scientific_matches_the_formatter() {
        let mut rng = crate::rng::Rng::new(12);
        let mut values = vec![
            0.0,
            -0.0,
            5e-324,
            1.0,
            0.5,
            2.5,
            9.9999995e-5,
            9.99999949e-5,
        ];
        for k in -30..30 {
            let p = 10f64.powi(k);
            values.extend([
                p,
                -p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits() - 1),
            ]);
        }
        // exact ties at few significant digits: k/2^j
        values.extend((1..3000).map(|k| k as f64 / 1024.0));
        values.extend((1..3000).map(|k| -(k as f64) / 64.0));
        for _ in 0..200_000 {
            let mag = 10f64.powf(rng.uniform() * 40.0 - 25.0);
            values.push(if rng.uniform() < 0.5 { -mag } else { mag });
        }
        values.extend([
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN_POSITIVE,
        ]);
        for d in [0u32, 1, 3, 6, 9] {
            for &v in &values {
                let mut s = String::new();
                push_scientific(&mut s, v, d);
                let want = format!("{v:.*e}", d as usize);
                assert_eq!(s, want, "{v:e} with {d} decimals");
            }
        }
        for n in [0u64, 1, 9, 10, 99, 100, 12345, u64::MAX, u64::MAX / 7] {
            let mut s = String::new();
            push_uint(&mut s, n);
            assert_eq!(s, n.to_string());
        }
    }

    #[test]
    fn formats() {
        assert_eq!(fixed(1.23456, 3, "NaN"), "1.235");
        assert_eq!(fixed(f64::NAN, 3, "NaN"), "NaN");
        assert_eq!(fixed(f64::INFINITY, 3, ""), "");
        assert_eq!(scientific(1.5e-5, 6, "NaN"), "1.500000e-5");
        assert_eq!(shortest(0.1), "0.1");
        assert_eq!(shortest(f64::NEG_INFINITY), "-inf");
        assert_eq!(shortest(f64::NAN), "");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
    }
}
