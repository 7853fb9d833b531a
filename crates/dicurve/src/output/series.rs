//! `front.vtk.series`: ParaView's file-series description of the front frames' `field.vtk`
//! files, so that ParaView opens the capture as one time series.
//!
//! JSON: `{"file-series-version": "1.0", "files": [{"name": "front/<id>/field.vtk", "time": t},
//! ...]}`, names relative to the series file, in frame order. The time is the applied voltage
//! (kV) when every listed frame has one and they rise strictly, else the frame's position in the
//! sequence (1, 2, ...); [`SeriesTime`] says which.

use serde::Serialize;

/// What the series' time values are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SeriesTime {
    /// The applied voltage (kV).
    Voltage,
    /// The frame's position in the sequence, from 1.
    Index,
}

/// The series text for `(relative file, voltage kV)` entries in frame order, and what its time
/// values are.
pub fn vtk_series(entries: &[(String, Option<f64>)]) -> (String, SeriesTime) {
    let volts: Option<Vec<f64>> = entries.iter().map(|e| e.1).collect();
    let rising =
        |v: &Vec<f64>| v.windows(2).all(|w| w[1] > w[0]) && v.iter().all(|x| x.is_finite());
    let (times, kind): (Vec<f64>, SeriesTime) = match volts {
        Some(v) if rising(&v) => (v, SeriesTime::Voltage),
        _ => (
            (1..=entries.len()).map(|k| k as f64).collect(),
            SeriesTime::Index,
        ),
    };
    let files: Vec<serde_json::Value> = entries
        .iter()
        .zip(&times)
        .map(|((name, _), t)| serde_json::json!({ "name": name, "time": t }))
        .collect();
    let doc = serde_json::json!({ "file-series-version": "1.0", "files": files });
    (
        serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n",
        kind,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voltages_when_they_rise_else_positions() {
        let e = |v: &[Option<f64>]| -> Vec<(String, Option<f64>)> {
            v.iter()
                .enumerate()
                .map(|(k, &x)| (format!("front/f{k}/field.vtk"), x))
                .collect()
        };
        let (text, kind) = vtk_series(&e(&[Some(0.8), Some(1.6), Some(2.24)]));
        assert_eq!(kind, SeriesTime::Voltage);
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(j["file-series-version"], "1.0");
        assert_eq!(j["files"][2]["name"], "front/f2/field.vtk");
        assert_eq!(j["files"][2]["time"], 2.24);
        let (_, kind) = vtk_series(&e(&[Some(0.8), None]));
        assert_eq!(kind, SeriesTime::Index);
        let (text, kind) = vtk_series(&e(&[Some(1.0), Some(1.0)]));
        assert_eq!(kind, SeriesTime::Index);
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(j["files"][1]["time"], 2.0);
    }
}
