//! The voltage or field of a frame read from its file name.
//!
//! `0.80kV` (kV), `V800` or `1600V` (volts), `E16.0` (MV/m); case-insensitive. An image
//! extension ([`IMAGE_EXTENSIONS`]) is dropped first, and the first number with a unit wins.

use super::capture::IMAGE_EXTENSIONS;

/// Voltage (kV) or field (MV/m) read from a file name: `0.80kV` → 0.80 kV, `V800` and `1600V`
/// → volts, `E16.0` → 16.0 MV/m (case-insensitive; the letter must not follow another letter,
/// and a unit must not be followed by a letter). Returns `(voltage_kv, field_mv_per_m)` with
/// one of them set, or `None`.
pub fn parse_field_from_name(name: &str) -> Option<(Option<f64>, Option<f64>)> {
    let stem = match name.rfind('.') {
        Some(i) if IMAGE_EXTENSIONS.contains(&name[i + 1..].to_ascii_lowercase().as_str()) => {
            &name[..i]
        }
        _ => name,
    };
    let b = stem.as_bytes();
    let lower: Vec<u8> = b.iter().map(|c| c.to_ascii_lowercase()).collect();
    let is_letter = |i: usize| lower.get(i).is_some_and(|c| c.is_ascii_alphabetic());
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        let mut end = i;
        while end > start && b[end - 1] == b'.' {
            end -= 1;
        }
        let Ok(v) = stem[start..end].parse::<f64>() else {
            continue;
        };
        // suffix units
        if lower[end..].starts_with(b"kv") && !is_letter(end + 2) {
            return Some((Some(v), None));
        }
        if lower.get(end) == Some(&b'v') && !is_letter(end + 1) && end == i {
            return Some((Some(v / 1000.0), None));
        }
        // prefix letters
        if start > 0 && !(start >= 2 && is_letter(start - 2)) {
            match lower[start - 1] {
                b'v' => return Some((Some(v / 1000.0), None)),
                b'e' => return Some((None, Some(v))),
                _ => {}
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_give_voltage_or_field() {
        assert_eq!(
            parse_field_from_name("f_0.80kV.tif"),
            Some((Some(0.8), None))
        );
        assert_eq!(
            parse_field_from_name("dea3_V800.png"),
            Some((Some(0.8), None))
        );
        assert_eq!(
            parse_field_from_name("side-1600V.tif"),
            Some((Some(1.6), None))
        );
        assert_eq!(
            parse_field_from_name("run2_E16.0.tif"),
            Some((None, Some(16.0)))
        );
        assert_eq!(parse_field_from_name("img_0001.tif"), None);
        assert_eq!(
            parse_field_from_name("FRONT_2.24KV.TIF"),
            Some((Some(2.24), None))
        );
    }
}
