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

/// `x^n` for `n ≥ 1` as the product `((x·x)·x)·…` taken left to right, as a loop of `n − 1`
/// multiplications would, but straight-line for `n ≤ 8`: the rate loop calls it once per
/// chunk of neighbours with a run-time `n`, and a loop there stalls the pass on its branch
/// and its chain (measured: a fifth of the shifting pass's samples).
#[inline(always)]
pub fn power_left_to_right<T: Real>(x: T, n: u32) -> T {
    let x2 = x * x;
    match n {
        0 | 1 => x,
        2 => x2,
        3 => x2 * x,
        4 => x2 * x * x,
        5 => x2 * x * x * x,
        6 => x2 * x * x * x * x,
        7 => x2 * x * x * x * x * x,
        8 => x2 * x * x * x * x * x * x,
        _ => (2..n).fold(x2, |acc, _| acc * x),
    }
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
mod tests {
    use super::*;

    #[test]
    fn power_is_the_left_to_right_product_bit_for_bit() {
        for x in [0.0f32, 0.3, 0.999, 1.7, 3.1e-3] {
            for n in 1..=10u32 {
                let mut looped = x;
                for _ in 1..n {
                    looped *= x;
                }
                assert_eq!(
                    power_left_to_right(x, n).to_bits(),
                    looped.to_bits(),
                    "{x}^{n}"
                );
                let lanes = power_left_to_right(Lane::splat(x), n).to_array();
                assert!(
                    lanes.iter().all(|v| v.to_bits() == looped.to_bits()),
                    "{x}^{n}"
                );
            }
        }
    }
}
