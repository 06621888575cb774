//! Laminar viscosity, Morris (1997) form with a harmonic-mean viscosity (METHOD C.2):
//!
//! ```text
//! (du_i/dt)^visc = (2/ρ_i) Σ_j μ̄_ij V_j (r_ij · ∇_i W_ij) / (r_ij² + ε h²) u_ij
//!                = (2/ρ_i) Σ_j μ̄_ij V_j s_ij u_ij,      μ̄_ij = 2 μ_i μ_j / (μ_i + μ_j)
//! ```
//!
//! With μ_i = μ_j this is exactly Morris' term; the harmonic mean gives continuity of shear
//! stress at a viscosity jump. A wall neighbour contributes with its ghost velocity
//! `2 u_w − ũ_w` (Adami 2012, no-slip) and μ_j = μ_i.

use crate::simd::Real;

/// ε in the `r² + ε h²` regularisation of the Morris and Brookshaw operators.
///
/// Zero on purpose. The classic ε = 0.01 keeps `(r·∇W)/r²` finite as r → 0; written with the
/// gradient factor F it is `F r²/r² = F`, finite already, so ε only biases the operator: on a
/// regular lattice the discrete Laplacian of x² is 3.7 % low at h/Δx = 1.3 and 1.5 % low at 2.0
/// with ε = 0.01, against 2.6 % and 0.1 % with ε = 0 (measured, 2D). Padding lanes (r = 0)
/// are kept at zero by a floor on the denominator instead.
pub const SINGULARITY_EPS: f32 = 0.0;

/// Harmonic mean 2 μ_i μ_j / (μ_i + μ_j) [Pa s]; zero when both are zero.
#[inline(always)]
pub fn harmonic_mean<T: Real>(mu_i: T, mu_j: T) -> T {
    T::splat(2.0) * mu_i * mu_j / (mu_i + mu_j).maximum(T::splat(f32::MIN_POSITIVE))
}

/// Scalar factor of u_ij in one pair's contribution to ρ_i (du_i/dt)^visc: `2 μ̄_ij V_j s_ij`.
#[inline(always)]
pub fn pair<T: Real>(mu_i: T, mu_j: T, vol_j: T, s_ij: T) -> T {
    T::splat(2.0) * harmonic_mean(mu_i, mu_j) * vol_j * s_ij
}
