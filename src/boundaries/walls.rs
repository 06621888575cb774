//! No-slip walls by fixed ghost particles (Adami, Hu & Adams 2012; method.md E).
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
//! With several phases the pressure is also extrapolated from each phase k on its own,
//!
//! ```text
//! p_w^(k) = Σ_{f∈k} [p_f + ρ_f (g_k − a_w)·r_wf] W_wf / Σ_{f∈k} W_wf,   ρ_w^(k) = EoS_k^{-1}(p_w^(k))
//! ```
//!
//! and a fluid particle of phase k sees (p_w^(k), ρ_w^(k)) ([`WallPhaseState`]). Why: the
//! mixed formula carries a water neighbour's ρ g·r over the whole distance to the wall, so near
//! the interface of a 1000:1 stratification it misplaces the light phase's wall pressure by
//! about ρ_water g Δx, a force of order (ρ_water/ρ_light) g on the light particles. Within one
//! phase the extrapolation is exact for a hydrostatic field. The mixed p_w is kept for output
//! and for single-phase cases, which skip the per-phase pass.
//!
//! Interfaces (`physics.interface_extrapolation`, an option): an owner of phase k sees a
//! neighbour j of another phase through j's own pressure continued hydrostatically from the
//! interface to j through phase k,
//!
//! ```text
//! p_j^(k) = p_j + (ρ_j − ρ0_k) |g| z_j^(k),   ρ_j^(k) = EoS_k^{-1}(p_j^(k))
//! z_j^(k) = ±(min_f |ê_up·(r_j − r_f)| − Δx/2)   over j's phase-k neighbours f (all on one side)
//! ```
//!
//! z_j^(k) is j's height above the interface with phase k, placed half a particle spacing
//! beyond the nearest k particle (exact for a layered lattice; a j with k neighbours both above
//! and below it, e.g. at a vertical interface, keeps its own state and the rate loop applies
//! the midpoint continuation). Why: the midpoint continuation of [`crate::physics::pressure`]
//! is exact only for pairs whose midpoint lies on the interface; at h/Δx = 1.5 the top water
//! row's pairs with the second light row are off by ½ (ρ_1 − ρ_2) g Δx, at h/Δx = 2 pairs are
//! off by up to (ρ_1 − ρ_2) g Δx. The pair force is no longer antisymmetric across the
//! interface (momentum is not conserved there). An extrapolation from phase k's particles
//! alone (Adami's wall formula) is exact at rest too but decouples the phases: nothing then
//! holds the pressure continuous, and the water's pressure drifted up against the light
//! phase's by 6 % of ρ_1 g H_1 in 0.1 s.
//!
//! Approach pressure (`physics.wall_approach_pressure = "riemann"`, an option): each phase-k
//! neighbour f that moves towards the wall adds the dissipative pressure of the acoustic
//! Riemann problem between f and its mirror image behind the wall (Zhang, Hu & Adams 2017,
//! J. Comput. Phys. 335; the wall form of SPHinXsys),
//!
//! ```text
//! U   = 2 max(0, (u_f − u_w)·n_w)                         (normal velocity jump to the mirror)
//! p_w^(k) += Σ_{f∈k} ρ_f c_k U min(β U/c_k, 1) W_wf / Σ_{f∈k} W_wf,   β = 3
//! ```
//!
//! n_w is the wall particle's outward unit normal (from the fluid into the wall: the sum of the
//! normals of the walled faces it lies beyond). The mixed p_w gets the same term from all
//! phases. The limiter β makes it quadratic, β ρ U² = 12 ρ u_n², at the small approach speeds
//! of a flow along a wall, and linear (ρ c U, the acoustic impedance) at impact. Why: Adami's
//! p_w is the particle's own pressure continued to the wall; a dense particle alone among
//! light neighbours (a water particle reaching the light phase's wall) then meets a wall no
//! stiffer than its own pressure, and at 1:1000 one went through it at 1.9 m/s. A receding
//! particle adds nothing.
//!
//! Walls are fixed (a_w = 0). A wall with no fluid neighbour is inactive: p_w = p_b, ρ_w = ρ0
//! and its ghost velocity is its own velocity. Wall rows in the neighbour list hold fluid-like
//! neighbours only; their padding lanes point at the wall itself and are weighted out by the
//! wall marker in the record's viscosity slot, so the Shepard sum Σ W never sees the wall's own
//! W(0).

use crate::particles::Particles;
use crate::physics::pairs::{gather_records, NeighbourRecord, MU, P, PARTICLE_CHUNK, RHO};
use crate::physics::{Model, WallPhaseState, MAX_PHASES};
use crate::simd::{lane, Lane, Real, LANES};
use rayon::prelude::*;

/// Shepard sums below this fraction of W(0) mark a wall particle as inactive.
const INACTIVE_WEIGHT_FRACTION: f32 = 1e-6;

/// Limiter slope β of the approach pressure, min(β U/c, 1) (Zhang, Hu & Adams 2017).
pub const APPROACH_LIMITER: f32 = 3.0;

/// Approach pressure ρ c U min(β U/c, 1) of a neighbour with normal velocity u_n towards the
/// wall (`u_n` = (u_f − u_w)·n_w), density ρ and sound speed c.
#[inline(always)]
pub fn approach_pressure<T: Real>(u_n: T, rho: T, c: T) -> T {
    let jump = (u_n * T::splat(2.0)).maximum(T::splat(0.0));
    rho * c * jump * (T::splat(APPROACH_LIMITER) * jump / c).minimum(T::splat(1.0))
}

/// The wall's side of the approach pressure: its outward normal and velocity.
struct WallSide<T, const D: usize> {
    normal: [T; D],
    vel: [T; D],
}

/// Extrapolated state of one wall particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallState<const D: usize> {
    /// Wall pressure p_w [Pa].
    pub p: f32,
    /// Wall density ρ_w [kg/m^3].
    pub rho: f32,
    /// Ghost velocity 2u_w − ũ_w [m/s].
    pub ghost_vel: [f32; D],
    /// What a fluid particle of each phase sees (used with more than one phase).
    pub by_phase: WallPhaseState,
}

struct WallSums<T, const D: usize> {
    w: T,
    wu: [T; D],
    /// Σ_{f∈k} W_wf per phase.
    w_k: [T; MAX_PHASES],
    /// Σ_{f∈k} (p_f + ρ_f g·r_wf) W_wf per phase.
    wp_k: [T; MAX_PHASES],
}

impl<T: Real, const D: usize> WallSums<T, D> {
    fn zero() -> Self {
        let z = T::splat(0.0);
        Self {
            w: z,
            wu: [z; D],
            w_k: [z; MAX_PHASES],
            wp_k: [z; MAX_PHASES],
        }
    }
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
    /// 1 where the neighbour belongs to phase k, else 0 (first `phases` entries).
    in_phase: [T; MAX_PHASES],
    /// Sound speed of the neighbour's phase [m/s] (gathered and read only with the approach
    /// pressure).
    c: T,
}

#[inline(always)]
fn accumulate<T: Real, const D: usize>(
    model: &Model<D>,
    wall: Option<&WallSide<T, D>>,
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
    let mut p = nb.p + nb.rho * g_dot_r;
    if let Some(wall) = wall {
        let mut u_n = (nb.vel[0] - wall.vel[0]) * wall.normal[0];
        for a in 1..D {
            u_n += (nb.vel[a] - wall.vel[a]) * wall.normal[a];
        }
        p += approach_pressure(u_n, nb.rho, nb.c);
    }
    let wp = w * p;
    for k in 0..model.phases.len() {
        sums.w_k[k] += w * nb.in_phase[k];
        sums.wp_k[k] += wp * nb.in_phase[k];
    }
}

/// Inputs of the wall pass (fluid entries of the records are read).
pub use crate::physics::NeighbourPass as WallInputs;

impl<const D: usize> WallInputs<'_, D> {
    /// The wall's side of the approach pressure at wall particle `w`, if the model has it.
    fn wall_side<T: Real>(&self, w: usize) -> Option<WallSide<T, D>> {
        if !self.model.wall_approach {
            return None;
        }
        let p = self.particles;
        let normal = crate::geometry::outward_normal_beyond(
            &self.model.walls,
            &std::array::from_fn(|a| p.pos_m[a][w]),
        );
        Some(WallSide {
            normal: normal.map(T::splat),
            vel: std::array::from_fn(|a| T::splat(p.vel_m_s[a][w] as f32)),
        })
    }

    fn finish(&self, w: usize, sw: f32, swu: [f32; D], w_k: &[f32], wp_k: &[f32]) -> WallState<D> {
        let p = self.particles;
        let eos = self.model.eos(p.phase[w]);
        let u_w: [f32; D] = std::array::from_fn(|a| p.vel_m_s[a][w] as f32);
        let floor = INACTIVE_WEIGHT_FRACTION * self.model.kernel.w(0.0f32);
        if sw <= floor {
            let rest = [eos.background_pressure_pa, eos.rest_density_kg_m3];
            return WallState {
                p: rest[0],
                rho: rest[1],
                ghost_vel: u_w,
                by_phase: std::array::from_fn(|k| {
                    self.model.phases.get(k).map_or(rest, |ph| {
                        [ph.eos.background_pressure_pa, ph.eos.rest_density_kg_m3]
                    })
                }),
            };
        }
        let p_w = wp_k.iter().sum::<f32>() / sw;
        WallState {
            p: p_w,
            rho: eos.density(p_w as f64) as f32,
            ghost_vel: std::array::from_fn(|a| 2.0 * u_w[a] - swu[a] / sw),
            by_phase: std::array::from_fn(|k| match self.model.phases.get(k) {
                Some(ph) => {
                    let p_k = if w_k[k] > floor {
                        wp_k[k] / w_k[k]
                    } else {
                        p_w
                    };
                    [p_k, ph.eos.density(p_k as f64) as f32]
                }
                None => [p_w, eos.density(p_w as f64) as f32],
            }),
        }
    }

    fn state_lanes(&self, w: usize) -> WallState<D> {
        let p = self.particles;
        let xw: [f64; D] = std::array::from_fn(|a| p.pos_m[a][w]);
        let mut sums = WallSums::<Lane, D>::zero();
        let wall = self.wall_side::<Lane>(w);
        for js in self.neighbours.padded_row(w).as_chunks::<LANES>().0 {
            let mut dx = [[0.0f32; LANES]; D];
            let mut g = [[0.0f32; LANES]; D];
            let mut in_phase = [[0.0f32; LANES]; MAX_PHASES];
            let mut c = [0.0f32; LANES];
            for l in 0..LANES {
                let j = js[l] as usize;
                let gj = self.model.body_force.of(p.phase[j]);
                if wall.is_some() {
                    c[l] = self.model.eos(p.phase[j]).sound_speed_m_s;
                }
                for a in 0..D {
                    dx[a][l] = self.periodicity.delta(xw[a], p.pos_m[a][j], a) as f32;
                    g[a][l] = gj[a];
                }
                if let Some(slot) = in_phase.get_mut(p.phase[j] as usize) {
                    slot[l] = 1.0;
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
                in_phase: in_phase.map(lane),
                c: lane(c),
            };
            accumulate(self.model, wall.as_ref(), &nb, &mut sums);
        }
        self.finish(
            w,
            sums.w.reduce_add(),
            sums.wu.map(|x| x.reduce_add()),
            &sums.w_k.map(|x| x.reduce_add()),
            &sums.wp_k.map(|x| x.reduce_add()),
        )
    }

    fn state_scalar(&self, w: usize) -> WallState<D> {
        let p = self.particles;
        let mut sums = WallSums::<f32, D>::zero();
        let wall = self.wall_side::<f32>(w);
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
                in_phase: std::array::from_fn(|k| f32::from(u8::from(p.phase[j] as usize == k))),
                c: self.model.eos(p.phase[j]).sound_speed_m_s,
            };
            accumulate(self.model, wall.as_ref(), &nb, &mut sums);
        }
        self.finish(w, sums.w, sums.wu, &sums.w_k, &sums.wp_k)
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

/// Per-phase states of every fluid-like particle seen by the other phases' owners, indexed by
/// particle (walls, and particles whose height above phase k is undefined, keep their own
/// (p, ρ) there; the rate loop then applies the midpoint continuation).
pub fn interface_states<const D: usize>(inputs: &WallInputs<'_, D>, out: &mut Vec<WallPhaseState>) {
    let p = inputs.particles;
    let model = inputs.model;
    let g = model.gravity_m_s2;
    let g_norm = g.iter().map(|x| x * x).sum::<f32>().sqrt();
    let up: [f32; D] = std::array::from_fn(|a| -g[a] / g_norm);
    let half_dx = 0.5 * model.dx_m as f32;
    let support = model.kernel.support_m() as f32;
    out.clear();
    out.par_extend(
        (0..p.len())
            .into_par_iter()
            .with_min_len(PARTICLE_CHUNK)
            .map(|j| {
                let rec = &inputs.records[j];
                let own = [rec.head[P], rec.head[RHO]];
                let mut state = [own; MAX_PHASES];
                if p.kind[j] == crate::particles::Kind::Wall as u8 {
                    return state;
                }
                // Per phase k: the smallest height of j above a k neighbour and the smallest depth
                // below one (both ≥ 0; infinite when there is none).
                let mut above = [f32::INFINITY; MAX_PHASES];
                let mut below = [f32::INFINITY; MAX_PHASES];
                for &f in inputs.neighbours.row(j) {
                    let f = f as usize;
                    let k = p.phase[f] as usize;
                    if inputs.records[f].head[MU] < 0.0
                        || k == p.phase[j] as usize
                        || k >= MAX_PHASES
                    {
                        continue;
                    }
                    let dx: [f32; D] = std::array::from_fn(|a| {
                        inputs.periodicity.delta(p.pos_m[a][j], p.pos_m[a][f], a) as f32
                    });
                    if dx.iter().map(|x| x * x).sum::<f32>() >= support * support {
                        continue;
                    }
                    let z: f32 = (0..D).map(|a| up[a] * dx[a]).sum();
                    if z > 0.0 {
                        above[k] = above[k].min(z);
                    } else {
                        below[k] = below[k].min(-z);
                    }
                }
                let rho_j = own[1];
                for (k, ph) in model.phases.iter().enumerate() {
                    // Height of j above the interface with phase k: half a spacing beyond the nearest
                    // k particle, when all of them lie on one side.
                    let height = match (above[k].is_finite(), below[k].is_finite()) {
                        (true, false) => (above[k] - half_dx).max(0.0),
                        (false, true) => -(below[k] - half_dx).max(0.0),
                        _ => continue,
                    };
                    let p_k = own[0] + (rho_j - ph.eos.rest_density_kg_m3) * g_norm * height;
                    state[k] = [p_k, ph.eos.density(p_k as f64) as f32];
                }
                state
            }),
    );
}

/// Writes wall states into the store (p, ρ) and the neighbour records (p, ρ, ghost velocity),
/// and, with more than one phase, the per-phase states into `by_phase` (indexed by particle;
/// left empty for a single phase).
pub fn apply<const D: usize>(
    particles: &mut Particles<D>,
    records: &mut [NeighbourRecord<D>],
    walls: &[u32],
    states: &[WallState<D>],
    phases: usize,
    by_phase: &mut Vec<WallPhaseState>,
) {
    // Entries of non-wall particles are never read, so the buffer is only grown.
    if phases > 1 {
        by_phase.resize(particles.len(), [[0.0; 2]; MAX_PHASES]);
    } else {
        by_phase.clear();
    }
    for (&w, s) in walls.iter().zip(states) {
        let w = w as usize;
        if let Some(slot) = by_phase.get_mut(w) {
            *slot = s.by_phase;
        }
        particles.p_pa[w] = s.p;
        particles.rho_kg_m3[w] = s.rho as f64;
        let r = &mut records[w];
        r.head[P] = s.p;
        r.head[RHO] = s.rho;
        r.set_visc_vel(s.ghost_vel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHO: f32 = 1000.0;
    const C: f32 = 25.0;

    #[test]
    fn approach_pressure_is_zero_on_recession_quadratic_when_slow_and_acoustic_at_impact() {
        assert_eq!(approach_pressure(-1.0f32, RHO, C), 0.0);
        assert_eq!(approach_pressure(0.0f32, RHO, C), 0.0);
        // Slow: ρ c U (β U/c) = 4β ρ u_n².
        let slow = 0.1f32;
        let quadratic = 4.0 * APPROACH_LIMITER * RHO * slow * slow;
        assert!((approach_pressure(slow, RHO, C) - quadratic).abs() < 1e-3 * quadratic);
        // Fast (β U > c): the acoustic impedance times the jump, ρ c 2 u_n.
        let fast = 5.0f32;
        assert_eq!(approach_pressure(fast, RHO, C), RHO * C * 2.0 * fast);
    }
}
