//! Status counts by name, as the sidecars write them.
//!
//! A field or strain field counts its points per status ([`Field::status_counts`],
//! [`StrainField::status_counts`]) in the status type's own order. The sidecars key those counts
//! by the statuses' stable names ([`Status::name`], [`StrainStatus::name`]): `field.json` as a
//! JSON object `{"ok": 1196, "no-texture": 104, ...}`, a `process` frame record (`done.json`) as
//! `[["ok", 1196], ["no-texture", 104], ...]`. Both keep the order of the counts.
//!
//! [`Field::status_counts`]: crate::field::Field::status_counts
//! [`StrainField::status_counts`]: crate::strain::StrainField::status_counts

use crate::field::Status;
use crate::strain::StrainStatus;

/// A point status with a stable name (the key of its count in the sidecars).
pub trait NamedStatus: Copy {
    /// The status's name as written in the outputs.
    fn status_name(self) -> &'static str;
}

impl NamedStatus for Status {
    fn status_name(self) -> &'static str {
        self.name()
    }
}

impl NamedStatus for StrainStatus {
    fn status_name(self) -> &'static str {
        self.name()
    }
}

/// The counts as `(name, count)` pairs, in the order given (a frame record's `status_counts`).
pub(crate) fn status_counts_named<S: NamedStatus>(counts: &[(S, usize)]) -> Vec<(String, usize)> {
    counts
        .iter()
        .map(|&(s, k)| (s.status_name().to_string(), k))
        .collect()
}

/// The counts as a JSON object from name to count, in the order given (the `status_counts` of
/// `field.json` and of its `strain` part).
pub(crate) fn status_counts_json<S: NamedStatus>(
    counts: &[(S, usize)],
) -> serde_json::Map<String, serde_json::Value> {
    status_counts_named(counts)
        .into_iter()
        .map(|(n, k)| (n, k.into()))
        .collect()
}
