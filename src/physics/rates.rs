//! The fused pair loop: continuity, density diffusion, pressure gradient, viscosity and body
//! force in one pass over each particle's neighbour row (owner computes: particle i writes
//! only its own rate, so no locks and no dependence on the thread count).
//!
//! Before the pass, [`prepare_records`] packs what a neighbour contributes (velocity, the
//! velocity seen by the viscous term, density, pressure, volume, viscosity, wall flag) into
//! one small record per particle: a neighbour then costs one cache line instead of a load from
//! eight columns. Positions stay `f64` in the store; the pair difference is folded to the
//! nearest periodic image and converted to `f32`.
//!
//! [`compute_rates`] is the SIMD version (rows padded to [`LANES`], padding lanes point at i
//! itself and contribute exactly zero); [`compute_rates_scalar`] is the reference with the
//! same pair functions over the unpadded rows.

use super::{continuity, density_diffusion, pressure, viscosity, Model};
use crate::neighbours::{NeighbourList, Periodicity};
use crate::particles::{Kind, Particles};
use crate::simd::{lane, Lane, Real, LANES};
use rayon::prelude::*;

/// Particles per rayon task (fixed: the split never depends on the thread count).
pub const PARTICLE_CHUNK: usize = 256;

/// What particle j contributes to its neighbours' sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeighbourRecord<const D: usize> {
    /// Velocity [m/s] (walls: prescribed wall velocity; used by continuity).
    pub vel: [f32; D],
    /// Velocity seen by the viscous term [m/s] (walls: Adami ghost velocity 2u_w − ũ_w).
    pub visc_vel: [f32; D],
    /// Density [kg/m^3].
    pub rho: f32,
    /// Pressure [Pa].
    pub p: f32,
    /// Volume V_j [m^D] (m/ρ; walls: Δx^D).
    pub vol: f32,
    /// Dynamic viscosity [Pa s].
    pub mu: f32,
    /// 1 for a wall particle, 0 otherwise.
    pub wall: f32,
}

impl<const D: usize> Default for NeighbourRecord<D> {
    fn default() -> Self {
        Self {
            vel: [0.0; D],
            visc_vel: [0.0; D],
            rho: 0.0,
            p: 0.0,
            vol: 0.0,
            mu: 0.0,
            wall: 0.0,
        }
    }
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
                let vel = std::array::from_fn(|a| particles.vel_m_s[a][i]);
                let rho = particles.rho_kg_m3[i];
                *r = NeighbourRecord {
                    vel,
                    visc_vel: vel,
                    rho,
                    p: particles.p_pa[i],
                    vol: if wall {
                        model.wall_volume
                    } else {
                        particles.mass_kg[i] / rho
                    },
                    mu: model.viscosity(particles.phase[i]),
                    wall: if wall { 1.0 } else { 0.0 },
                };
            }
        });
}

/// Per-particle constants of the owner i.
struct Owner<T, const D: usize> {
    vel: [T; D],
    rho: T,
    p: T,
    mu: T,
    diffusion: T,
}

/// Row sums of one particle: ρ_i a_i without body force, and dρ_i/dt.
struct Sums<T, const D: usize> {
    force: [T; D],
    drho: T,
}

/// What neighbour j (or a lane of neighbours) brings to a pair, with r_ij = r_i − r_j.
struct Neighbour<T, const D: usize> {
    dx: [T; D],
    vel: [T; D],
    visc_vel: [T; D],
    rho: T,
    p: T,
    vol: T,
    mu: T,
    wall: T,
}

/// One pair's contributions (generic: the scalar and the lane loop share it).
#[inline(always)]
fn accumulate<T: Real, const D: usize>(
    model: &Model<D>,
    eps_h2: T,
    own: &Owner<T, D>,
    nb: &Neighbour<T, D>,
    sums: &mut Sums<T, D>,
) {
    let dx = &nb.dx;
    let mut r2 = dx[0] * dx[0];
    for a in 1..D {
        r2 += dx[a] * dx[a];
    }
    let f = model.kernel.grad_factor(r2.square_root());
    // Padding lanes have r = 0: the floor keeps s = 0 there when ε = 0.
    let s = f * r2 / (r2 + eps_h2).maximum(T::splat(f32::MIN_POSITIVE));
    let mut u_dot_r = (own.vel[0] - nb.vel[0]) * dx[0];
    for a in 1..D {
        u_dot_r += (own.vel[a] - nb.vel[a]) * dx[a];
    }
    sums.drho += continuity::pair(own.rho, nb.vol, f, u_dot_r);
    sums.drho += density_diffusion::pair(own.diffusion, own.rho, nb.rho, nb.vol, s);
    let pf = pressure::pair(own.p, nb.p, nb.vol, f);
    // A wall neighbour takes the owner's viscosity (METHOD C.2).
    let mu_j = nb.mu + nb.wall * (own.mu - nb.mu);
    let vf = viscosity::pair(own.mu, mu_j, nb.vol, s);
    for a in 0..D {
        sums.force[a] += pf * dx[a] + vf * (own.vel[a] - nb.visc_vel[a]);
    }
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
}

impl<const D: usize> RateInputs<'_, D> {
    fn owner<T: Real>(&self, i: usize) -> Owner<T, D> {
        let r = &self.records[i];
        Owner {
            vel: std::array::from_fn(|a| T::splat(r.vel[a])),
            rho: T::splat(r.rho),
            p: T::splat(r.p),
            mu: T::splat(r.mu),
            diffusion: T::splat(self.model.diffusion_coefficient(self.particles.phase[i])),
        }
    }

    fn finish(&self, i: usize, force: [f32; D], drho: f32) -> Rate<D> {
        let rho = self.records[i].rho;
        let g = self.model.body_force.of(self.particles.phase[i]);
        Rate {
            acc: std::array::from_fn(|a| force[a] / rho + g[a]),
            drho,
        }
    }

    /// SIMD rate of particle i.
    #[inline]
    fn rate_lanes(&self, i: usize) -> Rate<D> {
        let p = self.particles;
        let own = self.owner::<Lane>(i);
        let eps_h2 =
            Lane::splat(viscosity::SINGULARITY_EPS * (self.model.kernel.h_m as f32).powi(2));
        let xi: [f64; D] = std::array::from_fn(|a| p.pos_m[a][i]);
        let mut sums = Sums {
            force: [Lane::ZERO; D],
            drho: Lane::ZERO,
        };
        for js in self.neighbours.padded_row(i).chunks_exact(LANES) {
            let mut dx = [[0.0f32; LANES]; D];
            let mut vel = [[0.0f32; LANES]; D];
            let mut visc = [[0.0f32; LANES]; D];
            let mut rho = [0.0f32; LANES];
            let mut pj = [0.0f32; LANES];
            let mut vol = [0.0f32; LANES];
            let mut mu = [0.0f32; LANES];
            let mut wall = [0.0f32; LANES];
            for l in 0..LANES {
                let j = js[l] as usize;
                let r = &self.records[j];
                for a in 0..D {
                    dx[a][l] = self.periodicity.delta(xi[a], p.pos_m[a][j], a) as f32;
                    vel[a][l] = r.vel[a];
                    visc[a][l] = r.visc_vel[a];
                }
                rho[l] = r.rho;
                pj[l] = r.p;
                vol[l] = r.vol;
                mu[l] = r.mu;
                wall[l] = r.wall;
            }
            let nb = Neighbour {
                dx: dx.map(lane),
                vel: vel.map(lane),
                visc_vel: visc.map(lane),
                rho: lane(rho),
                p: lane(pj),
                vol: lane(vol),
                mu: lane(mu),
                wall: lane(wall),
            };
            accumulate(self.model, eps_h2, &own, &nb, &mut sums);
        }
        self.finish(
            i,
            sums.force.map(|f| f.reduce_add()),
            sums.drho.reduce_add(),
        )
    }

    /// Scalar reference rate of particle i (unpadded row, same pair functions).
    fn rate_scalar(&self, i: usize) -> Rate<D> {
        let p = self.particles;
        let own = self.owner::<f32>(i);
        let eps_h2 = viscosity::SINGULARITY_EPS * (self.model.kernel.h_m as f32).powi(2);
        let mut sums = Sums {
            force: [0.0f32; D],
            drho: 0.0f32,
        };
        for &j in self.neighbours.row(i) {
            let j = j as usize;
            let r = &self.records[j];
            let dx: [f32; D] = std::array::from_fn(|a| {
                self.periodicity.delta(p.pos_m[a][i], p.pos_m[a][j], a) as f32
            });
            let nb = Neighbour {
                dx,
                vel: r.vel,
                visc_vel: r.visc_vel,
                rho: r.rho,
                p: r.p,
                vol: r.vol,
                mu: r.mu,
                wall: r.wall,
            };
            accumulate(self.model, eps_h2, &own, &nb, &mut sums);
        }
        self.finish(i, sums.force, sums.drho)
    }
}

fn for_integrated<const D: usize, F>(inputs: &RateInputs<'_, D>, out: &mut Vec<Rate<D>>, rate: F)
where
    F: Fn(usize) -> Rate<D> + Sync,
{
    let n = inputs.particles.len();
    out.resize(n, Rate::default());
    let kind = &inputs.particles.kind;
    out.par_chunks_mut(PARTICLE_CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, o) in chunk.iter_mut().enumerate() {
                let i = c * PARTICLE_CHUNK + k;
                let integrated = Kind::from_code(kind[i]).is_some_and(Kind::is_integrated);
                *o = if integrated { rate(i) } else { Rate::default() };
            }
        });
}

/// du/dt and dρ/dt of every integrated particle (SIMD). Others get zero rates.
pub fn compute_rates<const D: usize>(inputs: &RateInputs<'_, D>, out: &mut Vec<Rate<D>>) {
    for_integrated(inputs, out, |i| inputs.rate_lanes(i));
}

/// Scalar reference of [`compute_rates`].
pub fn compute_rates_scalar<const D: usize>(inputs: &RateInputs<'_, D>, out: &mut Vec<Rate<D>>) {
    for_integrated(inputs, out, |i| inputs.rate_scalar(i));
}
