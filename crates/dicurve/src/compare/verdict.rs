//! A measured value against a prediction, with the measurement's σ: the difference in units of
//! σ and a verdict.
//!
//! `k = |measured − predicted| / σ`; the two are **consistent** when `k ≤ 2` ([`CONSISTENT_K`]:
//! a correct prediction passes with about 95 % probability when the error is Gaussian with that
//! σ), else they **differ** by k σ. Without a finite σ, or without both values, there is no
//! verdict. The prediction (the levelled FE, the model) is taken as exact: its own uncertainty,
//! if any, is the user's to add.

use super::serde_nan;
use serde::{Deserialize, Serialize};

/// Largest `|difference| / σ` called consistent.
pub(crate) const CONSISTENT_K: f64 = 2.0;

/// What the difference says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Verdict {
    /// Within [`CONSISTENT_K`] σ.
    Consistent,
    /// Beyond [`CONSISTENT_K`] σ.
    Differs,
    /// A value or σ is missing.
    Undetermined,
}

impl Verdict {
    /// `consistent`, `differs` or `undetermined` (its JSON name).
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::Differs => "differs",
            Verdict::Undetermined => "undetermined",
        }
    }

    /// [`Verdict::name`] capitalised, to open a sentence.
    pub fn title(self) -> &'static str {
        match self {
            Verdict::Consistent => "Consistent",
            Verdict::Differs => "Differs",
            Verdict::Undetermined => "Undetermined",
        }
    }
}

/// `measured − predicted` with its σ and verdict.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    /// The measured value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub measured: f64,
    /// The predicted value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub predicted: f64,
    /// `measured − predicted`.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub value: f64,
    /// Its standard deviation (the measurement's).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub sigma: f64,
    /// `|value| / sigma`.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub k: f64,
    /// The verdict.
    pub verdict: Verdict,
}

impl Difference {
    /// The difference of `measured` (standard deviation `sigma`) from `predicted`.
    pub fn of(measured: f64, predicted: f64, sigma: f64) -> Difference {
        let value = measured - predicted;
        let k = value.abs() / sigma;
        let verdict = if !(value.is_finite() && sigma.is_finite() && sigma > 0.0) {
            Verdict::Undetermined
        } else if k <= CONSISTENT_K {
            Verdict::Consistent
        } else {
            Verdict::Differs
        };
        Difference {
            measured,
            predicted,
            value,
            sigma,
            k: if verdict == Verdict::Undetermined {
                f64::NAN
            } else {
                k
            },
            verdict,
        }
    }

    /// "consistent (0.4 σ)", "differs (3.1 σ)" or "undetermined (no σ)".
    pub fn phrase(&self) -> String {
        match self.verdict {
            Verdict::Consistent => format!("consistent ({:.1} σ)", self.k),
            Verdict::Differs => format!("differs ({:.1} σ)", self.k),
            Verdict::Undetermined => "undetermined (no σ)".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_two_sigma_rule() {
        let d = Difference::of(2.62, 2.60, 0.02);
        assert_eq!(d.verdict, Verdict::Consistent);
        assert!((d.k - 1.0).abs() < 1e-9 && (d.value - 0.02).abs() < 1e-12);
        assert_eq!(d.phrase(), "consistent (1.0 σ)");
        let d = Difference::of(2.62, 2.99, 0.02);
        assert_eq!(d.verdict, Verdict::Differs);
        assert_eq!(d.phrase(), "differs (18.5 σ)");
        assert_eq!(Difference::of(1.0, 1.19, 0.1).verdict, Verdict::Consistent);
        for (m, p, s) in [(f64::NAN, 1.0, 0.1), (1.0, 1.0, f64::NAN), (1.0, 1.0, 0.0)] {
            let d = Difference::of(m, p, s);
            assert_eq!(d.verdict, Verdict::Undetermined);
            assert!(d.k.is_nan());
        }
        let j = serde_json::to_string(&Difference::of(1.0, f64::NAN, 0.1)).unwrap();
        let back: Difference = serde_json::from_str(&j).unwrap();
        assert_eq!(back.verdict, Verdict::Undetermined);
        assert!(back.predicted.is_nan());
    }
}
