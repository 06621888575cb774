//! No-slip walls by fixed ghost particles (Adami, Hu & Adams 2012; METHOD E).
//!
//! For each wall particle w, over its fluid-like neighbours f (all phases):
//!
//! ```text
//! ũ_w  = Σ_f u_f W_wf / Σ_f W_wf                                   (Adami eq. 22)
//! u_w^ghost = 2 u_w − ũ_w        (viscous term only; continuity uses u_w)   (eq. 23)
//! p_w  = [Σ_f p_f W_wf + Σ_f ρ_f (g_k(f) − a_w)·r_wf W_wf] / Σ_f W_wf,  r_wf = r_w − r_f   (eq. 27)
//! ρ_w  = EoS_k(w)^{-1}(p_w)
//! ```
//!
//! Walls are fixed (a_w = 0). A wall with no fluid neighbour is inactive: p_w = p_b, ρ_w = ρ0
//! and its ghost velocity is its own velocity. Wall rows in the neighbour list hold fluid-like
//! neighbours only; their padding lanes point at the wall itself and are weighted out by the
//! wall marker in the record's viscosity slot, so the Shepard sum Σ W never sees the wall's own
//! W(0).

use crate::neighbours::{NeighbourList, Periodicity};
use crate::particles::Particles;
use crate::physics::rates::{gather_records, NeighbourRecord, MU, P, PARTICLE_CHUNK, RHO};
use crate::physics::Model;
use crate::simd::{lane, Lane, Real, LANES};
use rayon::prelude::*;

/// Shepard sums below this fraction of W(0) mark a wall particle as inactive.
const INACTIVE_WEIGHT_FRACTION: f32 = 1e-6;

/// Extrapolated state of one wall particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallState<const D: usize> {
    /// Wall pressure p_w [Pa].
    pub p: f32,
    /// Wall density ρ_w [kg/m^3].
    pub rho: f32,
    /// Ghost velocity 2u_w − ũ_w [m/s].
    pub ghost_vel: [f32; D],
}

struct WallSums<T, const D: usize> {
    w: T,
    wu: [T; D],
    wp: T,
    w_rho_g_r: T,
}

/// What fluid neighbour f brings, with r_wf = r_w − r_f.
struct FluidNeighbour<T, const D: usize> {
    dx: [T; D],
    vel: [T; D],
    g: [T; D],
    p: T,
    rho: T,
    /// Record viscosity: negative for a wall (weighted out).
    mu: T,
}

#[inline(always)]
fn accumulate<T: Real, const D: usize>(
    model: &Model<D>,
    nb: &FluidNeighbour<T, D>,
    sums: &mut WallSums<T, D>,
) {
    let (dx, g) = (&nb.dx, &nb.g);
    let mut r2 = dx[0] * dx[0];
    for a in 1..D {
        r2 += dx[a] * dx[a];
    }
    let fluid = nb.mu.negative_select(T::splat(0.0), T::splat(1.0));
    let w = model.kernel.w(r2.square_root()) * fluid;
    let mut g_dot_r = g[0] * dx[0];
    for a in 1..D {
        g_dot_r += g[a] * dx[a];
    }
    sums.w += w;
    for a in 0..D {
        sums.wu[a] += w * nb.vel[a];
    }
    sums.wp += w * nb.p;
    sums.w_rho_g_r += w * nb.rho * g_dot_r;
}

/// Inputs of the wall pass.
pub struct WallInputs<'a, const D: usize> {
    /// The particle store.
    pub particles: &'a Particles<D>,
    /// Neighbour records (fluid entries are read).
    pub records: &'a [NeighbourRecord<D>],
    /// Neighbour rows (wall rows hold fluid-like neighbours only).
    pub neighbours: &'a NeighbourList,
    /// Periodic axes.
    pub periodicity: &'a Periodicity<D>,
    /// Model constants.
    pub model: &'a Model<D>,
}

impl<const D: usize> WallInputs<'_, D> {
    fn finish(&self, w: usize, sw: f32, swu: [f32; D], swp: f32, swg: f32) -> WallState<D> {
        let p = self.particles;
        let eos = self.model.eos(p.phase[w]);
        let u_w: [f32; D] = std::array::from_fn(|a| p.vel_m_s[a][w]);
        if sw <= INACTIVE_WEIGHT_FRACTION * self.model.kernel.w(0.0f32) {
            return WallState {
                p: eos.background_pressure_pa,
                rho: eos.rest_density_kg_m3,
                ghost_vel: u_w,
            };
        }
        let p_w = (swp + swg) / sw;
        WallState {
            p: p_w,
            rho: eos.density(p_w),
            ghost_vel: std::array::from_fn(|a| 2.0 * u_w[a] - swu[a] / sw),
        }
    }

    fn state_lanes(&self, w: usize) -> WallState<D> {
        let p = self.particles;
        let xw: [f64; D] = std::array::from_fn(|a| p.pos_m[a][w]);
        let mut sums = WallSums {
            w: Lane::ZERO,
            wu: [Lane::ZERO; D],
            wp: Lane::ZERO,
            w_rho_g_r: Lane::ZERO,
        };
        for js in self.neighbours.padded_row(w).chunks_exact(LANES) {
            let mut dx = [[0.0f32; LANES]; D];
            let mut g = [[0.0f32; LANES]; D];
            for l in 0..LANES {
                let j = js[l] as usize;
                let gj = self.model.body_force.of(p.phase[j]);
                for a in 0..D {
                    dx[a][l] = self.periodicity.delta(xw[a], p.pos_m[a][j], a) as f32;
                    g[a][l] = gj[a];
                }
            }
            let rec = gather_records(self.records, js);
            let nb = FluidNeighbour {
                dx: dx.map(lane),
                vel: rec.vel,
                g: g.map(lane),
                p: rec.p,
                rho: rec.rho,
                mu: rec.mu,
            };
            accumulate(self.model, &nb, &mut sums);
        }
        self.finish(
            w,
            sums.w.reduce_add(),
            sums.wu.map(|x| x.reduce_add()),
            sums.wp.reduce_add(),
            sums.w_rho_g_r.reduce_add(),
        )
    }

    fn state_scalar(&self, w: usize) -> WallState<D> {
        let p = self.particles;
        let mut sums = WallSums {
            w: 0.0f32,
            wu: [0.0f32; D],
            wp: 0.0f32,
            w_rho_g_r: 0.0f32,
        };
        for &j in self.neighbours.row(w) {
            let j = j as usize;
            let r = &self.records[j];
            let dx: [f32; D] = std::array::from_fn(|a| {
                self.periodicity.delta(p.pos_m[a][w], p.pos_m[a][j], a) as f32
            });
            let nb = FluidNeighbour {
                dx,
                vel: std::array::from_fn(|a| r.vel(a)),
                g: self.model.body_force.of(p.phase[j]),
                p: r.head[P],
                rho: r.head[RHO],
                mu: r.head[MU],
            };
            accumulate(self.model, &nb, &mut sums);
        }
        self.finish(w, sums.w, sums.wu, sums.wp, sums.w_rho_g_r)
    }
}

fn states<const D: usize, F>(walls: &[u32], out: &mut Vec<WallState<D>>, state: F)
where
    F: Fn(usize) -> WallState<D> + Sync,
{
    out.clear();
    out.par_extend(
        walls
            .par_chunks(PARTICLE_CHUNK)
            .flat_map_iter(|chunk| chunk.iter().map(|&w| state(w as usize)).collect::<Vec<_>>()),
    );
}

/// Adami states of the wall particles `walls` (SIMD).
pub fn wall_states<const D: usize>(
    inputs: &WallInputs<'_, D>,
    walls: &[u32],
    out: &mut Vec<WallState<D>>,
) {
    states(walls, out, |w| inputs.state_lanes(w));
}

/// Scalar reference of [`wall_states`].
pub fn wall_states_scalar<const D: usize>(
    inputs: &WallInputs<'_, D>,
    walls: &[u32],
    out: &mut Vec<WallState<D>>,
) {
    states(walls, out, |w| inputs.state_scalar(w));
}

/// Writes wall states into the store (p, ρ) and the neighbour records (p, ρ, ghost velocity).
pub fn apply<const D: usize>(
    particles: &mut Particles<D>,
    records: &mut [NeighbourRecord<D>],
    walls: &[u32],
    states: &[WallState<D>],
) {
    for (&w, s) in walls.iter().zip(states) {
        let w = w as usize;
        particles.p_pa[w] = s.p;
        particles.rho_kg_m3[w] = s.rho;
        let r = &mut records[w];
        r.head[P] = s.p;
        r.head[RHO] = s.rho;
        r.set_visc_vel(s.ghost_vel);
    }
}
