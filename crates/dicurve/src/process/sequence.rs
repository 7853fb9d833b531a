//! Whether a view's voltages agree with its frame order.
//!
//! **Frame order** is the order of the manifest's `[[frames]]` when it lists them, else the
//! natural order of the file names ([`natural_cmp`]: numbers compared by value, so `img_2`
//! comes before `img_10` and `0.75kV` before `0.8kV`).
//!
//! A voltage misread from a file name (a lost decimal separator multiplies it by 10 or 100)
//! stands out of that order as a **spike**. With v₀ … vₙ₋₁ the known values of one view in
//! frame order (n ≥ 3; frames without a value are skipped), frame i is out of sequence when
//! every step to a neighbour, |vᵢ − vᵢ₋₁| and |vᵢ₊₁ − vᵢ|, exceeds [`SPIKE_RATIO`] · sᵢ, where
//! sᵢ is the largest step between two consecutive frames that are both not i, or, when there is
//! no such step (the middle one of three), the largest neighbour magnitude; sᵢ = 0 (a sequence
//! that is constant apart from frame i) is not judged. Ramps up, down and up-and-down, and
//! load–unload cycles (0, V, 0, 2V, …) are never spikes: their steps grow by at most the ratio
//! of consecutive levels.

use std::cmp::Ordering;

/// How many times the rest of the sequence's largest step a frame's steps must exceed to be
/// a spike. A lost decimal separator gives a step of at least 9 times the true value.
pub(crate) const SPIKE_RATIO: f64 = 5.0;

/// One piece of a file name: a number (digits with at most one `.`, `,` or `p` between
/// digits, as in [`super::file_names`]) or a run of other characters (lower case).
#[derive(Debug, PartialEq)]
enum Piece {
    Number(f64),
    Text(String),
}

/// The pieces of `name`.
fn pieces(name: &str) -> Vec<Piece> {
    let b: Vec<char> = name.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            let mut text: String = b[start..i].iter().collect();
            if i + 1 < b.len() && matches!(b[i], '.' | ',' | 'p' | 'P') && b[i + 1].is_ascii_digit()
            {
                let f = i + 1;
                i = f;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                text.push('.');
                text.extend(&b[f..i]);
            }
            // digits and one point always parse
            out.push(Piece::Number(text.parse().unwrap_or(f64::INFINITY)));
        } else {
            let start = i;
            while i < b.len() && !b[i].is_ascii_digit() {
                i += 1;
            }
            out.push(Piece::Text(
                b[start..i].iter().collect::<String>().to_lowercase(),
            ));
        }
    }
    out
}

/// Natural order of file names: piece by piece, numbers by value (before text), text by
/// characters, lower case; equal pieces fall back to the plain byte order.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (pa, pb) = (pieces(a), pieces(b));
    for (x, y) in pa.iter().zip(&pb) {
        let o = match (x, y) {
            (Piece::Number(x), Piece::Number(y)) => x.total_cmp(y),
            (Piece::Number(_), Piece::Text(_)) => Ordering::Less,
            (Piece::Text(_), Piece::Number(_)) => Ordering::Greater,
            (Piece::Text(x), Piece::Text(y)) => x.cmp(y),
        };
        if o != Ordering::Equal {
            return o;
        }
    }
    pa.len().cmp(&pb.len()).then_with(|| a.cmp(b))
}

/// For each value of a sequence in frame order, whether it is a spike (module docs); `None`
/// values are skipped and never spikes.
pub fn spikes(values: &[Option<f64>]) -> Vec<bool> {
    let known: Vec<(usize, f64)> = values
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.filter(|v| v.is_finite()).map(|v| (i, v)))
        .collect();
    let mut out = vec![false; values.len()];
    let n = known.len();
    if n < 3 {
        return out;
    }
    let v: Vec<f64> = known.iter().map(|k| k.1).collect();
    // step k joins frames k and k + 1
    let steps: Vec<f64> = v.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    for i in 0..n {
        let touching: Vec<usize> = [i.checked_sub(1), (i + 1 < n).then_some(i)]
            .into_iter()
            .flatten()
            .collect();
        let others = steps
            .iter()
            .enumerate()
            .filter(|(k, _)| !touching.contains(k))
            .map(|(_, &s)| s)
            .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))));
        let scale = others.unwrap_or_else(|| {
            let left = i.checked_sub(1).map_or(0.0, |j| v[j].abs());
            let right = v.get(i + 1).map_or(0.0, |x| x.abs());
            left.max(right)
        });
        out[known[i].0] = scale > 0.0 && touching.iter().all(|&k| steps[k] > SPIKE_RATIO * scale);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags(v: &[f64]) -> Vec<bool> {
        spikes(&v.iter().map(|&x| Some(x)).collect::<Vec<_>>())
    }

    #[test]
    fn a_lost_decimal_separator_is_a_spike_anywhere_in_the_sequence() {
        // 1,60 kV read as 60, 0,8 read as 8, 2p4 read as 24
        assert_eq!(flags(&[0.8, 60.0, 2.24]), [false, true, false]);
        assert_eq!(flags(&[0.0, 8.0, 1.6, 2.4]), [false, true, false, false]);
        assert_eq!(flags(&[0.0, 0.8, 1.6, 24.0]), [false, false, false, true]);
        assert_eq!(flags(&[8.0, 1.6, 2.4, 3.2]), [true, false, false, false]);
        assert_eq!(flags(&[0.0, 0.8, 0.0, 16.0, 0.0, 2.4, 0.0]), {
            let mut f = [false; 7];
            f[3] = true;
            f
        });
        // a value read too small (1.60 kV as 60 V)
        assert_eq!(
            flags(&[1.2, 1.4, 0.06, 1.8, 2.0]),
            [false, false, true, false, false]
        );
    }

    #[test]
    fn ordinary_protocols_are_never_spikes() {
        let none = |v: &[f64]| assert!(flags(v).iter().all(|&f| !f), "{v:?}");
        none(&[0.0, 0.8, 1.6, 2.24]);
        none(&[0.0, 0.8, 1.6, 0.8, 0.0]);
        none(&[0.0, 0.8, 0.0, 1.6, 0.0, 2.4, 0.0]);
        none(&[2.24, 1.6, 0.8, 0.0]);
        none(&[0.0, 0.5, 1.0, 3.0]);
        none(&[0.0, 0.0, 1.6, 0.0]);
        none(&[0.0, 0.0, 0.0]);
        none(&[-1.0, 0.0, 1.0, 0.0, -1.0]);
        // too short to judge
        none(&[0.8, 16.0]);
        // unknown values are skipped, not zeros
        assert_eq!(
            spikes(&[Some(0.0), None, Some(0.8), None, Some(1.6)]),
            [false; 5]
        );
        assert_eq!(
            spikes(&[Some(0.8), None, Some(60.0), Some(2.24)]),
            [false, false, true, false]
        );
    }

    #[test]
    fn natural_order_compares_numbers_by_value() {
        let mut v = vec![
            "img_10_1.6kV.tif",
            "img_2_0.8kV.tif",
            "img_1_0kV.tif",
            "side_0.8kV.tif",
            "side_0.75kV.tif",
            "side_1,60kV.tif",
            "side_2p24kV.tif",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            [
                "img_1_0kV.tif",
                "img_2_0.8kV.tif",
                "img_10_1.6kV.tif",
                "side_0.75kV.tif",
                "side_0.8kV.tif",
                "side_1,60kV.tif",
                "side_2p24kV.tif",
            ]
        );
        assert_eq!(natural_cmp("A_1.tif", "a_1.tif"), "A_1.tif".cmp("a_1.tif"));
        assert_eq!(natural_cmp("a", "a"), Ordering::Equal);
    }
}
