//! The fused pair loop: continuity, density diffusion, pressure gradient, viscosity and body
//! force in one pass over each particle's neighbour row (owner computes: particle i writes
//! only its own rate, so no locks and no dependence on the thread count).
//!
//! Before the pass, [`prepare_records`] packs what a neighbour contributes (velocity, the
//! velocity seen by the viscous term, density, pressure, volume, viscosity) into one record
//! per particle whose head is exactly one SIMD lane wide: eight neighbours are loaded as eight
//! vectors and transposed ([`gather_records`]). Positions stay `f64` in the store; the pair difference is folded to the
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
    js: &[u32],
) -> RecordLanes<D> {
    let rows: [Lane; LANES] = std::array::from_fn(|l| Lane::new(records[js[l] as usize].head));
    let f = Lane::transpose(rows);
    let tail = |k: usize| lane(std::array::from_fn(|l| records[js[l] as usize].tail[k]));
    RecordLanes {
        vel: std::array::from_fn(|a| if a < 2 { f[a] } else { tail(0) }),
        visc_vel: std::array::from_fn(|a| if a < 2 { f[2 + a] } else { tail(1) }),
        rho: f[RHO],
        p: f[P],
        vol: f[VOL],
        mu: f[MU],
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
                let rho = particles.rho_kg_m3[i];
                let mut rec = NeighbourRecord::default();
                for a in 0..D {
                    let v = particles.vel_m_s[a][i];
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

/// Per-particle constants of the owner i.
struct Owner<T, const D: usize> {
    vel: [T; D],
    rho: T,
    p: T,
    mu: T,
    diffusion: T,
    form: density_diffusion::Form,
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
    /// Viscosity; negative marks a wall.
    mu: T,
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
    let target = density_diffusion::target(&own.form, own.rho, own.p, nb.rho, nb.p);
    sums.drho += density_diffusion::pair(own.diffusion, own.rho, target, nb.vol, s);
    let pf = pressure::pair(own.p, nb.p, nb.vol, f);
    // A wall neighbour takes the owner's viscosity (METHOD C.2).
    let mu_j = nb.mu.negative_select(own.mu, nb.mu);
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
            vel: std::array::from_fn(|a| T::splat(r.vel(a))),
            rho: T::splat(r.head[RHO]),
            p: T::splat(r.head[P]),
            mu: T::splat(r.head[MU]),
            diffusion: T::splat(self.model.diffusion_coefficient(self.particles.phase[i])),
            form: self.model.diffusion_form(self.particles.phase[i]),
        }
    }

    fn finish(&self, i: usize, force: [f32; D], drho: f32) -> Rate<D> {
        let rho = self.records[i].head[RHO];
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
            for l in 0..LANES {
                let j = js[l] as usize;
                for a in 0..D {
                    dx[a][l] = self.periodicity.delta(xi[a], p.pos_m[a][j], a) as f32;
                }
            }
            let rec = gather_records(self.records, js);
            let nb = Neighbour {
                dx: dx.map(lane),
                vel: rec.vel,
                visc_vel: rec.visc_vel,
                rho: rec.rho,
                p: rec.p,
                vol: rec.vol,
                mu: rec.mu,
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
                vel: std::array::from_fn(|a| r.vel(a)),
                visc_vel: std::array::from_fn(|a| r.visc_vel(a)),
                rho: r.head[RHO],
                p: r.head[P],
                vol: r.head[VOL],
                mu: r.head[MU],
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
