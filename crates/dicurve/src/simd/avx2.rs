//! The AVX2 + FMA variant of [`Lanes`]: 8 `f32` lanes in a `__m256`, masks as all-ones lanes.

#[cfg(target_arch = "x86_64")]
pub use imp::Avx2;

/// Whether the CPU has AVX2 and FMA.
pub fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Runs `k` compiled for AVX2 + FMA.
///
/// # Safety
/// The CPU must have AVX2 and FMA ([`detected`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn run<K: super::WithLanes>(k: K) -> K::Output {
    k.run(Avx2(()))
}

/// Not on this architecture.
///
/// # Safety
/// Never called ([`detected`] is false).
#[cfg(not(target_arch = "x86_64"))]
pub(super) unsafe fn run<K: super::WithLanes>(_k: K) -> K::Output {
    unreachable!("AVX2 on a CPU without it")
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use crate::simd::Lanes;
    use std::arch::x86_64::*;

    /// The AVX2 + FMA token (made only where the CPU has both).
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2(pub(super) ());

    // SAFETY (every method): the token exists only inside `run`, compiled with AVX2 and FMA on
    // a CPU that has them, and every method is inlined there.
    impl Lanes for Avx2 {
        const W: usize = 8;
        type F = __m256;
        type I = __m256i;
        type M = __m256;
        type Block = [__m256; 2];

        #[inline(always)]
        fn zero_block(self) -> [__m256; 2] {
            unsafe { [_mm256_setzero_ps(); 2] }
        }
        #[inline(always)]
        fn splat(self, x: f32) -> __m256 {
            unsafe { _mm256_set1_ps(x) }
        }
        #[inline(always)]
        fn iota(self) -> __m256 {
            unsafe { _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0) }
        }
        #[inline(always)]
        fn add(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_add_ps(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_sub_ps(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_mul_ps(a, b) }
        }
        #[inline(always)]
        fn fma(self, a: __m256, b: __m256, c: __m256) -> __m256 {
            unsafe { _mm256_fmadd_ps(a, b, c) }
        }
        #[inline(always)]
        unsafe fn load(self, p: *const f32) -> __m256 {
            unsafe { _mm256_loadu_ps(p) }
        }
        #[inline(always)]
        unsafe fn load_first(self, p: *const f32, n: usize) -> __m256 {
            unsafe {
                let m = _mm256_cmpgt_epi32(_mm256_set1_epi32(n as i32), self.iota_i());
                _mm256_maskload_ps(p, m)
            }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32, v: __m256) {
            unsafe { _mm256_storeu_ps(p, v) }
        }
        #[inline(always)]
        fn floor(self, v: __m256) -> __m256i {
            // (the floor is integral, so the conversion's rounding mode does not matter)
            unsafe { _mm256_cvtps_epi32(_mm256_floor_ps(v)) }
        }
        #[inline(always)]
        fn to_f32(self, v: __m256i) -> __m256 {
            unsafe { _mm256_cvtepi32_ps(v) }
        }
        #[inline(always)]
        fn splat_i(self, x: i32) -> __m256i {
            unsafe { _mm256_set1_epi32(x) }
        }
        #[inline(always)]
        fn iota_i(self) -> __m256i {
            unsafe { _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7) }
        }
        #[inline(always)]
        fn add_i(self, a: __m256i, b: __m256i) -> __m256i {
            unsafe { _mm256_add_epi32(a, b) }
        }
        #[inline(always)]
        fn sub_i(self, a: __m256i, b: __m256i) -> __m256i {
            unsafe { _mm256_sub_epi32(a, b) }
        }
        #[inline(always)]
        fn mul_i(self, a: __m256i, b: __m256i) -> __m256i {
            unsafe { _mm256_mullo_epi32(a, b) }
        }
        #[inline(always)]
        fn first_i(self, v: __m256i) -> i32 {
            unsafe { _mm_cvtsi128_si32(_mm256_castsi256_si128(v)) }
        }
        #[inline(always)]
        fn eq_bits(self, a: __m256i, b: __m256i) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(a, b))) as u32 }
        }
        #[inline(always)]
        fn within_bits(self, v: __m256, lo: __m256, hi: __m256) -> u32 {
            unsafe {
                let ge = _mm256_cmp_ps::<_CMP_GE_OQ>(v, lo);
                let le = _mm256_cmp_ps::<_CMP_LE_OQ>(v, hi);
                _mm256_movemask_ps(_mm256_and_ps(ge, le)) as u32
            }
        }
        #[inline(always)]
        fn mask(self, bits: u32) -> __m256 {
            unsafe {
                let sel = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let b = _mm256_and_si256(_mm256_set1_epi32(bits as i32), sel);
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(b, sel))
            }
        }
        #[inline(always)]
        fn select(self, m: __m256, a: __m256, b: __m256) -> __m256 {
            unsafe { _mm256_blendv_ps(a, b, m) }
        }
        #[inline(always)]
        fn keep(self, m: __m256, v: __m256) -> __m256 {
            unsafe { _mm256_and_ps(m, v) }
        }
        #[inline(always)]
        unsafe fn gather(self, p: *const f32, idx: __m256i, m: __m256) -> __m256 {
            unsafe { _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), p, idx, m) }
        }
    }
}
