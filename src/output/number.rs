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

/// `v` in scientific notation with `decimals` digits after the point of the mantissa
/// (`decimals + 1` significant digits); `missing` when `v` is not finite.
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

/// A CSV field (RFC 4180): quoted, with inner quotes doubled, when it holds a comma, a quote
/// or a line break; as it is otherwise.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
