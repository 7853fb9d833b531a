//! The instruction-set layer under dicurve's vector kernels: one trait, [`Lanes`], of the `f32`
//! and `i32` lane operations the kernels use, implemented for AVX2 + FMA (8 lanes), AVX-512F
//! (16 lanes), NEON (4 lanes) and plain scalar code (1 lane); and [`Isa`], the run-time choice
//! among them.
//!
//! A kernel is written once, generic over `L: Lanes`, as a [`WithLanes`]; [`Isa::run`] calls it
//! inside a function compiled for that instruction set, so that every lane operation, marked
//! `#[inline(always)]`, is inlined there and becomes the instruction itself.
//!
//! **Same numbers on every CPU.** Kernels work in blocks of [`BLOCK`] (16) columns: a block is
//! `16 / W` vectors of `W` lanes ([`Lanes::Block`]), column `c` of a block is always in lane
//! `c mod W` of vector `c / W`, and every lane operation is exactly rounded (`fma` is fused on
//! every variant, the scalar one included), so each column's value and its running sums are the
//! same on every variant. Sums across a block are formed by [`reduce`] in one fixed order, the
//! halving tree `s_c ← s_c + s_{c+8}`, then `+4`, `+2`, `+1` (in `f64`). A kernel built this way gives
//! bit-identical results on all four variants.

pub(crate) mod avx2;
pub(crate) mod avx512;
pub(crate) mod neon;
pub(crate) mod scalar;

use crate::error::{Error, Result};

/// Columns per block: the widest vector (AVX-512F, 16 `f32` lanes).
pub(crate) const BLOCK: usize = 16;

/// The lane operations of a vector instruction set; `Self` is a zero-sized token that proves the
/// CPU supports it (made only by [`Isa::run`]).
///
/// Masks are bit sets over the lanes (`u32`, bit `l` for lane `l`), turned into the
/// instruction set's own mask type [`Lanes::M`] by [`Lanes::mask`].
pub trait Lanes: Copy {
    /// Lanes per vector (a power of two dividing [`BLOCK`]).
    const W: usize;
    /// A vector of `W` `f32`.
    type F: Copy;
    /// A vector of `W` `i32`.
    type I: Copy;
    /// A lane mask.
    type M: Copy;
    /// The vectors of one block of [`BLOCK`] columns (`BLOCK / W` of them).
    type Block: Copy + AsRef<[Self::F]> + AsMut<[Self::F]>;

    /// A block of zeros.
    fn zero_block(self) -> Self::Block;
    /// Every lane `x`.
    fn splat(self, x: f32) -> Self::F;
    /// Lane `l` holds `l`.
    fn iota(self) -> Self::F;
    /// `a + b`.
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a − b`.
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a · b`.
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a · b + c`, rounded once.
    fn fma(self, a: Self::F, b: Self::F, c: Self::F) -> Self::F;
    /// `W` values from `p`.
    ///
    /// # Safety
    /// `p .. p + W` must be readable.
    unsafe fn load(self, p: *const f32) -> Self::F;
    /// The first `n` (≤ `W`) values from `p`, the other lanes 0; reads nothing past `p + n`.
    ///
    /// # Safety
    /// `p .. p + n` must be readable.
    unsafe fn load_first(self, p: *const f32, n: usize) -> Self::F;
    /// Stores the `W` lanes at `p`.
    ///
    /// # Safety
    /// `p .. p + W` must be writable.
    unsafe fn store(self, p: *mut f32, v: Self::F);
    /// `⌊v⌋` as integers (the values must lie within ±2³¹).
    fn floor(self, v: Self::F) -> Self::I;
    /// The integers as `f32` (exact below 2²⁴).
    fn to_f32(self, v: Self::I) -> Self::F;
    /// Every lane `x`.
    fn splat_i(self, x: i32) -> Self::I;
    /// Lane `l` holds `l`.
    fn iota_i(self) -> Self::I;
    /// `a + b` (wrapping).
    fn add_i(self, a: Self::I, b: Self::I) -> Self::I;
    /// `a − b` (wrapping).
    fn sub_i(self, a: Self::I, b: Self::I) -> Self::I;
    /// `a · b` (the low 32 bits).
    fn mul_i(self, a: Self::I, b: Self::I) -> Self::I;
    /// Lane 0.
    fn first_i(self, v: Self::I) -> i32;
    /// The lanes where `a == b`, as bits.
    fn eq_bits(self, a: Self::I, b: Self::I) -> u32;
    /// The lanes where `lo ≤ v ≤ hi` (false for NaN), as bits.
    fn within_bits(self, v: Self::F, lo: Self::F, hi: Self::F) -> u32;
    /// The mask of the lanes in `bits`.
    fn mask(self, bits: u32) -> Self::M;
    /// `b` in the lanes of `m`, `a` elsewhere.
    fn select(self, m: Self::M, a: Self::F, b: Self::F) -> Self::F;
    /// `v` in the lanes of `m`, 0 elsewhere (whatever `v` holds there, NaN included).
    fn keep(self, m: Self::M, v: Self::F) -> Self::F;
    /// `p[idx[l]]` in the lanes of `m`, 0 elsewhere; reads nothing for the other lanes.
    ///
    /// # Safety
    /// `p + idx[l]` must be readable for every lane of `m`.
    unsafe fn gather(self, p: *const f32, idx: Self::I, m: Self::M) -> Self::F;
}

/// The sum of a block's [`BLOCK`] columns, in `f64`, in the fixed halving order of the
/// [module docs](self) (the same value for every lane width; the `f64` adds cost nothing
/// beside a pass and add no rounding of their own at `f32` precision).
#[inline(always)]
pub(crate) fn reduce<L: Lanes>(l: L, b: &L::Block) -> f64 {
    let mut c = [0.0f32; BLOCK];
    for (k, v) in b.as_ref().iter().enumerate() {
        // SAFETY: vector k fills columns kW .. (k + 1)W of the 16.
        unsafe { l.store(c.as_mut_ptr().add(k * L::W), *v) };
    }
    let mut d = c.map(f64::from);
    let mut half = BLOCK / 2;
    while half > 0 {
        for i in 0..half {
            d[i] += d[i + half];
        }
        half /= 2;
    }
    d[0]
}

/// The lanes of vector `v` of a block whose 16-column mask is `m16` (bit `c` for column `c`).
#[inline(always)]
pub(crate) fn vector_bits<L: Lanes>(m16: u16, v: usize) -> u32 {
    (u32::from(m16) >> (v * L::W)) & first_bits(L::W)
}

/// Lanes `l ≥ n` cleared from `bits` (the lanes of a vector inside a row of `n` columns).
#[inline(always)]
pub(crate) fn first_bits(n: usize) -> u32 {
    if n >= 32 {
        u32::MAX
    } else {
        (1u32 << n) - 1
    }
}

/// A computation written once for every instruction set.
pub trait WithLanes {
    /// What it returns.
    type Output;
    /// Runs it with the lanes `l` (to be marked `#[inline(always)]`, so that it is compiled for
    /// the instruction set [`Isa::run`] chose).
    fn run<L: Lanes>(self, l: L) -> Self::Output;
}

/// An instruction set a kernel can run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Isa {
    /// Plain code, one lane: runs everywhere.
    Scalar,
    /// ARM NEON (AArch64), 4 lanes.
    Neon,
    /// x86-64 AVX2 with FMA, 8 lanes.
    Avx2,
    /// x86-64 AVX-512F, 16 lanes.
    Avx512,
}

impl Isa {
    /// Every variant, slowest first.
    pub const ALL: [Isa; 4] = [Isa::Scalar, Isa::Neon, Isa::Avx2, Isa::Avx512];

    /// Its name on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Neon => "neon",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Lanes per vector.
    pub fn lanes(self) -> usize {
        match self {
            Isa::Scalar => scalar::Scalar::W,
            Isa::Neon => 4,
            Isa::Avx2 => 8,
            Isa::Avx512 => 16,
        }
    }

    /// Whether this CPU runs it.
    pub fn is_available(self) -> bool {
        match self {
            Isa::Scalar => true,
            Isa::Neon => neon::detected(),
            Isa::Avx2 => avx2::detected(),
            Isa::Avx512 => avx512::detected(),
        }
    }

    /// The variants this CPU runs, slowest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL.into_iter().filter(|i| i.is_available()).collect()
    }

    /// The fastest variant this CPU runs (detected once per process).
    pub fn best() -> Isa {
        static BEST: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *BEST.get_or_init(|| {
            Isa::ALL
                .into_iter()
                .rev()
                .find(|i| i.is_available())
                .unwrap_or(Isa::Scalar)
        })
    }

    /// `Ok(self)` when this CPU runs it, else an error naming the variants it does run.
    pub fn check(self) -> Result<Isa> {
        if self.is_available() {
            Ok(self)
        } else {
            let names: Vec<&str> = Isa::available().iter().map(|i| i.name()).collect();
            Err(Error::setting(
                "simd",
                format!(
                    "this CPU does not run the {} kernel (it runs: {})",
                    self.name(),
                    names.join(", ")
                ),
            ))
        }
    }

    /// Runs `k` on this instruction set.
    ///
    /// # Panics
    /// When the CPU does not support it ([`Isa::is_available`]; options are checked before, so
    /// this is a programming error).
    #[inline]
    pub fn run<K: WithLanes>(self, k: K) -> K::Output {
        assert!(
            self.is_available(),
            "{} kernel on a CPU without it",
            self.name()
        );
        match self {
            Isa::Scalar => k.run(scalar::Scalar),
            // SAFETY (all three): the CPU supports the instruction set (asserted above).
            Isa::Neon => unsafe { neon::run(k) },
            Isa::Avx2 => unsafe { avx2::run(k) },
            Isa::Avx512 => unsafe { avx512::run(k) },
        }
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Isa {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Isa, String> {
        Isa::ALL.into_iter().find(|i| i.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Isa::ALL.iter().map(|i| i.name()).collect();
            format!("unknown kernel '{s}' (one of: {})", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs every lane operation on fixed inputs and returns the results as plain numbers.
    struct Exercise;
    impl WithLanes for Exercise {
        type Output = Vec<f64>;
        #[inline(always)]
        fn run<L: Lanes>(self, l: L) -> Vec<f64> {
            let mut out = Vec::new();
            let src: Vec<f32> = (0..64)
                .map(|i| (i as f32 * 0.37 - 5.3).sin() * 7.0)
                .collect();
            let mut k = 0;
            while k + L::W <= 32 {
                // SAFETY: k + W <= 32 < 64.
                let (a, b) = unsafe {
                    (
                        l.load(src.as_ptr().add(k)),
                        l.load(src.as_ptr().add(k + 17)),
                    )
                };
                let m = l.mask(0b1011_0110_1101_0011 >> (k % 16));
                let vals = [
                    l.add(a, b),
                    l.sub(a, b),
                    l.mul(a, b),
                    l.fma(a, b, l.splat(0.1)),
                    l.to_f32(l.floor(a)),
                    l.select(m, a, b),
                    l.keep(m, a),
                    l.add(
                        l.add(l.iota(), l.to_f32(l.iota_i())),
                        l.splat(2.0 * k as f32),
                    ),
                    l.to_f32(l.mul_i(
                        l.add_i(l.floor(b), l.splat_i(3)),
                        l.sub_i(l.floor(a), l.splat_i(2)),
                    )),
                    // SAFETY: indices 0..=49 of 64 values; load_first reads k..k + n <= 3.
                    unsafe {
                        l.gather(src.as_ptr(), l.add_i(l.floor(l.mul(a, a)), l.splat_i(0)), m)
                    },
                    unsafe {
                        l.load_first(src.as_ptr().add(k), 3usize.saturating_sub(k).min(L::W))
                    },
                ];
                for v in vals {
                    let mut buf = [0.0f32; 16];
                    // SAFETY: 16 >= W.
                    unsafe { l.store(buf.as_mut_ptr(), v) };
                    out.extend(buf[..L::W].iter().map(|&x| f64::from(x)));
                }
                out.push(f64::from(l.eq_bits(l.floor(a), l.floor(b)) | 1 << 20));
                out.push(f64::from(l.within_bits(a, l.splat(-2.0), l.splat(3.0))));
                out.push(f64::from(l.first_i(l.floor(b))));
                k += L::W;
            }
            out
        }
    }

    #[test]
    fn every_available_variant_computes_what_the_scalar_one_does() {
        let reference = Isa::Scalar.run(Exercise);
        assert!(!reference.is_empty());
        for isa in Isa::ALL {
            if !isa.is_available() {
                eprintln!(
                    "simd variant {} skipped: not supported by this CPU",
                    isa.name()
                );
                continue;
            }
            // the per-vector bit sets and lane 0 depend on the width; compare lane by lane
            // by running the scalar layout through the same width
            let got = isa.run(Exercise);
            let w = isa.lanes();
            let per_vec = 11 * w + 3;
            let per_scalar = 11 + 3;
            for v in 0..32 / w {
                let chunk = &got[v * per_vec..(v + 1) * per_vec];
                for lane in 0..w {
                    let s = &reference[(v * w + lane) * per_scalar..][..per_scalar];
                    for op in 0..11 {
                        assert_eq!(
                            chunk[op * w + lane].to_bits(),
                            s[op].to_bits(),
                            "{}: op {op} vector {v} lane {lane}",
                            isa.name()
                        );
                    }
                    let bit = |x: f64, l: usize| (x as u32 >> l) & 1;
                    assert_eq!(
                        bit(chunk[11 * w], lane),
                        bit(s[11], 0),
                        "{} eq_bits",
                        isa.name()
                    );
                    assert_eq!(
                        bit(chunk[11 * w + 1], lane),
                        bit(s[12], 0),
                        "{} within",
                        isa.name()
                    );
                }
                assert_eq!(
                    chunk[11 * w + 2],
                    reference[v * w * per_scalar + 13],
                    "{} first_i",
                    isa.name()
                );
            }
        }
    }

    #[test]
    fn reduce_is_the_same_for_every_width() {
        struct Sum(Vec<f32>);
        impl WithLanes for Sum {
            type Output = u64;
            #[inline(always)]
            fn run<L: Lanes>(self, l: L) -> u64 {
                let mut b = l.zero_block();
                for (k, v) in b.as_mut().iter_mut().enumerate() {
                    // SAFETY: 16 values, vector k reads kW .. (k + 1)W.
                    *v = unsafe { l.load(self.0.as_ptr().add(k * L::W)) };
                }
                reduce(l, &b).to_bits()
            }
        }
        let vals: Vec<f32> = (0..16)
            .map(|i| 1.0 / (i as f32 + 0.3) * if i % 3 == 0 { -1e3 } else { 1.0 })
            .collect();
        let want = Isa::Scalar.run(Sum(vals.clone()));
        for isa in Isa::available() {
            assert_eq!(isa.run(Sum(vals.clone())), want, "{}", isa.name());
        }
    }

    #[test]
    fn names_round_trip_and_the_best_is_available() {
        for isa in Isa::ALL {
            assert_eq!(isa.name().parse::<Isa>().unwrap(), isa);
        }
        assert!("sse9".parse::<Isa>().is_err());
        assert!(Isa::best().is_available());
        assert!(Isa::Scalar.check().is_ok());
        for isa in Isa::ALL {
            assert_eq!(isa.check().is_ok(), isa.is_available());
        }
    }
}
