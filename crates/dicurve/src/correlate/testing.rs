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

    /// A curved field, v = 0.5 px · sin(2πx/60 + 0.3), rendered analytically.
    pub(crate) fn sinusoid(w: usize, h: usize) -> Self {
        Self::new(
            w,
            h,
            Deformation::Sinusoid {
                component: crate::synth::Component::V,
                along: crate::synth::Axis::X,
                amplitude: 0.5,
                period: 60.0,
                phase: 0.3,
            },
        )
    }

    /// A start for a solve at (cx, cy): the true displacement rounded to whole pixels.
    pub(crate) fn rounded_start(&self, cx: usize, cy: usize) -> crate::field::Warp {
        let [u, v] = self.case.deformation.displacement(cx as f64, cy as f64);
        crate::field::Warp {
            u: u.round(),
            v: v.round(),
            ..crate::field::Warp::ZERO
        }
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

/// The instruction sets this CPU runs, each to be tested; the others are named as skipped.
/// `DICURVE_REQUIRE_ISAS` (comma-separated names, e.g. `avx512,avx2`) turns a skip of a listed
/// variant into a failure, for a machine that is known to have it.
pub(crate) fn isas() -> Vec<crate::simd::Isa> {
    let required = std::env::var("DICURVE_REQUIRE_ISAS").unwrap_or_default();
    let mut out = Vec::new();
    for isa in crate::simd::Isa::ALL {
        if isa.is_available() {
            out.push(isa);
        } else {
            let name = isa.to_string();
            assert!(
                !required.split(',').any(|r| r.trim() == name),
                "simd variant {isa} is required (DICURVE_REQUIRE_ISAS) but this CPU lacks it"
            );
            eprintln!("simd variant {isa} skipped: not supported by this CPU");
        }
    }
    out
}

/// One first-order vector pass ([`crate::correlate::simd::first_order::pass`]) as a kernel.
pub(crate) struct Pass1<'a> {
    pub(crate) s: &'a crate::correlate::subset::Subset,
    pub(crate) g: &'a BSpline,
    pub(crate) p: crate::field::Warp,
    pub(crate) reads: &'a mut [usize; 3],
}

impl crate::simd::WithLanes for Pass1<'_> {
    type Output = crate::correlate::icgn::first_order::Sums;
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> Self::Output {
        // SAFETY: the tests keep the warped subsets well inside, on cubic splines.
        unsafe {
            crate::correlate::simd::first_order::pass(l, self.s, self.g, &self.p, Some(self.reads))
        }
    }
}

/// One second-order vector pass ([`crate::correlate::simd::second_order::pass`]) as a kernel.
pub(crate) struct Pass2<'a> {
    pub(crate) s: &'a crate::correlate::icgn::second_order::Subset2,
    pub(crate) g: &'a BSpline,
    pub(crate) p: [f64; 12],
    pub(crate) reads: &'a mut [usize; 3],
}

impl crate::simd::WithLanes for Pass2<'_> {
    type Output = Option<crate::correlate::icgn::second_order::Sums2>;
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> Self::Output {
        // SAFETY: cubic splines; the pass checks every warped pixel.
        unsafe {
            crate::correlate::simd::second_order::pass(l, self.s, self.g, &self.p, Some(self.reads))
        }
    }
}

/// One higher-order vector pass ([`crate::correlate::simd::polynomial::pass`]) as a kernel.
pub(crate) struct PassN<'a> {
    pub(crate) s: &'a crate::correlate::icgn::polynomial::SubsetN,
    pub(crate) g: &'a BSpline,
    pub(crate) p: [f64; crate::correlate::icgn::polynomial::P],
    pub(crate) reads: &'a mut [usize; 3],
}

impl crate::simd::WithLanes for PassN<'_> {
    type Output = Option<
        crate::correlate::icgn::first_order::Sums<{ crate::correlate::icgn::polynomial::P }>,
    >;
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> Self::Output {
        // SAFETY: cubic splines; the pass checks every warped pixel.
        unsafe {
            crate::correlate::simd::polynomial::pass(l, self.s, self.g, &self.p, Some(self.reads))
        }
    }
}
