//! δ-LES-SPH closure (Antuono, Marrone, Di Mascio & Colagrossi 2021; method.md G, K.16–17):
//! a Smagorinsky-type eddy viscosity and turbulent density diffusivity from the resolved
//! strain rate.
//!
//! ```text
//! ∇u_i  = G_i A_i⁻¹,   G_i = Σ_j (ũ_j − u_i) ⊗ ∇_iW_ij V_j,   A_i = Σ_j (r_j − r_i) ⊗ ∇_iW_ij V_j
//! D_i   = ½ (∇u_i + ∇u_iᵀ),   ‖D_i‖ = sqrt(2 D_i : D_i)
//! ν_t,i = (C_S l)² ‖D_i‖,     ν_δ,i = (C_δ l)² ‖D_i‖,     l = (l/h) h
//! ```
//!
//! `A_i⁻¹` is the renormalisation of method.md G.1 (exact for a linear field, walls included);
//! where `|det A_i|` falls below [`MIN_RENORMALISATION_DET`] the plain sum `G_i` is used. The
//! sum runs over every neighbour, both phases and walls, a wall with its Adami ghost velocity
//! `ũ_w = 2u_w − u_extrapolated` so that the wall shear is seen.
//!
//! How the closure enters the rates (choices, method.md K.15–17):
//! * **viscosity**: each particle carries the effective viscosity μ_i + ρ_i ν_t,i in the slot
//!   the laminar term reads, and pairs take the harmonic mean of the effective viscosities (the
//!   Morris form of [`super::viscosity`]). The harmonic mean keeps the total shear stress
//!   continuous across a phase interface; method.md G.2 averages ν_t alone, which for equal
//!   laminar viscosities differs from this by less than the laminar part.
//! * **density diffusion**: the owner's coefficient becomes max(2δ h c, 2ν_δ,i) (K.17: the LES
//!   diffusivity takes over where the strain is high, no double counting); it multiplies the
//!   Zheng–Chen increment difference, so the density jump is still never smeared.
//! * **cost**: the closure is computed once per step, in the step's first evaluation, and its
//!   ν_t, ν_δ reused by the second (a half-step lag). With the closure off there is no pass and
//!   the rate loop is unchanged. The pass runs eight neighbours per lane block
//!   ([`GradientInputs::velocity_gradient`]) beside its scalar reference
//!   ([`GradientInputs::velocity_gradient_scalar`]), both through [`accumulate`].
//! * **time step**: the explicit diffusion limit covers max(ν + ν_t, ν_δ).

use super::pairs::{gather_deltas, gather_records, NeighbourRecord, MU, PARTICLE_CHUNK, RHO, VOL};
use crate::particles::{Kind, Particles};
use crate::simd::{Lane, Real, LANES};
use rayon::prelude::*;

/// |det A_i| below which the renormalisation is skipped (A ≈ I in the bulk; a particle whose
/// support is cut by more than the walls restore has det well below 1).
pub const MIN_RENORMALISATION_DET: f64 = 1e-3;

/// Constants of the δ-LES closure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Les {
    /// Smagorinsky constant C_S (0.12, method.md G.2).
    pub smagorinsky_constant: f64,
    /// Density-diffusivity constant C_δ (6, method.md G.2).
    pub diffusivity_constant: f64,
    /// Filter length l [m] (2h by default, method.md K.16).
    pub filter_length_m: f64,
}

impl Les {
    /// (C_S l)² [m²]: ν_t per unit strain rate.
    pub fn viscosity_scale_m2(&self) -> f64 {
        (self.smagorinsky_constant * self.filter_length_m).powi(2)
    }

    /// (C_δ l)² [m²]: ν_δ per unit strain rate.
    pub fn diffusivity_scale_m2(&self) -> f64 {
        (self.diffusivity_constant * self.filter_length_m).powi(2)
    }
}

/// The closure's per-particle fields (indexed like the store, rebuilt every step).
#[derive(Clone, Debug, Default)]
pub struct LesFields {
    /// Strain-rate norm ‖D_i‖ [1/s] (0 for walls).
    pub strain_rate_1_s: Vec<f32>,
    /// Eddy viscosity ν_t,i [m²/s].
    pub eddy_viscosity_m2_s: Vec<f32>,
    /// Turbulent density diffusivity ν_δ,i [m²/s].
    pub density_diffusivity_m2_s: Vec<f32>,
}

impl LesFields {
    /// Largest diffusivity of the closure, eddy viscosity or density diffusivity [m²/s] (0
    /// when empty): the explicit diffusion limit of the time step covers both.
    pub fn max_diffusivity_m2_s(&self) -> f64 {
        let max = |v: &[f32]| v.par_iter().copied().reduce(|| 0.0, f32::max) as f64;
        max(&self.eddy_viscosity_m2_s).max(max(&self.density_diffusivity_m2_s))
    }
}

/// Row sums of the velocity gradient: A = Σ (r_j − r_i) ⊗ ∇_iW V_j and G = Σ (ũ_j − u_i) ⊗
/// ∇_iW V_j (`[a][c]`: component a, derivative c).
#[derive(Clone, Copy, Debug)]
pub struct GradientSums<T, const D: usize> {
    /// A.
    pub a: [[T; D]; D],
    /// G.
    pub g: [[T; D]; D],
}

impl<T: Real, const D: usize> GradientSums<T, D> {
    fn zero() -> Self {
        GradientSums {
            a: [[T::splat(0.0); D]; D],
            g: [[T::splat(0.0); D]; D],
        }
    }
}

/// One pair's contribution, with r_ij = r_i − r_j = `dx`, ∇_iW_ij = `f` r_ij and
/// `du` = ũ_j − u_i (generic: the scalar and the lane loop share it; a padding lane has
/// dx = 0 and adds nothing).
#[inline(always)]
pub fn accumulate<T: Real, const D: usize>(
    dx: &[T; D],
    du: &[T; D],
    vol: T,
    f: T,
    sums: &mut GradientSums<T, D>,
) {
    for c in 0..D {
        let grad_c = f * dx[c] * vol;
        for a in 0..D {
            sums.a[a][c] += -(dx[a] * grad_c);
            sums.g[a][c] += du[a] * grad_c;
        }
    }
}

/// ∇u = G A⁻¹ (G alone where A is near singular), in f64.
fn finish<const D: usize>(sums: &GradientSums<f32, D>) -> [[f64; D]; D] {
    let a: [[f64; D]; D] = sums.a.map(|r| r.map(f64::from));
    let g: [[f64; D]; D] = sums.g.map(|r| r.map(f64::from));
    match invert(&a) {
        Some(inv) => std::array::from_fn(|r| {
            std::array::from_fn(|c| (0..D).map(|k| g[r][k] * inv[k][c]).sum())
        }),
        None => g,
    }
}

/// Inputs of the closure pass (the records' walls completed with their ghost velocity).
pub use super::NeighbourPass as GradientInputs;

impl<const D: usize> GradientInputs<'_, D> {
    /// Velocity gradient ∇u_i (`[a][c]` = ∂u_a/∂x_c), scalar reference over the unpadded row.
    pub fn velocity_gradient_scalar(&self, i: usize) -> [[f64; D]; D] {
        let p = self.particles;
        let own = &self.records[i];
        let mut sums = GradientSums::<f32, D>::zero();
        for &j in self.neighbours.row(i) {
            let j = j as usize;
            let r = &self.records[j];
            let dx: [f32; D] = std::array::from_fn(|a| {
                self.periodicity.delta(p.pos_m[a][i], p.pos_m[a][j], a) as f32
            });
            let dist = dx.iter().map(|d| d * d).sum::<f32>().sqrt();
            let f = self.model.kernel.grad_factor(dist);
            let du: [f32; D] = std::array::from_fn(|a| r.visc_vel(a) - own.vel(a));
            accumulate(&dx, &du, r.head[VOL], f, &mut sums);
        }
        finish(&sums)
    }

    /// The same over the padded row, eight neighbours per lane block.
    pub fn velocity_gradient(&self, i: usize) -> [[f64; D]; D] {
        let p = self.particles;
        let own = &self.records[i];
        let xi: [f64; D] = std::array::from_fn(|a| p.pos_m[a][i]);
        let own_vel: [Lane; D] = std::array::from_fn(|a| Lane::splat(own.vel(a)));
        let mut sums = GradientSums::<Lane, D>::zero();
        for js in self.neighbours.padded_row(i).as_chunks::<LANES>().0 {
            let dx = gather_deltas(self.periodicity, p, &xi, js);
            let rec = gather_records(self.records, js);
            let mut r2 = dx[0] * dx[0];
            for a in 1..D {
                r2 += dx[a] * dx[a];
            }
            let f = self.model.kernel.grad_factor(r2.square_root());
            let du: [Lane; D] = std::array::from_fn(|a| rec.visc_vel[a] - own_vel[a]);
            accumulate(&dx, &du, rec.vol, f, &mut sums);
        }
        let reduced = GradientSums::<f32, D> {
            a: sums.a.map(|r| r.map(|x| x.reduce_add())),
            g: sums.g.map(|r| r.map(|x| x.reduce_add())),
        };
        finish(&reduced)
    }
}

/// ‖D‖ = sqrt(2 D:D) of a velocity gradient [1/s].
pub fn strain_rate_norm<const D: usize>(g: &[[f64; D]; D]) -> f64 {
    let mut dd = 0.0;
    for a in 0..D {
        for c in 0..D {
            let d = 0.5 * (g[a][c] + g[c][a]);
            dd += d * d;
        }
    }
    (2.0 * dd).sqrt()
}

/// Inverse of a D×D matrix (D ≤ 3), None when |det| < [`MIN_RENORMALISATION_DET`].
fn invert<const D: usize>(m: &[[f64; D]; D]) -> Option<[[f64; D]; D]> {
    let e = |r: usize, c: usize| m[r][c];
    let det = match D {
        1 => e(0, 0),
        2 => e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0),
        _ => {
            e(0, 0) * (e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1))
                - e(0, 1) * (e(1, 0) * e(2, 2) - e(1, 2) * e(2, 0))
                + e(0, 2) * (e(1, 0) * e(2, 1) - e(1, 1) * e(2, 0))
        }
    };
    if det.is_nan() || det.abs() < MIN_RENORMALISATION_DET {
        return None;
    }
    let mut inv = [[0.0; D]; D];
    match D {
        1 => inv[0][0] = 1.0 / det,
        2 => {
            inv[0][0] = e(1, 1) / det;
            inv[0][1] = -e(0, 1) / det;
            inv[1][0] = -e(1, 0) / det;
            inv[1][1] = e(0, 0) / det;
        }
        _ => {
            // Cofactors, transposed.
            for r in 0..3 {
                for c in 0..3 {
                    let (r1, r2) = ((c + 1) % 3, (c + 2) % 3);
                    let (c1, c2) = ((r + 1) % 3, (r + 2) % 3);
                    inv[r][c] = (e(r1, c1) * e(r2, c2) - e(r1, c2) * e(r2, c1)) / det;
                }
            }
        }
    }
    Some(inv)
}

/// Computes the closure's fields for every particle (walls get zero), with the SIMD
/// gradient ([`GradientInputs::velocity_gradient`]; its scalar reference is tested against
/// it).
pub fn compute<const D: usize>(les: &Les, inputs: &GradientInputs<'_, D>, out: &mut LesFields) {
    let particles = inputs.particles;
    let n = particles.len();
    out.strain_rate_1_s.resize(n, 0.0);
    out.strain_rate_1_s
        .par_iter_mut()
        .enumerate()
        .with_min_len(PARTICLE_CHUNK)
        .for_each(|(i, s)| {
            *s = if particles.kind[i] == Kind::Wall as u8 {
                0.0
            } else {
                strain_rate_norm(&inputs.velocity_gradient(i)) as f32
            };
        });
    let (nu, delta) = (les.viscosity_scale_m2(), les.diffusivity_scale_m2());
    out.eddy_viscosity_m2_s.clear();
    out.eddy_viscosity_m2_s
        .extend(out.strain_rate_1_s.iter().map(|&s| (nu * s as f64) as f32));
    out.density_diffusivity_m2_s.clear();
    out.density_diffusivity_m2_s.extend(
        out.strain_rate_1_s
            .iter()
            .map(|&s| (delta * s as f64) as f32),
    );
}

/// Puts the effective viscosity μ_i + ρ_i ν_t,i into the records of non-wall particles.
pub fn apply_eddy_viscosity<const D: usize>(
    particles: &Particles<D>,
    fields: &LesFields,
    records: &mut [NeighbourRecord<D>],
) {
    records.par_iter_mut().enumerate().for_each(|(i, r)| {
        if particles.kind[i] != Kind::Wall as u8 {
            if let Some(&nu_t) = fields.eddy_viscosity_m2_s.get(i) {
                r.head[MU] += r.head[RHO] * nu_t;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strain_rate_of_simple_shear_is_the_shear_rate() {
        // u = (γ y, 0): ∇u = [[0, γ], [0, 0]], D = ½[[0, γ], [γ, 0]], ‖D‖ = γ.
        let g = [[0.0, 3.0], [0.0, 0.0]];
        assert!((strain_rate_norm(&g) - 3.0).abs() < 1e-12);
        // Solid rotation has no strain.
        let w = [[0.0, -2.0], [2.0, 0.0]];
        assert_eq!(strain_rate_norm(&w), 0.0);
    }

    #[test]
    fn inverse_of_a_3x3_matrix() {
        let m = [[2.0, 0.5, 0.0], [0.1, 1.5, 0.3], [0.0, 0.2, 1.0]];
        let inv = invert(&m).unwrap();
        for r in 0..3 {
            for c in 0..3 {
                let p: f64 = (0..3).map(|k| m[r][k] * inv[k][c]).sum();
                assert!((p - f64::from(u8::from(r == c))).abs() < 1e-12);
            }
        }
        assert!(invert(&[[1e-4, 0.0], [0.0, 1.0]]).is_none());
    }
}
