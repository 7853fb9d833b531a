//! Test fixture shared by the solver tests: a speckle pair rendered analytically under a known
//! deformation ([`crate::synth::SpeckleCase`], default speckle, no noise), with what the
//! subsets and the IC-GN passes read from it.

use crate::correlate::subset::Reference;
use crate::image::interp::{BSpline, Kernel};
use crate::synth::{Deformation, SpeckleCase};

/// The reference's intensities and cubic-spline gradients at its pixels, and the deformed
/// frame's cubic spline.
pub(crate) struct Frames {
    /// The case rendered (its deformation is the truth).
    pub(crate) case: SpeckleCase,
    pub(crate) f: Vec<f32>,
    pub(crate) fx: Vec<f32>,
    pub(crate) fy: Vec<f32>,
    /// The deformed frame's interpolant.
    pub(crate) ds: BSpline,
}

impl Frames {
    /// Renders a `w x h` pair under `deformation`.
    pub(crate) fn new(w: usize, h: usize, deformation: Deformation) -> Self {
        let case = SpeckleCase::new(w, h, deformation);
        let (r, d) = case.render().unwrap();
        let rs = BSpline::new(&r, Kernel::CubicBSpline);
        let (fx, fy) = rs.gradients_at_pixels();
        let ds = BSpline::new(&d, Kernel::CubicBSpline);
        let f = r.data().to_vec();
        Frames {
            case,
            f,
            fx,
            fy,
            ds,
        }
    }

    /// A `w x h` pair under a mild affine field about the centre: a shift of (0.37, −0.61) px
    /// and gradients up to 0.01.
    pub(crate) fn affine(w: usize, h: usize) -> Self {
        let centre = [w as f64 / 2.0, h as f64 / 2.0];
        let a = [[0.01, -0.004], [0.006, -0.008]];
        Self::new(w, h, Deformation::affine([0.37, -0.61], a, centre))
    }

    /// The reference as the subsets read it.
    pub(crate) fn refs(&self) -> Reference<'_> {
        Reference {
            width: self.case.width,
            height: self.case.height,
            f: &self.f,
            fx: &self.fx,
            fy: &self.fy,
        }
    }
}
