//! Run-time choice of vector instructions for the hot loops, and the minimum image they use.
//!
//! A hot loop is written over plain arrays (the compiler vectorises it), compiled once per
//! instruction set with `#[target_feature]`, and the widest the CPU supports is chosen at run time
//! by [`Isa::detect`]. No fused multiply–add is enabled, so every variant computes exactly what
//! the scalar code does, bit for bit.

use crate::geometry::{PeriodicBox, Real, minimum_image, sub};

/// Which vector instructions the hot loops are compiled for, chosen once at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// x86-64 with AVX-512F (8 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// x86-64 with AVX2 (4 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// Whatever the crate is compiled for.
    Portable,
}

impl Isa {
    /// The widest instruction set of this CPU.
    pub(crate) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Width of one vector register of this instruction set, in bits (the baseline's: 128 on
    /// x86-64 and on most other targets).
    pub(crate) fn register_bits(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => 512,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => 256,
            Isa::Portable => 128,
        }
    }
}

/// Runs `f` compiled for the widest instruction set of this CPU (AVX-512F, AVX2 or the crate's
/// baseline, as the force kernel is): `f` and what it calls are inlined into a copy of it built with
/// that set's features, so their loops vectorize to its width. Give it an `#[inline(always)]`
/// closure over `#[inline(always)]` functions. No fused multiply–add is enabled, so every copy
/// computes the same bits.
#[inline(always)]
pub fn vectorized<R>(f: impl FnOnce() -> R) -> R {
    match Isa::detect() {
        // SAFETY: `Isa::detect` returns these variants only after `is_x86_feature_detected!`
        // confirmed the instruction set on this CPU.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { compiled::avx512(f) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { compiled::avx2(f) },
        Isa::Portable => f(),
    }
}

/// The copies of [`vectorized`].
#[cfg(target_arch = "x86_64")]
mod compiled {
    #[target_feature(enable = "avx512f")]
    pub(super) fn avx512<R>(f: impl FnOnce() -> R) -> R {
        f()
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn avx2<R>(f: impl FnOnce() -> R) -> R {
        f()
    }
}

/// Minimum image in x and y ([`crate::geometry::minimum_image`]), with the inverse lengths
/// precomputed, in the kernel's floating-point type.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MinImage<T> {
    lx: T,
    ly: T,
    inv_lx: T,
    inv_ly: T,
}

impl<T: Real> MinImage<T> {
    /// The minimum image of `cell`.
    pub(crate) fn new(cell: &PeriodicBox) -> MinImage<T> {
        let f = T::from_f64;
        MinImage { lx: f(cell.lx), ly: f(cell.ly), inv_lx: f(1.0 / cell.lx), inv_ly: f(1.0 / cell.ly) }
    }

    /// Minimum image of a separation `d` (z unchanged).
    #[inline(always)]
    pub(crate) fn image(self, d: [T; 3]) -> [T; 3] {
        [minimum_image(d[0], self.lx, self.inv_lx), minimum_image(d[1], self.ly, self.inv_ly), d[2]]
    }

    /// Minimum-image separation `r_b − r_a`.
    #[inline(always)]
    pub(crate) fn sep(self, a: [T; 3], b: [T; 3]) -> [T; 3] {
        self.image(sub(b, a))
    }
}
