//! The data the pair passes share: one record per particle of what it contributes to its
//! neighbours' sums (laid out for SIMD gathers), the inputs every pass reads and the rate each
//! particle gets. The rate loop ([`super::rates`]), the wall pass
//! ([`crate::boundaries::walls`]), the wall function, the viscosity's interface distances and
//! the turbulence closure all read these, so they live apart from any one pass.

use super::{Model, WallPhaseState};
use crate::neighbours::{NeighbourList, Periodicity};
use crate::particles::{Kind, Particles};
use crate::simd::{lane, Lane, LANES};
use rayon::prelude::*;

/// Particles per rayon task (fixed: the split never depends on the thread count).
pub const PARTICLE_CHUNK: usize = 256;

/// Marker stored in the viscosity slot of a wall particle's record (real viscosities are ≥ 0).
pub const WALL_MU_MARKER: f32 = -1.0;

/// What particle j contributes to its neighbours' sums, laid out for SIMD gathers.
///
/// `head` is exactly one lane wide, `[u_x, u_y, ũ_x, ũ_y, ρ, p, V, μ]`, so eight neighbours
/// are loaded as eight vectors and transposed into one lane per field (`f32x8::transpose`)
/// instead of 64 scalar loads; `tail` holds the z components `[u_z, ũ_z]` in 3D. `u` is the
/// velocity (walls: prescribed, used by continuity), `ũ` the velocity seen by the viscous
/// term (walls: Adami ghost velocity 2u_w − ũ_w), `V` the volume (m/ρ; walls: Δx^D) and `μ`
/// the dynamic viscosity ([`WALL_MU_MARKER`] for walls).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NeighbourRecord<const D: usize> {
    /// `[u_x, u_y, ũ_x, ũ_y, ρ, p, V, μ]`.
    pub head: [f32; LANES],
    /// `[u_z, ũ_z]` (3D only).
    pub tail: [f32; 2],
}

/// Index of ρ in [`NeighbourRecord::head`].
pub const RHO: usize = 4;
/// Index of p.
pub const P: usize = 5;
/// Index of V.
pub const VOL: usize = 6;
/// Index of μ.
pub const MU: usize = 7;

impl<const D: usize> NeighbourRecord<D> {
    /// Velocity component `a` [m/s].
    #[inline(always)]
    pub fn vel(&self, a: usize) -> f32 {
        if a < 2 {
            self.head[a]
        } else {
            self.tail[0]
        }
    }

    /// Viscous-term velocity component `a` [m/s].
    #[inline(always)]
    pub fn visc_vel(&self, a: usize) -> f32 {
        if a < 2 {
            self.head[2 + a]
        } else {
            self.tail[1]
        }
    }

    /// Sets the viscous-term velocity.
    #[inline]
    pub fn set_visc_vel(&mut self, v: [f32; D]) {
        for (a, &x) in v.iter().enumerate() {
            if a < 2 {
                self.head[2 + a] = x;
            } else {
                self.tail[1] = x;
            }
        }
    }
}

/// Lanes of eight neighbours' records, one lane per field.
pub struct RecordLanes<const D: usize> {
    /// Velocity.
    pub vel: [Lane; D],
    /// Viscous-term velocity.
    pub visc_vel: [Lane; D],
    /// ρ, p, V, μ.
    pub rho: Lane,
    /// Pressure.
    pub p: Lane,
    /// Volume.
    pub vol: Lane,
    /// Viscosity (negative for walls).
    pub mu: Lane,
}

/// Loads the records of the eight particles `js` as lanes.
#[inline(always)]
pub fn gather_records<const D: usize>(
    records: &[NeighbourRecord<D>],
    js: &[u32; LANES],
) -> RecordLanes<D> {
    let mut rows = [Lane::ZERO; LANES];
    for l in 0..LANES {
        rows[l] = Lane::new(records[js[l] as usize].head);
    }
    let f = Lane::transpose(rows);
    // x and y from the transposed head, z from the tail.
    let planar = D.min(2);
    let mut vel = [Lane::ZERO; D];
    let mut visc_vel = [Lane::ZERO; D];
    vel[..planar].copy_from_slice(&f[..planar]);
    visc_vel[..planar].copy_from_slice(&f[2..2 + planar]);
    if D == 3 {
        let (mut z, mut visc_z) = ([0.0f32; LANES], [0.0f32; LANES]);
        for l in 0..LANES {
            [z[l], visc_z[l]] = records[js[l] as usize].tail;
        }
        (vel[D - 1], visc_vel[D - 1]) = (lane(z), lane(visc_z));
    }
    RecordLanes {
        vel,
        visc_vel,
        rho: f[RHO],
        p: f[P],
        vol: f[VOL],
        mu: f[MU],
    }
}

/// r_i − r_j for the eight neighbours `js` of the particle at `xi`, folded to the nearest
/// periodic image, one lane per axis (a padding lane, j = i, gives zero).
#[inline(always)]
pub fn gather_deltas<const D: usize>(
    periodicity: &Periodicity<D>,
    particles: &Particles<D>,
    xi: &[f64; D],
    js: &[u32; LANES],
) -> [Lane; D] {
    let mut dx = [Lane::ZERO; D];
    for a in 0..D {
        let pos = &particles.pos_m[a];
        let mut xj = [0.0f64; LANES];
        for l in 0..LANES {
            xj[l] = pos[js[l] as usize];
        }
        dx[a] = lane(periodicity.delta_lanes(xi[a], &xj, a));
    }
    dx
}

/// Time derivatives of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rate<const D: usize> {
    /// du/dt [m/s²].
    pub acc: [f32; D],
    /// dρ/dt [kg/(m^3 s)].
    pub drho: f32,
}

impl<const D: usize> Default for Rate<D> {
    fn default() -> Self {
        Self {
            acc: [0.0; D],
            drho: 0.0,
        }
    }
}

/// Fills one record per particle from the store (walls get their ghost velocity later, from
/// [`crate::boundaries::walls`]).
pub fn prepare_records<const D: usize>(
    particles: &Particles<D>,
    model: &Model<D>,
    records: &mut Vec<NeighbourRecord<D>>,
) {
    let n = particles.len();
    records.resize(n, NeighbourRecord::default());
    records
        .par_chunks_mut(PARTICLE_CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, r) in chunk.iter_mut().enumerate() {
                let i = c * PARTICLE_CHUNK + k;
                let wall = particles.kind[i] == Kind::Wall as u8;
                let rho = particles.rho_kg_m3[i] as f32;
                let mut rec = NeighbourRecord::default();
                for a in 0..D {
                    let v = particles.vel_m_s[a][i] as f32;
                    if a < 2 {
                        rec.head[a] = v;
                        rec.head[2 + a] = v;
                    } else {
                        rec.tail = [v, v];
                    }
                }
                rec.head[RHO] = rho;
                rec.head[P] = particles.p_pa[i];
                rec.head[VOL] = if wall {
                    model.wall_volume
                } else {
                    particles.mass_kg[i] / rho
                };
                rec.head[MU] = if wall {
                    WALL_MU_MARKER
                } else {
                    model.viscosity(particles.phase[i])
                };
                *r = rec;
            }
        });
}

/// Read-only inputs of the rate loops.
pub struct RateInputs<'a, const D: usize> {
    /// The particle store (positions, kinds, phases).
    pub particles: &'a Particles<D>,
    /// Neighbour records from [`prepare_records`] (walls completed by the wall pass).
    pub records: &'a [NeighbourRecord<D>],
    /// Neighbour rows.
    pub neighbours: &'a NeighbourList,
    /// Periodic axes.
    pub periodicity: &'a Periodicity<D>,
    /// Model constants.
    pub model: &'a Model<D>,
    /// Per-phase wall states by particle index (empty for a single phase): a wall neighbour
    /// shows the owner's phase its own extrapolation (see [`crate::boundaries::walls`]).
    pub wall_by_phase: &'a [WallPhaseState],
    /// Per-phase states of fluid particles by particle index (empty unless
    /// `physics.interface_extrapolation`): a neighbour of another phase shows the owner's
    /// phase its pressure continued from the interface (see
    /// [`crate::boundaries::walls::interface_states`]).
    pub interface_by_phase: &'a [WallPhaseState],
    /// Turbulent density diffusivity ν_δ by particle index [m²/s] (empty without a
    /// turbulence closure): the owner's diffusion coefficient is max(2δ h c, 2ν_δ,i).
    pub turbulent_diffusivity: &'a [f32],
    /// Interface distances d_i by particle index [m] (empty unless
    /// `physics.interface_viscosity = "distance_weighted"`; see
    /// [`viscosity::interface_distances`]): cross-phase fluid pairs use the series viscosity.
    pub interface_distance_m: &'a [f32],
}
