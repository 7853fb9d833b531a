//! The AVX-512F variant of [`Lanes`]: 16 `f32` lanes in a `__m512`, masks as `__mmask16`.

#[cfg(target_arch = "x86_64")]
pub use imp::Avx512;

/// Whether the CPU has AVX-512F.
pub fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Runs `k` compiled for AVX-512F.
///
/// # Safety
/// The CPU must have AVX-512F ([`detected`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn run<K: super::WithLanes>(k: K) -> K::Output {
    k.run(Avx512(()))
}

/// Not on this architecture.
///
/// # Safety
/// Never called ([`detected`] is false).
#[cfg(not(target_arch = "x86_64"))]
pub(super) unsafe fn run<K: super::WithLanes>(_k: K) -> K::Output {
    unreachable!("AVX-512F on a CPU without it")
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use crate::simd::Lanes;
    use std::arch::x86_64::*;

    /// The AVX-512F token (made only where the CPU has it).
    #[derive(Clone, Copy, Debug)]
    pub struct Avx512(pub(super) ());

    // SAFETY (every method): the token exists only inside `run`, compiled with AVX-512F on a
    // CPU that has it, and every method is inlined there.
    impl Lanes for Avx512 {
        const W: usize = 16;
        type F = __m512;
        type I = __m512i;
        type M = __mmask16;
        type Block = [__m512; 1];

        #[inline(always)]
        fn zero_block(self) -> [__m512; 1] {
            unsafe { [_mm512_setzero_ps()] }
        }
        #[inline(always)]
        fn splat(self, x: f32) -> __m512 {
            unsafe { _mm512_set1_ps(x) }
        }
        #[inline(always)]
        fn iota(self) -> __m512 {
            unsafe {
                _mm512_setr_ps(
                    0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0,
                    15.0,
                )
            }
        }
        #[inline(always)]
        fn add(self, a: __m512, b: __m512) -> __m512 {
            unsafe { _mm512_add_ps(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m512, b: __m512) -> __m512 {
            unsafe { _mm512_sub_ps(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m512, b: __m512) -> __m512 {
            unsafe { _mm512_mul_ps(a, b) }
        }
        #[inline(always)]
        fn fma(self, a: __m512, b: __m512, c: __m512) -> __m512 {
            unsafe { _mm512_fmadd_ps(a, b, c) }
        }
        #[inline(always)]
        unsafe fn load(self, p: *const f32) -> __m512 {
            unsafe { _mm512_loadu_ps(p) }
        }
        #[inline(always)]
        unsafe fn load_first(self, p: *const f32, n: usize) -> __m512 {
            unsafe { _mm512_maskz_loadu_ps(crate::simd::first_bits(n) as __mmask16, p) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32, v: __m512) {
            unsafe { _mm512_storeu_ps(p, v) }
        }
        #[inline(always)]
        fn floor(self, v: __m512) -> __m512i {
            unsafe { _mm512_cvt_roundps_epi32::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(v) }
        }
        #[inline(always)]
        fn to_f32(self, v: __m512i) -> __m512 {
            unsafe { _mm512_cvtepi32_ps(v) }
        }
        #[inline(always)]
        fn splat_i(self, x: i32) -> __m512i {
            unsafe { _mm512_set1_epi32(x) }
        }
        #[inline(always)]
        fn iota_i(self) -> __m512i {
            unsafe { _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) }
        }
        #[inline(always)]
        fn add_i(self, a: __m512i, b: __m512i) -> __m512i {
            unsafe { _mm512_add_epi32(a, b) }
        }
        #[inline(always)]
        fn sub_i(self, a: __m512i, b: __m512i) -> __m512i {
            unsafe { _mm512_sub_epi32(a, b) }
        }
        #[inline(always)]
        fn mul_i(self, a: __m512i, b: __m512i) -> __m512i {
            unsafe { _mm512_mullo_epi32(a, b) }
        }
        #[inline(always)]
        fn first_i(self, v: __m512i) -> i32 {
            unsafe { _mm_cvtsi128_si32(_mm512_castsi512_si128(v)) }
        }
        #[inline(always)]
        fn eq_bits(self, a: __m512i, b: __m512i) -> u32 {
            unsafe { u32::from(_mm512_cmpeq_epi32_mask(a, b)) }
        }
        #[inline(always)]
        fn within_bits(self, v: __m512, lo: __m512, hi: __m512) -> u32 {
            unsafe {
                let ge = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(v, lo);
                u32::from(_mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(ge, v, hi))
            }
        }
        #[inline(always)]
        fn mask(self, bits: u32) -> __mmask16 {
            bits as __mmask16
        }
        #[inline(always)]
        fn select(self, m: __mmask16, a: __m512, b: __m512) -> __m512 {
            unsafe { _mm512_mask_blend_ps(m, a, b) }
        }
        #[inline(always)]
        fn keep(self, m: __mmask16, v: __m512) -> __m512 {
            unsafe { _mm512_maskz_mov_ps(m, v) }
        }
        #[inline(always)]
        unsafe fn gather(self, p: *const f32, idx: __m512i, m: __mmask16) -> __m512 {
            unsafe { _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), m, idx, p) }
        }
    }
}
