//! The scalar variant of [`Lanes`]: one lane, plain `f32` and `i32` arithmetic. `fma` is
//! [`f32::mul_add`] (fused, as on the vector variants: a software routine on CPUs without FMA),
//! so a kernel computes here exactly what it computes in every lane of the others.

use super::{Lanes, BLOCK};

/// The scalar token (every CPU).
#[derive(Clone, Copy, Debug)]
pub struct Scalar;

impl Lanes for Scalar {
    const W: usize = 1;
    type F = f32;
    type I = i32;
    type M = bool;
    type Block = [f32; BLOCK];

    #[inline(always)]
    fn zero_block(self) -> [f32; BLOCK] {
        [0.0; BLOCK]
    }
    #[inline(always)]
    fn splat(self, x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn iota(self) -> f32 {
        0.0
    }
    #[inline(always)]
    fn add(self, a: f32, b: f32) -> f32 {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: f32, b: f32) -> f32 {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: f32, b: f32) -> f32 {
        a * b
    }
    #[inline(always)]
    fn fma(self, a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
    #[inline(always)]
    unsafe fn load(self, p: *const f32) -> f32 {
        // SAFETY: the caller guarantees p is readable.
        unsafe { p.read_unaligned() }
    }
    #[inline(always)]
    unsafe fn load_first(self, p: *const f32, n: usize) -> f32 {
        if n >= 1 {
            // SAFETY: n >= 1 values are readable.
            unsafe { p.read_unaligned() }
        } else {
            0.0
        }
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32, v: f32) {
        // SAFETY: the caller guarantees p is writable.
        unsafe { p.write_unaligned(v) }
    }
    #[inline(always)]
    fn floor(self, v: f32) -> i32 {
        v.floor() as i32
    }
    #[inline(always)]
    fn to_f32(self, v: i32) -> f32 {
        v as f32
    }
    #[inline(always)]
    fn splat_i(self, x: i32) -> i32 {
        x
    }
    #[inline(always)]
    fn iota_i(self) -> i32 {
        0
    }
    #[inline(always)]
    fn add_i(self, a: i32, b: i32) -> i32 {
        a.wrapping_add(b)
    }
    #[inline(always)]
    fn sub_i(self, a: i32, b: i32) -> i32 {
        a.wrapping_sub(b)
    }
    #[inline(always)]
    fn mul_i(self, a: i32, b: i32) -> i32 {
        a.wrapping_mul(b)
    }
    #[inline(always)]
    fn first_i(self, v: i32) -> i32 {
        v
    }
    #[inline(always)]
    fn eq_bits(self, a: i32, b: i32) -> u32 {
        u32::from(a == b)
    }
    #[inline(always)]
    fn within_bits(self, v: f32, lo: f32, hi: f32) -> u32 {
        u32::from(v >= lo && v <= hi)
    }
    #[inline(always)]
    fn mask(self, bits: u32) -> bool {
        bits & 1 != 0
    }
    #[inline(always)]
    fn select(self, m: bool, a: f32, b: f32) -> f32 {
        if m {
            b
        } else {
            a
        }
    }
    #[inline(always)]
    fn keep(self, m: bool, v: f32) -> f32 {
        if m {
            v
        } else {
            0.0
        }
    }
    #[inline(always)]
    unsafe fn gather(self, p: *const f32, idx: i32, m: bool) -> f32 {
        if m {
            // SAFETY: the caller guarantees p + idx is readable when m.
            unsafe { p.offset(idx as isize).read_unaligned() }
        } else {
            0.0
        }
    }
}
