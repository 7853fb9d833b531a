//! Point probes and virtual extensometers read off a displacement and strain field.
//!
//! A point probe at (x, y) (reference px) takes u, v and the three strain components there by
//! bilinear interpolation of the grid points' values ([`super::profile::sample`]; corners without
//! a value are left out and the weights renormalised; NaN with none). A virtual extensometer
//! from a to b takes the displacements at both ends the same way and gives the engineering
//! strain of the gauge, `(|b + U(b) − a − U(a)| − |b − a|) / |b − a|` (the change of its length
//! over its length; exact for a uniform stretch along it, whatever the window of the strain
//! fit).

use super::StrainField;
use crate::error::{Error, Result};
use crate::field::Field;
use serde::{Deserialize, Serialize};

/// Where a probe reads (px, reference frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProbeAt {
    /// A point.
    Point([f64; 2]),
    /// A gauge from the first point to the second.
    Extensometer([f64; 2], [f64; 2]),
}

/// A named probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// Its name.
    pub name: String,
    /// Where it reads.
    pub at: ProbeAt,
}

/// What a probe read in one frame (NaN where the field has no value there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeReading {
    /// The probe's name.
    pub name: String,
    /// u (px) at the point, or the mean of the gauge's ends.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub u_px: f64,
    /// v (px), likewise.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub v_px: f64,
    /// Strain at the point (the strain field's measure); NaN for a gauge.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub exx: f64,
    /// As `exx`.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub eyy: f64,
    /// As `exx`.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub exy: f64,
    /// The gauge's engineering strain; NaN for a point probe.
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub gauge_strain: f64,
}

impl Probe {
    /// Checks the probe: finite positions, a gauge of non-zero length, a name.
    pub fn validate(&self) -> Result<()> {
        let ok = match &self.at {
            ProbeAt::Point(p) => p.iter().all(|v| v.is_finite()),
            ProbeAt::Extensometer(a, b) => {
                a.iter().chain(b).all(|v| v.is_finite()) && (a[0] != b[0] || a[1] != b[1])
            }
        };
        if !ok || self.name.trim().is_empty() {
            return Err(Error::param(format!(
                "probe '{}': expected a name and finite positions (a gauge of two distinct points)",
                self.name
            )));
        }
        Ok(())
    }

    /// The probe's reading of `field` and its `strain` (same grid).
    pub fn read(&self, field: &Field, strain: &StrainField) -> ProbeReading {
        let g = field.grid;
        let comp = |f: &dyn Fn(usize) -> f64| -> Vec<f64> { (0..g.len()).map(f).collect() };
        let ok = |k: usize| field.points[k].is_ok();
        let u = comp(&|k| {
            if ok(k) {
                field.points[k].warp.u
            } else {
                f64::NAN
            }
        });
        let v = comp(&|k| {
            if ok(k) {
                field.points[k].warp.v
            } else {
                f64::NAN
            }
        });
        let at = |vals: &[f64], p: [f64; 2]| super::profile::sample(&g, vals, p[0], p[1]);
        match &self.at {
            ProbeAt::Point(p) => {
                let st = |f: fn(&super::kinematics::GreenLagrange) -> f64| {
                    comp(&|k| {
                        if strain.status.get(k) == Some(&super::StrainStatus::Ok) {
                            f(&strain.values[k])
                        } else {
                            f64::NAN
                        }
                    })
                };
                ProbeReading {
                    name: self.name.clone(),
                    u_px: at(&u, *p),
                    v_px: at(&v, *p),
                    exx: at(&st(|e| e.exx), *p),
                    eyy: at(&st(|e| e.eyy), *p),
                    exy: at(&st(|e| e.exy), *p),
                    gauge_strain: f64::NAN,
                }
            }
            ProbeAt::Extensometer(a, b) => {
                let (ua, va, ub, vb) = (at(&u, *a), at(&v, *a), at(&u, *b), at(&v, *b));
                let l0 = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                let l1 = ((b[0] + ub - a[0] - ua).powi(2) + (b[1] + vb - a[1] - va).powi(2)).sqrt();
                ProbeReading {
                    name: self.name.clone(),
                    u_px: 0.5 * (ua + ub),
                    v_px: 0.5 * (va + vb),
                    exx: f64::NAN,
                    eyy: f64::NAN,
                    exy: f64::NAN,
                    gauge_strain: (l1 - l0) / l0,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Grid, Point, Warp};
    use crate::strain::{compute_strain, StrainOptions};

    #[test]
    fn probes_read_an_affine_field_exactly() {
        let grid = Grid {
            x0: 10,
            y0: 10,
            step: 5,
            nx: 30,
            ny: 30,
        };
        // u = 0.01 (x − 50), v = 0.05 (y − 60): E_yy = 0.05 + 0.05²/2
        let field = Field {
            grid,
            points: (0..grid.len())
                .map(|k| {
                    let (x, y) = grid.position_of(k);
                    Point::from_warp(Warp::translation(
                        0.01 * (x as f64 - 50.0),
                        0.05 * (y as f64 - 60.0),
                    ))
                })
                .collect(),
        };
        let strain = compute_strain(&field, &StrainOptions::DEFAULT, 15).unwrap();
        let p = Probe {
            name: "p".into(),
            at: ProbeAt::Point([73.3, 81.7]),
        };
        let r = p.read(&field, &strain);
        assert!((r.u_px - 0.01 * 23.3).abs() < 1e-12);
        assert!((r.v_px - 0.05 * 21.7).abs() < 1e-12);
        assert!(
            (r.eyy - (0.05 + 0.5 * 0.05 * 0.05)).abs() < 1e-9,
            "{}",
            r.eyy
        );
        assert!(r.gauge_strain.is_nan());
        let g = Probe {
            name: "g".into(),
            at: ProbeAt::Extensometer([60.0, 30.0], [60.0, 140.0]),
        };
        let r = g.read(&field, &strain);
        assert!((r.gauge_strain - 0.05).abs() < 1e-12, "{}", r.gauge_strain);
        // outside the grid: NaN, not a number made up
        let far = Probe {
            name: "far".into(),
            at: ProbeAt::Point([500.0, 10.0]),
        };
        assert!(far.read(&field, &strain).u_px.is_nan());
        assert!(Probe {
            name: "z".into(),
            at: ProbeAt::Extensometer([1.0, 1.0], [1.0, 1.0])
        }
        .validate()
        .is_err());
    }
}
