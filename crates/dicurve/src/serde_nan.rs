//! JSON has no NaN: serde_json writes it as `null`. These read `null` back as NaN, so records
//! with undefined values round-trip (`#[serde(deserialize_with = "serde_nan::f64")]`).

use serde::{Deserialize, Deserializer};

/// An `f64` that may be `null` (read as NaN).
pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A vector of `f64` that may hold `null` (read as NaN).
pub fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|a| a.unwrap_or(f64::NAN))
        .collect())
}

/// Pairs of `f64` that may be `null` (read as NaN).
pub fn pairs<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(f64, f64)>, D::Error> {
    Ok(Vec::<(Option<f64>, Option<f64>)>::deserialize(d)?
        .into_iter()
        .map(|(a, b)| (a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)))
        .collect())
}
