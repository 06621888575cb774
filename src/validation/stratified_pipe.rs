//! Stratified two-phase laminar flow in a round pipe (issue 31; method.md I.2): the first phase
//! below a flat interface at height h above the pipe's bottom, the second above, each driven
//! along x by its own force density G_k = ρ_k f_k. The reference is the section's Stokes
//! problem solved on a fine grid ([`super::pipe_stokes`]), an independent solution.
//!
//! The SPH profile of each phase is the x-average of u_x over that phase's fluid particles in
//! square bins one spacing wide over the section, each compared with the reference at the mean
//! (y, z) of its particles; the metric is each phase's relative L2 error against its own
//! reference values (so each phase is judged on its own scale), and each phase's volume flow
//! rate Σ u_i V_i / L_x against the reference's.

use super::pipe_stokes::{LayeredPipe, SectionFlow};
use crate::particles::{Kind, Particles};

/// Steady tolerance on each phase's relative L2 error and on each phase's flow rate (issue 31).
pub const STEADY_TOLERANCE: f64 = 0.03;

/// Cells per side of the reference's grid: its flow rates converge to 1e-3 by 400
/// (`pipe_stokes` tests); a run solves it once.
pub const REFERENCE_CELLS: usize = 400;

/// The reference of one stratified pipe.
#[derive(Clone, Debug, PartialEq)]
pub struct StratifiedPipe {
    /// The problem.
    pub layered: LayeredPipe,
    /// Its solution on the section.
    pub flow: SectionFlow,
    /// The pipe's axis (y, z) [m].
    pub centre_m: [f64; 2],
    /// The wall's axial velocity: the frame of the solution [m/s].
    pub frame_velocity_m_s: f64,
}

/// Per phase: the binned section profile, (mean y, mean z, mean u) relative to the axis.
pub type SectionProfiles = [Vec<(f64, f64, f64)>; 2];

impl StratifiedPipe {
    /// Solves the reference of `layered` about the axis `centre_m`.
    pub fn new(layered: LayeredPipe, centre_m: [f64; 2], frame_velocity_m_s: f64) -> Self {
        Self {
            flow: layered.solve(REFERENCE_CELLS),
            layered,
            centre_m,
            frame_velocity_m_s,
        }
    }

    /// Each phase's SPH profile in square bins of side `dx_m` over the section.
    pub fn profiles<const D: usize>(&self, particles: &Particles<D>, dx_m: f64) -> SectionProfiles {
        let r = self.layered.radius_m;
        let bins = (2.0 * r / dx_m).round().max(1.0) as usize;
        let mut acc = vec![[(0.0f64, 0.0f64, 0.0f64, 0usize); 2]; bins * bins];
        for i in 0..particles.len() {
            let phase = particles.phase[i] as usize;
            if particles.kind[i] != Kind::Fluid as u8 || phase > 1 {
                continue;
            }
            let y = particles.pos_m[1][i] - self.centre_m[0];
            let z = particles.pos_m[D - 1][i] - self.centre_m[1];
            let (by, bz) = (((y + r) / dx_m).floor(), ((z + r) / dx_m).floor());
            if by < 0.0 || bz < 0.0 || by >= bins as f64 || bz >= bins as f64 {
                continue;
            }
            let slot = &mut acc[by as usize * bins + bz as usize][phase];
            slot.0 += y;
            slot.1 += z;
            slot.2 += particles.vel_m_s[0][i] - self.frame_velocity_m_s;
            slot.3 += 1;
        }
        std::array::from_fn(|k| {
            acc.iter()
                .map(|b| b[k])
                .filter(|s| s.3 > 0)
                .map(|s| {
                    let n = s.3 as f64;
                    (s.0 / n, s.1 / n, s.2 / n)
                })
                .collect()
        })
    }

    /// Each phase's relative L2 error against the reference at its bins' mean positions.
    pub fn relative_l2(&self, profiles: &SectionProfiles) -> [f64; 2] {
        std::array::from_fn(|k| {
            super::relative_l2_of(
                profiles[k]
                    .iter()
                    .map(|&(y, z, u)| (u, self.flow.velocity(y, z))),
            )
        })
    }

    /// RMS of the reference over each phase's bins [m/s].
    pub fn velocity_scales(&self, profiles: &SectionProfiles) -> [f64; 2] {
        std::array::from_fn(|k| {
            let p = &profiles[k];
            if p.is_empty() {
                return 0.0;
            }
            let sum: f64 = p
                .iter()
                .map(|&(y, z, _)| self.flow.velocity(y, z).powi(2))
                .sum();
            (sum / p.len() as f64).sqrt()
        })
    }

    /// Each phase's SPH volume flow rate Σ (u_i − frame) V_i / L_x over a pipe `length_m` long
    /// [m³/s].
    pub fn sph_flow_rates<const D: usize>(
        &self,
        particles: &Particles<D>,
        length_m: f64,
    ) -> [f64; 2] {
        let mut q = [0.0; 2];
        for i in 0..particles.len() {
            let phase = particles.phase[i] as usize;
            if particles.kind[i] != Kind::Fluid as u8 || phase > 1 {
                continue;
            }
            let volume = particles.mass_kg[i] as f64 / particles.rho_kg_m3[i];
            q[phase] += (particles.vel_m_s[0][i] - self.frame_velocity_m_s) * volume / length_m;
        }
        q
    }

    /// The reference's volume flow rate of each phase [m³/s].
    pub fn flow_rates(&self) -> [f64; 2] {
        [self.flow.flow_rate_m3_s(0), self.flow.flow_rate_m3_s(1)]
    }

    /// The slowest viscous time of the section, max_k ρ_k R² / (λ₁² μ_k) with λ₁ the first
    /// zero of J0 (Hagen–Poiseuille's slowest mode in the slower phase) [s].
    pub fn relaxation_time_s(&self, rest_density_kg_m3: [f64; 2]) -> f64 {
        let lambda = super::poiseuille::bessel_j0_zero(1);
        let r = self.layered.radius_m;
        (0..2)
            .map(|k| rest_density_kg_m3[k] * r * r / (lambda * lambda * self.layered.mu_pa_s[k]))
            .fold(0.0, f64::max)
    }
}
