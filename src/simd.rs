//! SIMD lanes for the pair sums, and the [`Real`] trait that lets one formula serve both the
//! scalar reference and the lane version.
//!
//! `wide` picks its instruction set at compile time: with AVX enabled (the workspace builds
//! with `-C target-cpu=native`, see `.cargo/config.toml`) an [`f32x8`](wide::f32x8) is one
//! 256-bit register, otherwise two SSE halves. `wide` has no gather, so neighbour data are
//! loaded lane by lane into stack arrays and converted with [`lane`]. No `mul_add` or
//! approximate reciprocal is used, so a lane and its scalar twin round the same way up to the
//! order of the final reduction.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// The lane type of every vectorised pair sum.
pub type Lane = wide::f32x8;

/// Number of `f32` lanes in [`Lane`]; neighbour rows are padded to a multiple of it.
pub const LANES: usize = 8;

/// Builds a lane from eight scalars.
#[inline(always)]
pub fn lane(values: [f32; LANES]) -> Lane {
    Lane::new(values)
}

/// The instruction-set extensions this binary was compiled to use that the running CPU lacks.
/// The workspace builds for the CPU it is built on (`-C target-cpu=native`), so a binary
/// carried to an older machine (a cluster's compute node, built on its login node) would die
/// on its first such instruction; the command line checks this first and says what to do.
pub fn missing_cpu_features() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut missing = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! check {
            ($($feature:tt),* $(,)?) => {
                $(
                    if cfg!(target_feature = $feature)
                        && !std::arch::is_x86_feature_detected!($feature)
                    {
                        missing.push($feature);
                    }
                )*
            };
        }
        check!(
            "sse3", "ssse3", "sse4.1", "sse4.2", "popcnt", "avx", "avx2", "fma", "bmi1", "bmi2",
            "lzcnt", "f16c", "avx512f", "avx512vl", "avx512bw", "avx512dq", "avx512cd",
        );
    }
    missing
}

/// Arithmetic shared by `f32` (scalar references) and [`Lane`] (vector kernels).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// The value `v` (in every lane).
    fn splat(v: f32) -> Self;
    /// Lane-wise maximum.
    fn maximum(self, other: Self) -> Self;
    /// Lane-wise minimum.
    fn minimum(self, other: Self) -> Self;
    /// Lane-wise square root.
    fn square_root(self) -> Self;
    /// Lane-wise `if self < 0 { if_negative } else { otherwise }`.
    fn negative_select(self, if_negative: Self, otherwise: Self) -> Self;
    /// Lane-wise `self^e` for `self ≥ 0`.
    fn power(self, e: f32) -> Self;
}

impl Real for f32 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn maximum(self, other: Self) -> Self {
        self.max(other)
    }
    #[inline(always)]
    fn minimum(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline(always)]
    fn square_root(self) -> Self {
        self.sqrt()
    }
    #[inline(always)]
    fn negative_select(self, if_negative: Self, otherwise: Self) -> Self {
        if self < 0.0 {
            if_negative
        } else {
            otherwise
        }
    }
    #[inline(always)]
    fn power(self, e: f32) -> Self {
        self.powf(e)
    }
}

impl Real for Lane {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Lane::splat(v)
    }
    #[inline(always)]
    fn maximum(self, other: Self) -> Self {
        self.max(other)
    }
    #[inline(always)]
    fn minimum(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline(always)]
    fn square_root(self) -> Self {
        self.sqrt()
    }
    #[inline(always)]
    fn negative_select(self, if_negative: Self, otherwise: Self) -> Self {
        self.simd_lt(Lane::ZERO).bitselect(if_negative, otherwise)
    }
    #[inline(always)]
    fn power(self, e: f32) -> Self {
        self.powf_simd(Lane::splat(e))
    }
}

#[cfg(test)]
mod cpu_tests {
    use super::*;

    #[test]
    fn this_machine_has_every_extension_the_tests_were_built_for() {
        // The tests run here, so nothing they were compiled to use can be missing.
        assert_eq!(missing_cpu_features(), Vec::<&str>::new());
    }
}
