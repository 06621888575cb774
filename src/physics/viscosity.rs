//! Laminar viscosity, Morris (1997) form with a harmonic-mean viscosity (method.md C.2):
//!
//! ```text
//! (du_i/dt)^visc = (2/ρ_i) Σ_j μ̄_ij V_j (r_ij · ∇_i W_ij) / (r_ij² + ε h²) u_ij
//!                = (2/ρ_i) Σ_j μ̄_ij V_j s_ij u_ij,      μ̄_ij = 2 μ_i μ_j / (μ_i + μ_j)
//! ```
//!
//! With μ_i = μ_j this is exactly Morris' term; the harmonic mean gives continuity of shear
//! stress at a viscosity jump. A wall neighbour contributes with its ghost velocity
//! `2 u_w − ũ_w` (Adami 2012, no-slip) and μ_j = μ_i.
//!
//! Interface viscosity (`physics.interface_viscosity`, an option): the harmonic mean is the
//! series viscosity of the pair only when the interface lies at the pair's midpoint. With
//! `distance_weighted`, a cross-phase fluid pair uses the series viscosity of the two
//! segments of r_ij on either side of the interface,
//!
//! ```text
//! μ̄_ij = (d_i + d_j) / (d_i/μ_i + d_j/μ_j) = μ_i μ_j / (w_i μ_j + w_j μ_i),   w_i = d_i/(d_i + d_j)
//! d_i  = max(0, min_f |r_i − r_f| − Δx/2)   over i's neighbours f of another phase
//! ```
//!
//! d_i is i's distance to the interface, placed half a particle spacing beyond the nearest
//! particle of another phase ([`interface_distances`]; exact for a layered lattice). Over a
//! flat interface the fraction of any pair's segment lying in phase i is d_i/(d_i + d_j)
//! whatever the pair's direction, so the fractions need normal distances only. With
//! d_i = d_j (w_i = ½) this is the harmonic mean; it is symmetric in i and j, so momentum is
//! conserved. Same-phase pairs, wall pairs and pairs whose d_i + d_j is zero or undefined
//! keep w_i = ½ ([`pair_weight`]). Why: a film particle 1.5 Δx from the interface paired with
//! a core particle 0.5 Δx beyond it sees 2 μ_2 with the harmonic mean but (4/3) μ_2 in
//! series (μ_1 ≫ μ_2): the film's last row shears too little. Caution: the mean lies between
//! μ_i and μ_j, so a light particle with d_i → 0 paired with a far dense one sees up to μ_1;
//! the time step still uses max μ_k/ρ0_k.

use crate::physics::pairs::{MU, PARTICLE_CHUNK};
use crate::physics::NeighbourPass;
use crate::simd::Real;
use rayon::prelude::*;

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

/// Weight of the owner's side in the harmonic mean (w_i = w_j).
pub const HARMONIC_WEIGHT: f32 = 0.5;

/// How a cross-phase fluid pair averages the two viscosities.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InterfaceViscosity {
    /// The harmonic mean 2 μ_i μ_j / (μ_i + μ_j) (interface at the pair midpoint).
    #[default]
    Harmonic,
    /// The series viscosity of the pair's two segments, split at the interface by the
    /// particles' interface distances (see the module docs).
    DistanceWeighted,
}

/// Series viscosity μ_i μ_j / (w_i μ_j + (1 − w_i) μ_i) [Pa s] with the owner's segment
/// fraction `w_i` (w_i = ½: the harmonic mean); zero when both are zero.
#[inline(always)]
pub fn weighted_mean<T: Real>(mu_i: T, mu_j: T, w_i: T) -> T {
    let w_j = T::splat(1.0) - w_i;
    mu_i * mu_j / (w_i * mu_j + w_j * mu_i).maximum(T::splat(f32::MIN_POSITIVE))
}

/// The owner's segment fraction w_i = d_i/(d_i + d_j) of a cross-phase fluid pair from the
/// interface distances [m]; ½ (the harmonic mean) when d_i + d_j is zero or not finite.
#[inline]
pub fn pair_weight(d_i_m: f32, d_j_m: f32) -> f32 {
    let sum_m = d_i_m + d_j_m;
    if sum_m > 0.0 && sum_m.is_finite() {
        d_i_m / sum_m
    } else {
        HARMONIC_WEIGHT
    }
}

/// Scalar factor of u_ij in one pair's contribution to ρ_i (du_i/dt)^visc: `2 μ̄_ij V_j s_ij`.
#[inline(always)]
pub fn pair<T: Real>(mu_i: T, mu_j: T, vol_j: T, s_ij: T) -> T {
    pair_with_mean(harmonic_mean(mu_i, mu_j), vol_j, s_ij)
}

/// [`pair`] with the pair viscosity μ̄_ij [Pa s] given.
#[inline(always)]
pub fn pair_with_mean<T: Real>(mu_bar: T, vol_j: T, s_ij: T) -> T {
    T::splat(2.0) * mu_bar * vol_j * s_ij
}

/// Interface distance d_i [m] of every particle, indexed by particle: the distance to the
/// nearest neighbour of another fluid phase within the kernel support, less Δx/2, floored at
/// zero; infinite for walls and for particles with no such neighbour.
pub fn interface_distances<const D: usize>(inputs: &NeighbourPass<'_, D>, out: &mut Vec<f32>) {
    let p = inputs.particles;
    let half_dx_m = 0.5 * inputs.model.dx_m as f32;
    let support_m = inputs.model.kernel.support_m() as f32;
    out.clear();
    out.par_extend(
        (0..p.len())
            .into_par_iter()
            .with_min_len(PARTICLE_CHUNK)
            .map(|i| {
                if inputs.records[i].head[MU] < 0.0 {
                    return f32::INFINITY;
                }
                let mut nearest2_m2 = support_m * support_m;
                let mut found = false;
                for &f in inputs.neighbours.row(i) {
                    let f = f as usize;
                    if inputs.records[f].head[MU] < 0.0 || p.phase[f] == p.phase[i] {
                        continue;
                    }
                    let r2_m2: f32 = (0..D)
                        .map(|a| {
                            let x =
                                inputs.periodicity.delta(p.pos_m[a][i], p.pos_m[a][f], a) as f32;
                            x * x
                        })
                        .sum();
                    if r2_m2 < nearest2_m2 {
                        nearest2_m2 = r2_m2;
                        found = true;
                    }
                }
                if found {
                    (nearest2_m2.sqrt() - half_dx_m).max(0.0)
                } else {
                    f32::INFINITY
                }
            }),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_mean_is_harmonic_at_equal_distances() {
        let (mu_1, mu_2) = (1e-3f32, 1e-6f32);
        let w = pair_weight(0.5, 0.5);
        assert_eq!(w, HARMONIC_WEIGHT);
        let (a, b) = (weighted_mean(mu_1, mu_2, w), harmonic_mean(mu_1, mu_2));
        assert!((a - b).abs() <= 1e-6 * b, "{a} vs {b}");
    }

    #[test]
    fn weighted_mean_is_the_series_viscosity_and_symmetric() {
        let (mu_1, mu_2) = (1e-3f32, 1e-6f32);
        // Film particle 1.5 Δx from the interface, core particle 0.5 Δx beyond it.
        let (d_film, d_core) = (1.5f32, 0.5f32);
        let series = (d_film + d_core) / (d_film / mu_2 + d_core / mu_1);
        let film = weighted_mean(mu_2, mu_1, pair_weight(d_film, d_core));
        let core = weighted_mean(mu_1, mu_2, pair_weight(d_core, d_film));
        assert!((film - series).abs() <= 1e-6 * series, "{film} vs {series}");
        assert!((film - core).abs() <= 1e-6 * series, "{film} vs {core}");
        // About 4/3 μ_2, against 2 μ_2 for the harmonic mean.
        assert!((film / mu_2 - 4.0 / 3.0).abs() < 2e-3, "{}", film / mu_2);
    }

    #[test]
    fn undefined_distances_fall_back_to_the_harmonic_weight() {
        assert_eq!(pair_weight(0.0, 0.0), HARMONIC_WEIGHT);
        assert_eq!(pair_weight(f32::INFINITY, 1.0), HARMONIC_WEIGHT);
        assert_eq!(pair_weight(f32::INFINITY, f32::INFINITY), HARMONIC_WEIGHT);
        assert_eq!(pair_weight(0.0, 2.0), 0.0);
        // Zero viscosities stay finite.
        assert_eq!(weighted_mean(0.0f32, 0.0, 0.5), 0.0);
    }
}
