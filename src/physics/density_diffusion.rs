//! Density diffusion (δ-SPH, Molteni & Colagrossi 2009; method.md B.2):
//!
//! ```text
//! D_i = δ h c_i Σ_j 2 (ρ_j − ρ_i) (r_ji · ∇_i W_ij) / (r_ij² + ε h²) V_j   (ε: see viscosity)
//!     = 2 δ h c_i Σ_j (ρ_j − ρ_i) (−s_ij) V_j,    s_ij = F r_ij² / (r_ij² + ε h²) ≤ 0
//! ```
//!
//! This is δ h c ∇²ρ with the Brookshaw/Morris Laplacian. Across an interface ρ jumps by up to
//! a factor of 1000, so the multiphase model (Zheng & Chen 2019; the paper's eq. 1; method.md B.3)
//! diffuses the EoS density increment instead: `ρ_j − ρ_i` becomes
//!
//! ```text
//! δρ_j^(i) − δρ_i = EoS_k(i)^{-1}(p_j) − ρ_i        (the neighbour's pressure seen through i's EoS)
//!                 = (p_j − p_i) / c_i²              (linear EoS)
//! ```
//!
//! For a same-phase neighbour `EoS_k(i)^{-1}(p_j) = ρ_j`, so the term is exactly δ-SPH; across
//! phases it diffuses pressure, which is continuous at the interface, so the density jump is
//! not smeared and no mass is pumped from one phase to the other at rest. Wall neighbours take
//! part through their extrapolated pressure (method.md K.18). [`Form`] selects, per owner, how the
//! neighbour's target density is formed; `molteni_colagrossi` keeps ρ_j across phases (the
//! simpler method that smears the interface).
//!
//! Hydrostatic correction (`hydrostatic_correction`, default on, only with gravity; Fourtakas
//! et al. 2019's idea in pressure form): p_j is replaced by `p_j + ρ̄_ij g·r_ij` (ρ̄_ij the pair's
//! mean density, walls counted as the owner's phase), so a fluid at hydrostatic rest has no
//! diffusion flux even across the kinked pressure profile of an interface.

use super::eos::{Eos, EosKind};
use crate::simd::Real;

/// Default δ (Antuono 2010; Marrone 2011; DualSPHysics default).
pub const DEFAULT_DELTA: f64 = 0.1;

/// How the owner i turns a neighbour's state into the density it compares ρ_i with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Form {
    /// ρ_j itself (Molteni & Colagrossi, also across phases).
    Density,
    /// ρ_i + (p_j − p_i)/c_i²: the Zheng–Chen increment with a linear EoS.
    LinearPressure {
        /// 1/c_i² [s²/m²].
        inv_c2: f32,
    },
    /// ρ0_i [1 + (p_j − p_b)/B_i]^{1/γ_i}: the Zheng–Chen increment with a Tait EoS.
    TaitPressure {
        /// ρ0_i [kg/m^3].
        rho0: f32,
        /// Background pressure [Pa].
        p_b: f32,
        /// 1/B_i [1/Pa].
        inv_b: f32,
        /// 1/γ_i.
        inv_gamma: f32,
    },
}

impl Form {
    /// The Zheng–Chen form for an owner whose phase has equation of state `eos`.
    pub fn zheng_chen(eos: &Eos) -> Form {
        let c2 = eos.sound_speed_m_s * eos.sound_speed_m_s;
        match eos.kind {
            EosKind::Linear => Form::LinearPressure { inv_c2: 1.0 / c2 },
            EosKind::Tait { gamma } => Form::TaitPressure {
                rho0: eos.rest_density_kg_m3,
                p_b: eos.background_pressure_pa,
                inv_b: gamma / (eos.rest_density_kg_m3 * c2),
                inv_gamma: 1.0 / gamma,
            },
        }
    }
}

/// The difference between the density particle i compares ρ_i with, for a neighbour of
/// density `rho_j` and pressure `p_j`, and ρ_i. The linear form never forms ρ_i + Δ: for a
/// light phase Δ/ρ_i is below f32 resolution.
#[inline(always)]
pub fn difference<T: Real>(form: &Form, rho_i: T, p_i: T, rho_j: T, p_j: T) -> T {
    match *form {
        Form::Density => rho_j - rho_i,
        Form::LinearPressure { inv_c2 } => (p_j - p_i) * T::splat(inv_c2),
        Form::TaitPressure {
            rho0,
            p_b,
            inv_b,
            inv_gamma,
        } => {
            let base =
                (T::splat(1.0) + (p_j - T::splat(p_b)) * T::splat(inv_b)).maximum(T::splat(0.0));
            T::splat(rho0) * base.power(inv_gamma) - rho_i
        }
    }
}

/// Diffusion coefficient 2 δ h c_i [m²/s] of particle i.
#[inline]
pub fn coefficient(delta: f64, h_m: f64, sound_speed_m_s: f32) -> f32 {
    (2.0 * delta * h_m * sound_speed_m_s as f64) as f32
}

/// One pair's contribution to D_i [kg/(m^3 s)]: `coef_i` = 2 δ h c_i, `difference` from
/// [`difference`], `s_ij` as above.
#[inline(always)]
pub fn pair<T: Real>(coef_i: T, difference: T, vol_j: T, s_ij: T) -> T {
    coef_i * difference * vol_j * (-s_ij)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_phase_difference_is_the_density_difference() {
        for kind in [EosKind::Linear, EosKind::Tait { gamma: 7.0 }] {
            let eos = Eos {
                kind,
                rest_density_kg_m3: 1000.0,
                sound_speed_m_s: 20.0,
                background_pressure_pa: 1.0e4,
            };
            let form = Form::zheng_chen(&eos);
            for (rho_i, rho_j) in [(1000.0f64, 1001.0f64), (998.5, 1000.2), (1003.0, 997.0)] {
                let d = difference(
                    &form,
                    rho_i as f32,
                    eos.pressure(rho_i) as f32,
                    rho_j as f32,
                    eos.pressure(rho_j) as f32,
                );
                let want = (rho_j - rho_i) as f32;
                assert!((d - want).abs() < 2e-3, "{kind:?}: {d} vs {want}");
            }
        }
    }

    #[test]
    fn light_phase_difference_keeps_its_precision() {
        // Air (ρ0 = 1, c² = 10⁵) one row above another in hydrostatic equilibrium: Δp = 0.0245 Pa.
        let form = Form::LinearPressure { inv_c2: 1.0e-5 };
        let d = difference(&form, 1.0f32, 2049.0, 1.0, 2049.0 - 0.0245);
        assert!((d / -2.45e-7 - 1.0).abs() < 2e-2, "{d}");
    }

    #[test]
    fn cross_phase_difference_follows_pressure_not_density() {
        // Water (i) next to air at the same pressure: no diffusion across the interface.
        let p = 1.0e4;
        let form = Form::LinearPressure {
            inv_c2: 1.0 / 400.0,
        };
        let d = difference(&form, 1000.0f32, p, 1.2f32, p);
        assert_eq!(d, 0.0);
        assert_eq!(pair(1.0f32, d, 1.0, -1.0), 0.0);
        // Plain δ-SPH would pull the water density towards the air's.
        let plain = difference(&Form::Density, 1000.0f32, p, 1.2, p);
        assert!(pair(1.0f32, plain, 1.0, -1.0) < -900.0);
    }
}
