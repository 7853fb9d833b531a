//! The in-plane pseudo-strain that out-of-plane motion puts into a front view.
//!
//! A pinhole camera at stand-off distance Z images a surface that moves toward it by w with the
//! magnification `Z / (Z − w)`, so every in-plane length appears stretched by `w / (Z − w) ≈ w/Z`:
//! a uniform pseudo-strain in E_xx and E_yy that no real deformation caused. The side view
//! measures w: the dome height of the bent actuator at the same voltage (chord to arc, in mm
//! with the capture's scale). [`OutOfPlane::pseudo_strain`] is `|w| / Z`, the bound of that
//! error at the dome's crest; it is not small against the measured strain when it reaches
//! [`SMALL_SHARE`] of the frame's median |E_yy|.

use serde::Serialize;

/// The share of the measured strain above which the pseudo-strain is a warning.
pub(crate) const SMALL_SHARE: f64 = 0.1;

/// The out-of-plane bound of one front frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutOfPlane {
    /// The side frame whose dome height gives w.
    pub side_frame: String,
    /// w: the dome height (mm).
    pub w_mm: f64,
    /// Z: the front camera's stand-off distance (mm).
    pub standoff_mm: f64,
    /// `|w| / Z` (dimensionless strain).
    pub pseudo_strain: f64,
    /// The pseudo-strain over the front frame's median |E_yy| (NaN without strain).
    pub share_of_eyy: f64,
}

impl OutOfPlane {
    /// The bound from a dome height (px), the scale (px/mm) and the stand-off distance (mm);
    /// `None` unless all are finite and the distance is positive.
    pub fn new(
        side_frame: &str,
        dome_px: f64,
        px_per_mm: f64,
        standoff_mm: f64,
        median_eyy: f64,
    ) -> Option<OutOfPlane> {
        if !(dome_px.is_finite() && px_per_mm > 0.0 && standoff_mm > 0.0) {
            return None;
        }
        let w_mm = dome_px / px_per_mm;
        let pseudo_strain = w_mm.abs() / standoff_mm;
        Some(OutOfPlane {
            side_frame: side_frame.to_string(),
            w_mm,
            standoff_mm,
            pseudo_strain,
            share_of_eyy: pseudo_strain / median_eyy.abs(),
        })
    }

    /// The warning when the bound is not small against the measured strain.
    pub fn warning(&self, front_frame: &str) -> Option<String> {
        (self.share_of_eyy >= SMALL_SHARE).then(|| {
            format!(
                "{front_frame}: out-of-plane motion w = {:.3} mm (dome of {}) at a stand-off of \
                 {} mm gives a pseudo-strain up to {:.2e}, {:.0} % of the median |E_yy|",
                self.w_mm,
                self.side_frame,
                self.standoff_mm,
                self.pseudo_strain,
                100.0 * self.share_of_eyy
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_strain_is_dome_over_standoff_and_warns_past_a_tenth() {
        // 40 px dome at 20 px/mm = 2 mm; at 400 mm: 5e-3
        let o = OutOfPlane::new("side_1kV.tif", -40.0, 20.0, 400.0, 0.02).unwrap();
        assert!((o.w_mm + 2.0).abs() < 1e-12);
        assert!((o.pseudo_strain - 5e-3).abs() < 1e-15);
        assert!((o.share_of_eyy - 0.25).abs() < 1e-12);
        assert!(o.warning("front_1kV.tif").unwrap().contains("25 %"));
        let small = OutOfPlane::new("s", 4.0, 20.0, 400.0, 0.02).unwrap();
        assert!(small.warning("f").is_none());
        assert!(OutOfPlane::new("s", f64::NAN, 20.0, 400.0, 0.02).is_none());
        assert!(OutOfPlane::new("s", 4.0, 20.0, 0.0, 0.02).is_none());
    }
}
