//! Density diffusion (δ-SPH, Molteni & Colagrossi 2009; METHOD B.2):
//!
//! ```text
//! D_i = δ h c_i Σ_j 2 (ρ_j − ρ_i) (r_ji · ∇_i W_ij) / (r_ij² + ε h²) V_j   (ε: see viscosity)
//!     = 2 δ h c_i Σ_j (ρ_j − ρ_i) (−s_ij) V_j,    s_ij = F r_ij² / (r_ij² + ε h²) ≤ 0
//! ```
//!
//! This is δ h c ∇²ρ with the Brookshaw/Morris Laplacian. Single-phase form: the multiphase
//! model replaces `ρ_j − ρ_i` by the difference of the EoS density increments (METHOD B.3),
//! which is the same expression for same-phase pairs. Wall neighbours take part with the
//! density of their extrapolated pressure (METHOD K.18).

use crate::simd::Real;

/// Default δ (Antuono 2010; Marrone 2011; DualSPHysics default).
pub const DEFAULT_DELTA: f64 = 0.1;

/// Diffusion coefficient 2 δ h c_i [m²/s] of particle i.
#[inline]
pub fn coefficient(delta: f64, h_m: f64, sound_speed_m_s: f32) -> f32 {
    (2.0 * delta * h_m * sound_speed_m_s as f64) as f32
}

/// One pair's contribution to D_i [kg/(m^3 s)]: `coef_i` = 2 δ h c_i, `s_ij` as above.
#[inline(always)]
pub fn pair<T: Real>(coef_i: T, rho_i: T, rho_j: T, vol_j: T, s_ij: T) -> T {
    coef_i * (rho_j - rho_i) * vol_j * (-s_ij)
}
