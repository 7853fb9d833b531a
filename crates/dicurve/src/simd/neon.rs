//! The NEON variant of [`Lanes`] (AArch64): 4 `f32` lanes in a `float32x4_t`, masks as
//! all-ones lanes. NEON has no gather; [`Lanes::gather`] reads lane by lane.

#[cfg(target_arch = "aarch64")]
pub use imp::Neon;

/// Whether the CPU has NEON (every AArch64 CPU).
pub fn detected() -> bool {
    #[cfg(target_arch = "aarch64")]
    {
        std::arch::is_aarch64_feature_detected!("neon")
    }
    #[cfg(not(target_arch = "aarch64"))]
    false
}

/// Runs `k` compiled for NEON.
///
/// # Safety
/// The CPU must have NEON ([`detected`]).
#[cfg(target_arch = "aarch64")]
#[target_feature(enable = "neon")]
pub(super) unsafe fn run<K: super::WithLanes>(k: K) -> K::Output {
    k.run(Neon(()))
}

/// Not on this architecture.
///
/// # Safety
/// Never called ([`detected`] is false).
#[cfg(not(target_arch = "aarch64"))]
pub(super) unsafe fn run<K: super::WithLanes>(_k: K) -> K::Output {
    unreachable!("NEON on a CPU without it")
}

#[cfg(target_arch = "aarch64")]
mod imp {
    use crate::simd::Lanes;
    use std::arch::aarch64::*;

    /// The NEON token (made only where the CPU has it).
    #[derive(Clone, Copy, Debug)]
    pub struct Neon(pub(super) ());

    const IOTA: [f32; 4] = [0.0, 1.0, 2.0, 3.0];
    const IOTA_I: [i32; 4] = [0, 1, 2, 3];
    const BITS: [u32; 4] = [1, 2, 4, 8];

    // SAFETY (every method): the token exists only inside `run`, compiled with NEON on a CPU
    // that has it, and every method is inlined there.
    impl Lanes for Neon {
        const W: usize = 4;
        type F = float32x4_t;
        type I = int32x4_t;
        type M = uint32x4_t;
        type Block = [float32x4_t; 4];

        #[inline(always)]
        fn zero_block(self) -> [float32x4_t; 4] {
            unsafe { [vdupq_n_f32(0.0); 4] }
        }
        #[inline(always)]
        fn splat(self, x: f32) -> float32x4_t {
            unsafe { vdupq_n_f32(x) }
        }
        #[inline(always)]
        fn iota(self) -> float32x4_t {
            unsafe { vld1q_f32(IOTA.as_ptr()) }
        }
        #[inline(always)]
        fn add(self, a: float32x4_t, b: float32x4_t) -> float32x4_t {
            unsafe { vaddq_f32(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: float32x4_t, b: float32x4_t) -> float32x4_t {
            unsafe { vsubq_f32(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: float32x4_t, b: float32x4_t) -> float32x4_t {
            unsafe { vmulq_f32(a, b) }
        }
        #[inline(always)]
        fn fma(self, a: float32x4_t, b: float32x4_t, c: float32x4_t) -> float32x4_t {
            unsafe { vfmaq_f32(c, a, b) }
        }
        #[inline(always)]
        unsafe fn load(self, p: *const f32) -> float32x4_t {
            unsafe { vld1q_f32(p) }
        }
        #[inline(always)]
        unsafe fn load_first(self, p: *const f32, n: usize) -> float32x4_t {
            let mut buf = [0.0f32; 4];
            for (i, b) in buf.iter_mut().enumerate().take(n) {
                // SAFETY: the caller guarantees p .. p + n is readable.
                *b = unsafe { p.add(i).read_unaligned() };
            }
            unsafe { vld1q_f32(buf.as_ptr()) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32, v: float32x4_t) {
            unsafe { vst1q_f32(p, v) }
        }
        #[inline(always)]
        fn floor(self, v: float32x4_t) -> int32x4_t {
            unsafe { vcvtmq_s32_f32(v) }
        }
        #[inline(always)]
        fn to_f32(self, v: int32x4_t) -> float32x4_t {
            unsafe { vcvtq_f32_s32(v) }
        }
        #[inline(always)]
        fn splat_i(self, x: i32) -> int32x4_t {
            unsafe { vdupq_n_s32(x) }
        }
        #[inline(always)]
        fn iota_i(self) -> int32x4_t {
            unsafe { vld1q_s32(IOTA_I.as_ptr()) }
        }
        #[inline(always)]
        fn add_i(self, a: int32x4_t, b: int32x4_t) -> int32x4_t {
            unsafe { vaddq_s32(a, b) }
        }
        #[inline(always)]
        fn sub_i(self, a: int32x4_t, b: int32x4_t) -> int32x4_t {
            unsafe { vsubq_s32(a, b) }
        }
        #[inline(always)]
        fn mul_i(self, a: int32x4_t, b: int32x4_t) -> int32x4_t {
            unsafe { vmulq_s32(a, b) }
        }
        #[inline(always)]
        fn first_i(self, v: int32x4_t) -> i32 {
            unsafe { vgetq_lane_s32::<0>(v) }
        }
        #[inline(always)]
        fn eq_bits(self, a: int32x4_t, b: int32x4_t) -> u32 {
            unsafe { vaddvq_u32(vandq_u32(vceqq_s32(a, b), vld1q_u32(BITS.as_ptr()))) }
        }
        #[inline(always)]
        fn within_bits(self, v: float32x4_t, lo: float32x4_t, hi: float32x4_t) -> u32 {
            unsafe {
                let m = vandq_u32(vcgeq_f32(v, lo), vcleq_f32(v, hi));
                vaddvq_u32(vandq_u32(m, vld1q_u32(BITS.as_ptr())))
            }
        }
        #[inline(always)]
        fn mask(self, bits: u32) -> uint32x4_t {
            unsafe { vtstq_u32(vdupq_n_u32(bits), vld1q_u32(BITS.as_ptr())) }
        }
        #[inline(always)]
        fn select(self, m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> float32x4_t {
            unsafe { vbslq_f32(m, b, a) }
        }
        #[inline(always)]
        fn keep(self, m: uint32x4_t, v: float32x4_t) -> float32x4_t {
            unsafe { vreinterpretq_f32_u32(vandq_u32(m, vreinterpretq_u32_f32(v))) }
        }
        #[inline(always)]
        unsafe fn gather(self, p: *const f32, idx: int32x4_t, m: uint32x4_t) -> float32x4_t {
            let mut ix = [0i32; 4];
            let mut on = [0u32; 4];
            let mut out = [0.0f32; 4];
            unsafe {
                vst1q_s32(ix.as_mut_ptr(), idx);
                vst1q_u32(on.as_mut_ptr(), m);
            }
            for l in 0..4 {
                if on[l] != 0 {
                    // SAFETY: the caller guarantees p + idx[l] is readable for lanes of m.
                    out[l] = unsafe { p.offset(ix[l] as isize).read_unaligned() };
                }
            }
            unsafe { vld1q_f32(out.as_ptr()) }
        }
    }
}
