//! Pressure gradient, (p_i + p_j) form (METHOD C.1):
//!
//! ```text
//! (du_i/dt)^p = −(1/ρ_i) Σ_j (p_i + p_j) ∇_i W_ij V_j = −(1/ρ_i) Σ_j (p_i + p_j) F r_ij V_j
//! ```
//!
//! Only neighbour volumes enter, so no ρ_j appears (suited to high density ratios), and
//! m_i a_i = −Σ_j V_i V_j (p_i + p_j) ∇_i W_ij is antisymmetric: momentum is conserved.
//! There is no artificial viscosity.

use crate::simd::Real;

/// Scalar factor of r_ij in one pair's contribution to ρ_i (du_i/dt)^p:
/// `−(p_i + p_j) F V_j`; multiply by the components of r_ij and divide the row sum by ρ_i.
#[inline(always)]
pub fn pair<T: Real>(p_i: T, p_j: T, vol_j: T, grad_factor: T) -> T {
    -(p_i + p_j) * vol_j * grad_factor
}
