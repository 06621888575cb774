//! Pressure gradient (method.md C.1), two forms selectable by `physics.pressure_gradient`.
//!
//! `sum`, the δ-SPH / Colagrossi–Landrini form:
//!
//! ```text
//! (du_i/dt)^p = −(1/ρ_i) Σ_j (p_i + p_j) ∇_i W_ij V_j = −(1/ρ_i) Σ_j (p_i + p_j) F r_ij V_j
//! ```
//!
//! `hu_adams` (Hu & Adams 2006), with the density-weighted inter-particle pressure:
//!
//! ```text
//! (du_i/dt)^p = −(1/m_i) Σ_j (V_i² + V_j²) p̃_ij ∇_i W_ij,   p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j)
//! ```
//!
//! Both are antisymmetric in i and j, so momentum is conserved, and neither has artificial
//! viscosity. Why `hu_adams` at a density jump: for V_i = V_j, p̃_ij − p_i = ρ_i (p_j − p_i)/(ρ_i + ρ_j),
//! so a pair contributes `−2 (p_j − p_i)/(ρ_i + ρ_j) ∇W V_j`: the pressure difference is divided
//! by the pair's mean density, not by ρ_i. In a stratified fluid at rest `∇p/ρ = g` is continuous
//! while `∇p` jumps by (ρ_1 − ρ_2) g, so a light particle next to the heavy phase sees a gradient
//! of order g instead of (ρ_1/ρ_2) g. For a wall neighbour, ρ_j is taken as ρ_i (the wall acts as
//! the owner's own phase), which recovers the `sum` form against walls.
//!
//! Hydrostatic continuation across an interface (`physics.hydrostatic_interface`, with gravity
//! and several phases; applied where the rate loop forms the pair): the neighbour's pressure
//! enters as `p_j − ½(ρ_i − ρ_j) g·r_ij`, its pressure continued through the owner's phase to
//! the pair midpoint. At rest under gravity a heavy particle then sees a light neighbour as
//! heavy fluid would weigh there, and vice versa; for a same-phase pair the term vanishes to
//! first order. It is symmetric in i and j, so the pair force stays antisymmetric.
//!
//! Reference pressure (`physics.momentum_pressure`): every pressure enters as p − p_ref, with
//! p_ref = 0 (`absolute`, the default) or the background pressure p_b (`gauge`). A constant p_ref
//! adds `2 p_ref Σ_j ∇_i W_ij V_j / ρ_i` to the `sum` form, the kernel sum's zero-order error
//! times the pressure: zero in a perfect lattice, a push towards order elsewhere, and 1000 times
//! stronger on a light phase of ρ = 1 than on water. `gauge` removes that push and keeps the pair
//! forces antisymmetric (one p_ref for every pair); the EoS, the walls and the outlets still see
//! the absolute pressure.
//!
//! Tensile-instability control (Sun et al. 2018, `physics.tensile_instability_control`): an owner
//! with p_i − p_ref < 0 uses (p_j − p_i) in place of (p_i + p_j), i.e. its own pressure enters
//! with the opposite sign: first-order consistent, not conservative. With `absolute` and a
//! sufficient background pressure it never triggers; with `gauge` the pressure sits near p_ref
//! and it switches a large, changing share of the owners (most of a 1:1000 pipe's light phase
//! at times, docs/notebook/turbulence.md, "The gauge momentum pressure").

use crate::simd::Real;

/// Pressure-gradient form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PressureGradient {
    /// −(1/ρ_i) Σ (p_i + p_j) ∇W V_j.
    #[default]
    Sum,
    /// −(1/m_i) Σ (V_i² + V_j²) p̃_ij ∇W.
    HuAdams,
}

/// The owner's pressure as it enters its pairs: −p_i when tensile-instability control applies
/// (`tic` and p_i < 0), p_i otherwise.
#[inline]
pub fn owner_pressure(p_i: f32, tic: bool) -> f32 {
    if tic && p_i < 0.0 {
        -p_i
    } else {
        p_i
    }
}

/// Scalar factor of r_ij in one pair's contribution to ρ_i (du_i/dt)^p; multiply by the
/// components of r_ij and divide the row sum by ρ_i. `p_i` comes from [`owner_pressure`];
/// `wall` is negative for a wall neighbour (the record's viscosity marker).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn pair<T: Real>(
    form: PressureGradient,
    p_i: T,
    p_j: T,
    rho_i: T,
    rho_j: T,
    vol_i: T,
    vol_j: T,
    wall: T,
    grad_factor: T,
) -> T {
    match form {
        PressureGradient::Sum => -(p_i + p_j) * vol_j * grad_factor,
        PressureGradient::HuAdams => {
            let rho_j = wall.negative_select(rho_i, rho_j);
            let p_pair = (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j);
            // ρ_i/m_i = 1/V_i: the row is divided by ρ_i afterwards.
            -(vol_i * vol_i + vol_j * vol_j) / vol_i * p_pair * grad_factor
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hu_adams_equals_sum_for_equal_densities_and_volumes() {
        for (p_i, p_j) in [(1.0e4f32, 1.2e4f32), (-50.0, 300.0)] {
            let at = |form| pair(form, p_i, p_j, 1000.0, 1000.0, 1e-6, 1e-6, 1.0, -3.0);
            let (a, b) = (at(PressureGradient::Sum), at(PressureGradient::HuAdams));
            assert!((a - b).abs() <= 1e-6 * a.abs(), "{a} vs {b}");
        }
    }

    #[test]
    fn hu_adams_divides_a_cross_phase_difference_by_the_mean_density() {
        // Light owner (ρ = 1) above water (ρ = 1000): the water's extra pressure reaches the
        // owner weighted by 2ρ_i/(ρ_i + ρ_j), not in full.
        let (p_i, dp) = (2000.0f32, 10.0f32);
        let diff = |form| {
            pair(form, p_i, p_i + dp, 1.0, 1000.0, 1.0, 1.0, 1.0, -1.0)
                - pair(form, p_i, p_i, 1.0, 1000.0, 1.0, 1.0, 1.0, -1.0)
        };
        let sum = diff(PressureGradient::Sum);
        let hu = diff(PressureGradient::HuAdams);
        assert!((sum - dp).abs() < 1e-3);
        assert!((hu - 2.0 * dp / 1001.0).abs() < 1e-3, "{hu}");
        // A wall neighbour acts as the owner's own phase.
        let wall = pair(
            PressureGradient::HuAdams,
            p_i,
            p_i + dp,
            1.0,
            1000.0,
            1.0,
            1.0,
            -1.0,
            -1.0,
        );
        assert!((wall - (2.0 * p_i + dp)).abs() < 1e-2, "{wall}");
    }

    #[test]
    fn tensile_control_flips_only_negative_owner_pressure() {
        assert_eq!(owner_pressure(-5.0, true), 5.0);
        assert_eq!(owner_pressure(-5.0, false), -5.0);
        assert_eq!(owner_pressure(5.0, true), 5.0);
    }
}
