//! Continuity equation in volume form (method.md B.1):
//!
//! ```text
//! dρ_i/dt = ρ_i Σ_j u_ij · ∇_i W_ij V_j + D_i,     ∇_i W_ij = F(r_ij) r_ij
//! ```
//!
//! The volume form (Colagrossi & Landrini 2003) uses the neighbour's volume V_j = m_j/ρ_j, not
//! its mass, so a heavy neighbour does not inject its mass into a light particle's density
//! rate. For a wall neighbour u_j is the prescribed wall velocity (no penetration). The
//! diffusion term D_i is in [`density_diffusion`](super::density_diffusion).

use crate::simd::Real;

/// One pair's contribution to dρ_i/dt [kg/(m^3 s)]:
/// `rho_i` ρ_i, `vol_j` V_j, `grad_factor` F(r_ij), `u_ij_dot_r_ij` (u_i − u_j)·(r_i − r_j).
#[inline(always)]
pub fn pair<T: Real>(rho_i: T, vol_j: T, grad_factor: T, u_ij_dot_r_ij: T) -> T {
    rho_i * vol_j * grad_factor * u_ij_dot_r_ij
}
