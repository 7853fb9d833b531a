//! The voltage or field of a frame read from its file name.
//!
//! An image extension ([`IMAGE_EXTENSIONS`]) is dropped first; letters are case-insensitive.
//! A *number* is digits with at most one decimal separator between digits: a point, a comma
//! (`1,60`) or the letter `p` (`2p24`). A number is read as
//!
//! | form | examples | value |
//! |---|---|---|
//! | number, unit `kV` | `0.80kV`, `1,60kV`, `2p24kV`, `2.24 kV`, `2.24=kV` | kV |
//! | number, unit `V` | `1600V`, `800 V` | V (÷ 1000 to kV) |
//! | number, unit `MV/m` written `MVm`, `MV_m` or `MVperm` | `16MVm`, `16 MV_m` | MV/m |
//! | key `V`, number | `V800`, `V=800`, `V 800` | V |
//! | key `kV`, number | `kV1.6`, `kV=1.6` | kV |
//! | key `E`, number | `E16.0`, `E=16` | MV/m |
//!
//! One space or `=` may stand between the number and its unit or key. A unit must not be
//! followed by a letter and a key must not follow a letter (`dev800` is no voltage). The name is
//! refused — no value, and the reason — when a number with a unit or key
//! - is a whole number that follows digits joined to it by `-` or `_` (`2-24kV`, `3_5kV`: 2.24
//!   and 3.5, or 24 and 5?; `img_001_0.80kV` is read, its number has its own decimal point), or
//! - disagrees with another one in the same name (`0.8kV_1600V`).
//!
//! Numbers without a unit or key (`img_0001`) are ignored. A refusal names the joined word
//! (`'0' follows digits joined by '_' (act1_0)`), and [`decimal_rename`] gives the name that
//! reads (`act1_0.0kV.tif`), for the error that suggests the fix.

/// File extensions treated as frames.
pub const IMAGE_EXTENSIONS: [&str; 9] = [
    "tif", "tiff", "png", "pgm", "ppm", "pnm", "bmp", "jpg", "jpeg",
];

/// What a file name says about the frame's load.
#[derive(Clone, Debug, PartialEq)]
pub enum NameReading {
    /// No number with a unit or key.
    Nothing,
    /// A voltage (kV).
    Voltage(f64),
    /// A nominal field (MV/m).
    Field(f64),
    /// The name holds a voltage or field that cannot be read unambiguously; the reason.
    Refused(String),
}

/// The units after a number, lower case, longest first: `true` for a field (MV/m), and the
/// divisor to kV (or to MV/m).
const UNITS: [(&str, bool, f64); 5] = [
    ("mvperm", true, 1.0),
    ("mv_m", true, 1.0),
    ("mvm", true, 1.0),
    ("kv", false, 1.0),
    ("v", false, 1000.0),
];
/// The keys before a number, as [`UNITS`].
const KEYS: [(&str, bool, f64); 3] = [("kv", false, 1.0), ("v", false, 1000.0), ("e", true, 1.0)];

/// Reads a file name ([`NameReading`]; the grammar is in the module docs).
pub fn read_file_name(name: &str) -> NameReading {
    let stem = match name.rfind('.') {
        Some(i) if IMAGE_EXTENSIONS.contains(&name[i + 1..].to_ascii_lowercase().as_str()) => {
            &name[..i]
        }
        _ => name,
    };
    let s: Vec<u8> = stem.bytes().map(|c| c.to_ascii_lowercase()).collect();
    let letter = |i: usize| s.get(i).is_some_and(|c| c.is_ascii_alphabetic());
    let digit = |i: usize| s.get(i).is_some_and(|c| c.is_ascii_digit());
    let mut found: Vec<(bool, f64, String)> = Vec::new();
    let mut i = 0;
    while i < s.len() {
        if !digit(i) {
            i += 1;
            continue;
        }
        // the number: digits, at most one separator between digits
        let start = i;
        while digit(i) {
            i += 1;
        }
        let decimal = matches!(s.get(i), Some(b'.' | b',' | b'p')) && digit(i + 1);
        if decimal {
            i += 1;
            while digit(i) {
                i += 1;
            }
        }
        let end = i;
        let text: String = stem[start..end]
            .chars()
            .map(|c| {
                if c == ',' || c == 'p' || c == 'P' {
                    '.'
                } else {
                    c
                }
            })
            .collect();
        let Ok(v) = text.parse::<f64>() else {
            continue;
        };
        let gap = |k: usize| matches!(s.get(k), Some(b' ' | b'='));
        // unit after the number (optionally after one space or `=`)
        let after = if gap(end) { end + 1 } else { end };
        let unit = UNITS.iter().find(|(u, _, _)| {
            s[after.min(s.len())..].starts_with(u.as_bytes()) && !letter(after + u.len())
        });
        // key before the number (optionally before one space or `=`)
        let before = if start > 0 && gap(start - 1) {
            start - 1
        } else {
            start
        };
        let key = KEYS.iter().find(|(k, _, _)| {
            before >= k.len()
                && s[before - k.len()..before] == *k.as_bytes()
                && !(before > k.len() && letter(before - k.len() - 1))
        });
        let Some(&(_, is_field, divisor)) = unit.or(key) else {
            continue;
        };
        let form = &stem[start..end];
        if !decimal && start >= 2 && matches!(s[start - 1], b'-' | b'_') && digit(start - 2) {
            // the word the number is joined to: back over letters and digits
            let mut w = start - 1;
            while w > 0 && s[w - 1].is_ascii_alphanumeric() {
                w -= 1;
            }
            return NameReading::Refused(format!(
                "'{form}' follows digits joined by '{}' ({}): one number or two?",
                s[start - 1] as char,
                &stem[w..end]
            ));
        }
        found.push((is_field, v / divisor, form.to_string()));
        if let Some(u) = unit {
            i = after + u.0.len();
        }
    }
    match found.as_slice() {
        [] => NameReading::Nothing,
        [(f, v, _), rest @ ..] => {
            if let Some((_, _, other)) = rest.iter().find(|(g, w, _)| g != f || w != v) {
                return NameReading::Refused(format!(
                    "two different values ('{}' and '{other}')",
                    found[0].2
                ));
            }
            if *f {
                NameReading::Field(*v)
            } else {
                NameReading::Voltage(*v)
            }
        }
    }
}

/// A name [`read_file_name`] refuses because a whole number is joined to digits before it,
/// renamed so that it reads: the number written with a decimal point (`act1_0kV.tif` →
/// `act1_0.0kV.tif`), and what the new name reads as; `None` for other names.
pub fn decimal_rename(name: &str) -> Option<(String, NameReading)> {
    if !matches!(read_file_name(name), NameReading::Refused(_)) {
        return None;
    }
    let b = name.as_bytes();
    // the first whole number right after `<digit>-` or `<digit>_` whose insertion of `.0` reads
    for i in 2..b.len() {
        if !(b[i].is_ascii_digit() && matches!(b[i - 1], b'-' | b'_') && b[i - 2].is_ascii_digit())
        {
            continue;
        }
        let mut end = i;
        while end < b.len() && b[end].is_ascii_digit() {
            end += 1;
        }
        let renamed = format!("{}.0{}", &name[..end], &name[end..]);
        match read_file_name(&renamed) {
            r @ (NameReading::Voltage(_) | NameReading::Field(_)) => return Some((renamed, r)),
            _ => continue,
        }
    }
    None
}

/// Voltage (kV) or field (MV/m) of a file name as `(voltage_kv, field_mv_per_m)` with one of
/// them set, or `None` when the name holds none or is refused ([`read_file_name`]).
pub fn parse_field_from_name(name: &str) -> Option<(Option<f64>, Option<f64>)> {
    match read_file_name(name) {
        NameReading::Voltage(kv) => Some((Some(kv), None)),
        NameReading::Field(e) => Some((None, Some(e))),
        NameReading::Nothing | NameReading::Refused(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use NameReading::*;

    #[test]
    fn every_form_reads_or_is_refused() {
        let cases: [(&str, NameReading); 36] = [
            ("f_0.80kV.tif", Voltage(0.8)),
            ("dea3_V800.png", Voltage(0.8)),
            ("side-1600V.tif", Voltage(1.6)),
            ("run2_E16.0.tif", Field(16.0)),
            ("img_0001.tif", Nothing),
            ("FRONT_2.24KV.TIF", Voltage(2.24)),
            // the table
            ("act_1,60kV.tif", Voltage(1.6)),
            ("side_0,8kV.tif", Voltage(0.8)),
            ("a_2p24kV.tif", Voltage(2.24)),
            ("act_2.24 kV.tif", Voltage(2.24)),
            ("ref 0 kV.tif", Voltage(0.0)),
            ("b_800 V.tif", Voltage(0.8)),
            ("c_V=800.tif", Voltage(0.8)),
            ("h_E=16.tif", Field(16.0)),
            // further forms
            ("x_16MVm.tif", Field(16.0)),
            ("x_16 MV_m.png", Field(16.0)),
            ("x_22.4MVperm.tif", Field(22.4)),
            ("x_kV=1.6.tif", Voltage(1.6)),
            ("x_kV1.6.tif", Voltage(1.6)),
            ("x_V 800.tif", Voltage(0.8)),
            ("x_E 12,5.tif", Field(12.5)),
            ("0.00kV.tif", Voltage(0.0)),
            ("1600v", Voltage(1.6)),
            ("front_0.80kV_repeat.tif", Voltage(0.8)),
            ("frame_0.8kV_800V.tif", Voltage(0.8)),
            ("img_001_0.80kV.tif", Voltage(0.8)),
            ("run-3-0,8kV.tif", Voltage(0.8)),
            // no value
            ("dev800.tif", Nothing),
            ("a_800vx.tif", Nothing),
            ("speckle_3p.tif", Nothing),
            ("1.2.3.tif", Nothing),
            // refused
            ("e_2-24kV.tif", Refused(String::new())),
            ("e_3_5kV.tif", Refused(String::new())),
            ("a_0.8kV_1.6kV.tif", Refused(String::new())),
            ("a_0.8kV_E16.tif", Refused(String::new())),
            ("t_2024-1600V.tif", Refused(String::new())),
        ];
        for (name, want) in cases {
            let got = read_file_name(name);
            match (&want, &got) {
                (Refused(_), Refused(why)) => assert!(!why.is_empty(), "{name}"),
                (Voltage(a), Voltage(b)) | (Field(a), Field(b)) => {
                    assert!((a - b).abs() < 1e-12, "{name}: {got:?}")
                }
                _ => assert_eq!(got, want, "{name}"),
            }
        }
        assert_eq!(
            parse_field_from_name("a_2p24kV.tif"),
            Some((Some(2.24), None))
        );
        assert_eq!(parse_field_from_name("e_2-24kV.tif"), None);
        // the refusal names the joined word, and the rename that reads
        match read_file_name("act1_0kV.tif") {
            Refused(why) => assert_eq!(
                why,
                "'0' follows digits joined by '_' (act1_0): one number or two?"
            ),
            r => panic!("{r:?}"),
        }
        assert_eq!(
            decimal_rename("act1_0kV.tif"),
            Some(("act1_0.0kV.tif".to_string(), Voltage(0.0)))
        );
        assert_eq!(
            decimal_rename("e_2-24kV.tif"),
            Some(("e_2-24.0kV.tif".to_string(), Voltage(24.0)))
        );
        assert_eq!(decimal_rename("a_0.8kV_1.6kV.tif"), None);
        assert_eq!(decimal_rename("front_0.8kV.tif"), None);
    }

    /// Random values written in every accepted form read back exactly: the number as the
    /// standard parser reads its point-separated text, times the unit's factor.
    #[test]
    fn random_values_in_every_form_read_back_exactly() {
        let mut rng = Rng::new(0x4E41_4D45);
        for _ in 0..2000 {
            let int = rng.next_u64() % 5000;
            let decimals = (rng.next_u64() % 4) as usize;
            let frac: String = (0..decimals)
                .map(|_| char::from(b'0' + (rng.next_u64() % 10) as u8))
                .collect();
            let sep = [".", ",", "p", "P"][(rng.next_u64() % 4) as usize];
            let number = if decimals == 0 {
                int.to_string()
            } else {
                format!("{int}{sep}{frac}")
            };
            let exact: f64 = if decimals == 0 {
                int as f64
            } else {
                format!("{int}.{frac}").parse().unwrap()
            };
            let forms: [(String, NameReading); 9] = [
                (format!("a_{number}kV.tif"), Voltage(exact)),
                (format!("a_{number} kV.tif"), Voltage(exact)),
                (format!("a_{number}=KV.png"), Voltage(exact)),
                (format!("a_{number}V.tif"), Voltage(exact / 1000.0)),
                (format!("a_V={number}.tif"), Voltage(exact / 1000.0)),
                (format!("a_v {number}.tif"), Voltage(exact / 1000.0)),
                (format!("a_E{number}.tif"), Field(exact)),
                (format!("a_{number}MV_m.tif"), Field(exact)),
                (format!("a_{number} mvperm.pgm"), Field(exact)),
            ];
            for (name, want) in forms {
                assert_eq!(read_file_name(&name), want, "{name}");
            }
        }
    }
}
