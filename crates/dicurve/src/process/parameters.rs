//! Where every actuator and model parameter of a capture came from, and which of them a result
//! assumed.
//!
//! [`parameters`] lists each value the processing uses — the scale, the front camera's
//! stand-off, every `[actuator]` value, and what is derived from them (elastomer thickness, β,
//! the effective width) — with its unit and source: `capture.toml line N`, `--px-per-mm`,
//! `default` (the [`Actuator`] default, never stated by the user), `derived` or `not given`.
//! [`assumed`] names the defaults a result rests on: a model fit uses every value of the
//! Timoshenko model ([`FIT_KEYS`]), a nominal field computed from a voltage uses the cell
//! thickness. One warning names them with their values ([`assumed_warning`]).

use super::manifest::find_key;
use crate::model::{Actuator, WidthModel};
use serde::{Deserialize, Serialize};

/// One parameter: its name (the manifest key), value, unit and source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// The manifest key (`actuator.permittivity`, `scale_px_per_mm`) or derived quantity.
    pub name: String,
    /// Its value (NaN when not given: `null` in `capture.json`, read back as NaN so that
    /// `merge` reads the capture of a run without a scale).
    #[serde(deserialize_with = "crate::serde_nan::f64")]
    pub value: f64,
    /// Its unit (`mm`, `MPa`, `px/mm`, `1` for a number).
    pub unit: String,
    /// `capture.toml line N`, `--px-per-mm`, `default`, `derived` or `not given`.
    pub source: String,
}

/// The `[actuator]` values the model fit uses (both width models), with their units.
pub(crate) const FIT_KEYS: [(&str, &str); 12] = [
    ("cells", "1"),
    ("cell_thickness_mm", "mm"),
    ("cover_thickness_mm", "mm"),
    ("width_mm", "mm"),
    ("elastomer_modulus_mpa", "MPa"),
    ("permittivity", "1"),
    ("stiffener_thickness_mm", "mm"),
    ("stiffener_width_mm", "mm"),
    ("stiffener_modulus_mpa", "MPa"),
    ("stiffener_segments", "1"),
    ("sealing_width_mm", "mm"),
    ("localisation_width_mm", "mm"),
];

/// The value of actuator key `k`.
fn actuator_value(a: &Actuator, k: &str) -> f64 {
    match k {
        "cells" => a.cells as f64,
        "cell_thickness_mm" => a.cell_thickness_mm,
        "cover_thickness_mm" => a.cover_thickness_mm,
        "width_mm" => a.width_mm,
        "elastomer_modulus_mpa" => a.elastomer_modulus_mpa,
        "permittivity" => a.permittivity,
        "stiffener_thickness_mm" => a.stiffener_thickness_mm,
        "stiffener_width_mm" => a.stiffener_width_mm,
        "stiffener_modulus_mpa" => a.stiffener_modulus_mpa,
        "stiffener_segments" => a.stiffener_segments as f64,
        "sealing_width_mm" => a.sealing_width_mm,
        "localisation_width_mm" => a.localisation_width_mm,
        _ => f64::NAN,
    }
}

/// Whether the manifest text sets `key` in `table` (`""`: the top level).
fn is_set(doc: Option<&toml::Table>, table: &str, key: &str) -> bool {
    let Some(doc) = doc else { return false };
    if table.is_empty() {
        return doc.contains_key(key);
    }
    doc.get(table)
        .and_then(|t| t.as_table())
        .is_some_and(|t| t.contains_key(key))
}

/// The source of `key` in `table`: its line when the manifest sets it, else `fallback`.
fn source(text: &str, doc: Option<&toml::Table>, table: &str, key: &str, fallback: &str) -> String {
    if is_set(doc, table, key) {
        format!("capture.toml line {}", find_key(text, table, key))
    } else {
        fallback.to_string()
    }
}

/// Every parameter of a capture whose manifest text is `text` (empty without one), with the
/// actuator `a`, the scale in use and whether it came from `--px-per-mm`, and the stand-off.
pub fn parameters(
    text: &str,
    a: &Actuator,
    scale: Option<f64>,
    scale_from_option: bool,
    standoff_mm: Option<f64>,
) -> Vec<Parameter> {
    let parsed = toml::from_str::<toml::Table>(text).ok();
    let doc = parsed.as_ref();
    let p = |name: String, value: f64, unit: &str, source: String| Parameter {
        name,
        value,
        unit: unit.into(),
        source,
    };
    let mut v = vec![
        p(
            "scale_px_per_mm".into(),
            scale.unwrap_or(f64::NAN),
            "px/mm",
            if scale_from_option {
                "--px-per-mm".into()
            } else {
                source(text, doc, "", "scale_px_per_mm", "not given")
            },
        ),
        p(
            "setup.front_standoff_mm".into(),
            standoff_mm.unwrap_or(f64::NAN),
            "mm",
            source(text, doc, "setup", "front_standoff_mm", "not given"),
        ),
    ];
    for (k, unit) in FIT_KEYS {
        v.push(p(
            format!("actuator.{k}"),
            actuator_value(a, k),
            unit,
            source(text, doc, "actuator", k, "default"),
        ));
    }
    let derived = "derived".to_string();
    v.push(p(
        "elastomer_thickness_mm (cells x cell + 2 covers)".into(),
        a.elastomer_thickness_mm(),
        "mm",
        derived.clone(),
    ));
    v.push(p(
        "beta (cells / (cells + 1))".into(),
        a.beta(),
        "1",
        derived.clone(),
    ));
    v.push(p(
        "effective_width_mm (stiffener + sealing + 2 x segments x localisation)".into(),
        a.elastomer_width_mm(WidthModel::Effective),
        "mm",
        derived,
    ));
    v
}

/// The actuator defaults (`actuator.KEY`) a result rests on: every one of [`FIT_KEYS`] when a
/// model was `fitted`, else the cell thickness when a nominal field was computed from a
/// voltage (`field_from_voltage`); empty when all of them were given.
pub fn assumed(params: &[Parameter], fitted: bool, field_from_voltage: bool) -> Vec<String> {
    params
        .iter()
        .filter(|p| p.source == "default")
        .filter(|p| fitted || (field_from_voltage && p.name == "actuator.cell_thickness_mm"))
        .map(|p| p.name.clone())
        .collect()
}

/// The one warning naming the `assumed` values (with their values and units), or `None`.
pub(crate) fn assumed_warning(
    params: &[Parameter],
    assumed: &[String],
    fitted: bool,
) -> Option<String> {
    if assumed.is_empty() {
        return None;
    }
    let values: Vec<String> = assumed
        .iter()
        .filter_map(|n| params.iter().find(|p| &p.name == n))
        .map(|p| {
            let unit = if p.unit == "1" {
                String::new()
            } else {
                format!(" {}", p.unit)
            };
            format!("{} = {}{unit}", p.name, p.value)
        })
        .collect();
    Some(format!(
        "{} with assumed default values not given in capture.toml [actuator]: {}; state them \
         there to fit the actual actuator",
        if fitted {
            "the model fit (and each nominal field) is computed"
        } else {
            "the nominal fields Φ0 = V / cell thickness are computed"
        },
        values.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_name_lines_defaults_and_the_option() {
        let text = "scale_px_per_mm = 40\n[actuator]\ncells = 2\ncell_thickness_mm = 0.2\n\
                    width_mm = 20\n";
        let a = Actuator {
            cells: 2,
            cell_thickness_mm: 0.2,
            width_mm: 20.0,
            ..Default::default()
        };
        let p = parameters(text, &a, Some(40.0), false, None);
        let src = |n: &str| p.iter().find(|q| q.name == n).unwrap().source.clone();
        assert_eq!(src("scale_px_per_mm"), "capture.toml line 1");
        assert_eq!(src("actuator.cells"), "capture.toml line 3");
        assert_eq!(src("actuator.width_mm"), "capture.toml line 5");
        assert_eq!(src("actuator.permittivity"), "default");
        assert_eq!(src("setup.front_standoff_mm"), "not given");
        let q = parameters(text, &a, Some(55.0), true, None);
        assert_eq!(q[0].source, "--px-per-mm");
        assert_eq!(q[0].value, 55.0);
        let fit = assumed(&p, true, true);
        assert_eq!(fit.len(), 9, "{fit:?}");
        assert!(!fit.contains(&"actuator.cells".to_string()));
        assert!(
            assumed(&p, false, true).is_empty(),
            "the cell thickness is given"
        );
        let none = parameters("", &Actuator::default(), None, false, None);
        assert_eq!(assumed(&none, false, true), ["actuator.cell_thickness_mm"]);
        let w = assumed_warning(&p, &fit, true).unwrap();
        assert!(
            w.contains("actuator.permittivity = 3.21")
                && w.contains("actuator.stiffener_modulus_mpa = 1800 MPa"),
            "{w}"
        );
    }

    #[test]
    fn a_parameter_not_given_round_trips_through_json() {
        // capture.json of a capture without a scale: `merge` reads it back
        let none = parameters("", &Actuator::default(), None, false, None);
        assert!(none.iter().any(|p| p.value.is_nan()));
        let text = serde_json::to_string(&none).unwrap();
        let back: Vec<Parameter> = serde_json::from_str(&text).unwrap();
        assert_eq!(back.len(), none.len());
        for (a, b) in none.iter().zip(&back) {
            assert!(
                a.value == b.value || (a.value.is_nan() && b.value.is_nan()),
                "{a:?}"
            );
        }
    }
}
