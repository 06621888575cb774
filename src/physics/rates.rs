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
//! [`compute_rates_and_shift_sums`] is the same pass with the particle-shifting sums of
//! [`super::shifting`] (∇C, the colour gradient, the own-phase kernel fraction, ∇u, ∇p)
//! accumulated alongside (a const generic: the plain pass carries none of it). With several
//! phases a wall neighbour's (p, ρ) is replaced by its per-phase state for the owner's phase,
//! and with `physics.interface_extrapolation` so is a neighbour of another phase (its
//! pressure continued through the owner's phase from the interface).
//!
//! [`compute_rates`] is the SIMD version (rows padded to [`LANES`], padding lanes point at i
//! itself and contribute exactly zero); [`compute_rates_scalar`] is the reference with the
//! same pair functions over the unpadded rows.
//!
//! With `physics.interface_viscosity = "distance_weighted"`, a cross-phase fluid pair's
//! viscosity is the series viscosity split by the particles' interface distances
//! ([`RateInputs::interface_distance_m`], see [`super::viscosity`]).
//!
//! With `physics.interface_state = "riemann"`, a cross-phase fluid pair takes the acoustic
//! Riemann star state of the two phases' impedances in its continuity and pressure terms
//! ([`super::interface`]); with two phases the loop picks each lane's factors by the own-side
//! mask (plain for same-phase and wall lanes), with more by a per-lane table look-up.
//!
//! With a wall function ([`super::wall_function`]) the loop is instantiated with the wall
//! pairs' viscous term left out (a second const generic; the default instantiation is the
//! plain loop) and the wall shear is added by a small pass over the near-wall particles.

use super::interface::{self, PairFactors};
use super::pairs::{
    gather_deltas, gather_records, NeighbourRecord, Rate, RateInputs, MU, P, PARTICLE_CHUNK, RHO,
    VOL,
};
use super::shifting::{self, ShiftPair, ShiftSums};
use super::{continuity, density_diffusion, pressure, viscosity, wall_function, Model, MAX_PHASES};
use crate::particles::Kind;
use crate::simd::{lane, Lane, Real, LANES};
use rayon::prelude::*;

/// Per-particle constants of the owner i.
struct Owner<T, const D: usize> {
    vel: [T; D],
    rho: T,
    p: T,
    /// p_i − p_ref as it enters the pressure gradient (sign flipped by tensile-instability
    /// control).
    p_momentum: T,
    vol: T,
    mu: T,
    diffusion: T,
    form: density_diffusion::Form,
}

/// What every owner of a pass shares, resolved once per pass rather than once per particle
/// (the per-phase diffusion forms hold divisions), in the pass's number type.
struct PassConstants<T, const D: usize> {
    /// The diffusion form of each phase.
    forms: [density_diffusion::Form; MAX_PHASES],
    /// The laminar diffusion coefficient 2δhc of each phase.
    laminar_diffusion: [f32; MAX_PHASES],
    /// Gravity, when a hydrostatic correction uses it.
    gravity: Option<[T; D]>,
    /// The diffusion subtracts each pair's hydrostatic difference.
    diffusion_hydrostatic: bool,
    /// The pressure gradient continues cross-phase pressures hydrostatically.
    interface_hydrostatic: bool,
    /// Cross-phase fluid pairs use the distance-weighted viscosity with
    /// [`Neighbour::mu_weight`] (see [`viscosity`]).
    distance_weighted: bool,
    /// Pressure subtracted from every pressure in the pressure gradient (0 or p_b).
    p_reference: T,
    /// ε h², the floor of the viscous term's r² + ε h² [m²].
    eps_h2: T,
    /// Cross-phase fluid pairs share the Riemann state ([`interface`]).
    riemann: bool,
}

impl<T: Real, const D: usize> PassConstants<T, D> {
    fn new(inputs: &RateInputs<'_, D>) -> Self {
        let model = inputs.model;
        let phase = |k: usize| k.min(model.phases.len() - 1) as u8;
        Self {
            forms: std::array::from_fn(|k| model.diffusion_form(phase(k))),
            laminar_diffusion: std::array::from_fn(|k| model.diffusion_coefficient(phase(k))),
            gravity: model.hydrostatic_gravity().map(|g| g.map(T::splat)),
            diffusion_hydrostatic: model.diffusion_hydrostatic(),
            interface_hydrostatic: model.interface_hydrostatic(),
            distance_weighted: !inputs.interface_distance_m.is_empty(),
            p_reference: T::splat(model.momentum_reference_pa),
            eps_h2: T::splat(viscosity::SINGULARITY_EPS * (model.kernel.h_m as f32).powi(2)),
            riemann: model.interface_riemann.is_some(),
        }
    }
}

/// The table slot of `phase` in [`PassConstants`] (a phase past the last reads the last, as
/// [`Model::eos`]).
#[inline(always)]
fn slot(phase: u8) -> usize {
    (phase as usize).min(MAX_PHASES - 1)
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
    /// Shifting only: 1 for a real neighbour, 0 for a padding lane.
    real: T,
    /// Shifting only: 1 for a neighbour of the owner's phase or a wall, 0 otherwise.
    own_side: T,
    /// Distance-weighted viscosity only: the owner's segment fraction w_i of the pair
    /// ([`viscosity::pair_weight`]; ½ for same-phase and wall pairs).
    mu_weight: T,
    /// Riemann interface state only: the pair's factors (plain for same-phase and wall pairs).
    interface: PairFactors<T>,
}

/// One pair's contributions (generic: the scalar and the lane loop share it).
/// With `SHIFT`, also the shifting sums of the step's first evaluation (`ONE_PHASE`: without
/// the sums that only another phase makes non-zero, see [`shifting::accumulate`]); with
/// `WALL_FUNCTION`, wall pairs carry no viscous term (the wall function's shear replaces it).
#[inline(always)]
fn accumulate<
    T: Real,
    const D: usize,
    const SHIFT: bool,
    const ONE_PHASE: bool,
    const WALL_FUNCTION: bool,
>(
    model: &Model<D>,
    pass: &PassConstants<T, D>,
    own: &Owner<T, D>,
    nb: &Neighbour<T, D>,
    sums: &mut Sums<T, D>,
    shift: &mut ShiftSums<T, D>,
) {
    let dx = &nb.dx;
    let mut r2 = dx[0] * dx[0];
    for a in 1..D {
        r2 += dx[a] * dx[a];
    }
    let r = r2.square_root();
    let f = model.kernel.grad_factor(r);
    if SHIFT {
        let pair = ShiftPair {
            w: model.kernel.w(r) * nb.real,
            grad_w: std::array::from_fn(|a| f * dx[a]),
            vol: nb.vol,
            own_side: nb.own_side,
            du: std::array::from_fn(|a| nb.visc_vel[a] - own.vel[a]),
            dp: nb.p - own.p,
        };
        shifting::accumulate::<T, D, ONE_PHASE>(&model.shifting, &pair, shift);
    }
    // Padding lanes have r = 0: the floor keeps s = 0 there when ε = 0.
    let s = f * r2 / (r2 + pass.eps_h2).maximum(T::splat(f32::MIN_POSITIVE));
    let mut u_dot_r = (own.vel[0] - nb.vel[0]) * dx[0];
    for a in 1..D {
        u_dot_r += (own.vel[a] - nb.vel[a]) * dx[a];
    }
    // Hydrostatic terms (gravity only; walls count as the owner's phase): g·r_ij and ρ_j.
    let (g_dot_r, rho_j) = match &pass.gravity {
        None => (T::splat(0.0), nb.rho),
        Some(g) => {
            let mut g_dot_r = g[0] * dx[0];
            for a in 1..D {
                g_dot_r += g[a] * dx[a];
            }
            (g_dot_r, nb.mu.negative_select(own.rho, nb.rho))
        }
    };
    let u_dot_r_continuity = if pass.riemann {
        // The pair's pressure difference less its hydrostatic part ρ̄_ij g·r_ij.
        let dp = own.p - nb.p - (own.rho + rho_j) * T::splat(0.5) * g_dot_r;
        interface::continuity_velocity(&nb.interface, u_dot_r, r, dp)
    } else {
        u_dot_r
    };
    sums.drho += continuity::pair(own.rho, nb.vol, f, u_dot_r_continuity);
    // Diffusion: the neighbour's pressure less the pair's hydrostatic difference
    // ρ̄_ij g·(r_j − r_i).
    let p_j = if pass.diffusion_hydrostatic {
        nb.p + (own.rho + rho_j) * T::splat(0.5) * g_dot_r
    } else {
        nb.p
    };
    let difference = density_diffusion::difference(&own.form, own.rho, own.p, nb.rho, p_j);
    sums.drho += density_diffusion::pair(own.diffusion, difference, nb.vol, s);
    // Momentum: a cross-phase neighbour's pressure continued through the owner's phase to
    // the pair midpoint (see `pressure`); zero for a same-phase pair at rest density.
    let p_j = if pass.interface_hydrostatic {
        nb.p - (own.rho - rho_j) * T::splat(0.5) * g_dot_r
    } else {
        nb.p
    } - pass.p_reference;
    // The Riemann pair pressure 2p* replaces p_i + p_j of the `sum` form (case check); under
    // tensile-instability control the owner's flip applies to 2p* = p_i + p_j* as to p_i + p_j.
    let (p_i, p_j) = if pass.riemann {
        let p_hat_i = own.p - pass.p_reference;
        let pair = interface::pair_pressure(&nb.interface, p_hat_i, p_j, u_dot_r, r);
        (pair + (own.p_momentum - p_hat_i), T::splat(0.0))
    } else {
        (own.p_momentum, p_j)
    };
    let pf = pressure::pair(
        model.pressure_gradient,
        p_i,
        p_j,
        own.rho,
        nb.rho,
        own.vol,
        nb.vol,
        nb.mu,
        f,
    );
    // A wall neighbour takes the owner's viscosity (method.md C.2).
    let mu_j = nb.mu.negative_select(own.mu, nb.mu);
    let mut vf = if pass.distance_weighted {
        viscosity::pair_with_mean(
            viscosity::weighted_mean(own.mu, mu_j, nb.mu_weight),
            nb.vol,
            s,
        )
    } else {
        viscosity::pair(own.mu, mu_j, nb.vol, s)
    };
    if WALL_FUNCTION {
        vf = nb.mu.negative_select(T::splat(0.0), vf);
    }
    for a in 0..D {
        sums.force[a] += pf * dx[a] + vf * (own.vel[a] - nb.visc_vel[a]);
    }
}

impl<const D: usize> RateInputs<'_, D> {
    /// (p, ρ) of neighbour j as the owner of `phase` sees it.
    #[inline(always)]
    fn seen(&self, j: usize, phase: u8, rec: &NeighbourRecord<D>) -> [f32; 2] {
        if rec.head[MU] < 0.0 {
            if let Some(s) = self.wall_by_phase.get(j) {
                return s[phase as usize];
            }
        } else if let Some(s) = self.interface_by_phase.get(j) {
            return s[phase as usize];
        }
        [rec.head[P], rec.head[RHO]]
    }

    /// The owner's segment fraction w_i of its pair with neighbour j for the viscous term
    /// ([`viscosity::pair_weight`] for a cross-phase fluid pair, ½ otherwise).
    #[inline(always)]
    fn mu_weight(&self, i: usize, j: usize) -> f32 {
        let p = self.particles;
        if p.phase[j] == p.phase[i] || self.records[j].head[MU] < 0.0 {
            return viscosity::HARMONIC_WEIGHT;
        }
        match (
            self.interface_distance_m.get(i),
            self.interface_distance_m.get(j),
        ) {
            (Some(&d_i), Some(&d_j)) => viscosity::pair_weight(d_i, d_j),
            _ => viscosity::HARMONIC_WEIGHT,
        }
    }

    /// The owner's density-diffusion coefficient (see [`Self::turbulent_diffusivity`]).
    #[inline(always)]
    fn diffusion_coefficient<T>(&self, pass: &PassConstants<T, D>, i: usize, phase: u8) -> f32 {
        let laminar = pass.laminar_diffusion[slot(phase)];
        match self.turbulent_diffusivity.get(i) {
            Some(&nu_delta) if laminar > 0.0 => laminar.max(2.0 * nu_delta),
            _ => laminar,
        }
    }

    fn owner<T: Real>(&self, pass: &PassConstants<T, D>, i: usize) -> Owner<T, D> {
        let r = &self.records[i];
        let phase = self.particles.phase[i];
        Owner {
            vel: std::array::from_fn(|a| T::splat(r.vel(a))),
            rho: T::splat(r.head[RHO]),
            p: T::splat(r.head[P]),
            p_momentum: T::splat(pressure::owner_pressure(
                r.head[P] - self.model.momentum_reference_pa,
                self.model.tensile_instability_control,
            )),
            vol: T::splat(r.head[VOL]),
            mu: T::splat(r.head[MU]),
            diffusion: T::splat(self.diffusion_coefficient(pass, i, phase)),
            form: pass.forms[slot(phase)],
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

    /// SIMD rate of particle i; with `SHIFT` also its shifting sums (`WALL_FUNCTION`: see
    /// [`accumulate`]).
    #[inline]
    fn rate_lanes<const SHIFT: bool, const ONE_PHASE: bool, const WALL_FUNCTION: bool>(
        &self,
        pass: &PassConstants<Lane, D>,
        i: usize,
    ) -> (Rate<D>, ShiftSums<f32, D>) {
        let p = self.particles;
        let phase = p.phase[i];
        let own = self.owner(pass, i);
        let xi: [f64; D] = std::array::from_fn(|a| p.pos_m[a][i]);
        let mut sums = Sums {
            force: [Lane::ZERO; D],
            drho: Lane::ZERO,
        };
        let mut shift = ShiftSums::<Lane, D>::zero();
        for js in self.neighbours.padded_row(i).as_chunks::<LANES>().0 {
            let dx = gather_deltas(self.periodicity, p, &xi, js);
            let mut rec = gather_records(self.records, js);
            if !self.interface_by_phase.is_empty()
                || (!self.wall_by_phase.is_empty() && rec.mu.simd_lt(Lane::ZERO).any())
            {
                let (mut pj, mut rhoj) = (rec.p.to_array(), rec.rho.to_array());
                for l in 0..LANES {
                    let j = js[l] as usize;
                    [pj[l], rhoj[l]] = self.seen(j, phase, &self.records[j]);
                }
                (rec.p, rec.rho) = (lane(pj), lane(rhoj));
            }
            let own_side_lanes = || {
                lane(std::array::from_fn(|l| {
                    self.own_side(phase, js[l] as usize)
                }))
            };
            let (real, own_side) = if SHIFT {
                let mut real = [0.0f32; LANES];
                for l in 0..LANES {
                    real[l] = f32::from(u8::from(js[l] as usize != i));
                }
                // One phase: every neighbour is on the owner's side (no per-lane lookups).
                let own_side = if ONE_PHASE {
                    Lane::splat(1.0)
                } else {
                    own_side_lanes()
                };
                (lane(real), own_side)
            } else {
                (Lane::ZERO, Lane::ZERO)
            };
            let mu_weight = if pass.distance_weighted {
                lane(std::array::from_fn(|l| self.mu_weight(i, js[l] as usize)))
            } else {
                Lane::splat(viscosity::HARMONIC_WEIGHT)
            };
            let interface = match &self.model.interface_riemann {
                None => PairFactors::plain(),
                // Two phases: the other phase's factors where the neighbour is not on the
                // owner's side (a wall is), plain elsewhere.
                Some(table) => match table.two_phase_factors(phase) {
                    Some(cross) => {
                        let own_side = if SHIFT { own_side } else { own_side_lanes() };
                        PairFactors::select(own_side, &PairFactors::plain(), &cross)
                    }
                    None => PairFactors::from_lanes(|l| {
                        self.interface_factors(table, phase, js[l] as usize)
                    }),
                },
            };
            let nb = Neighbour {
                dx,
                vel: rec.vel,
                visc_vel: rec.visc_vel,
                rho: rec.rho,
                p: rec.p,
                vol: rec.vol,
                mu: rec.mu,
                real,
                own_side,
                mu_weight,
                interface,
            };
            accumulate::<Lane, D, SHIFT, ONE_PHASE, WALL_FUNCTION>(
                self.model, pass, &own, &nb, &mut sums, &mut shift,
            );
        }
        let rate = self.finish(
            i,
            sums.force.map(|f| f.reduce_add()),
            sums.drho.reduce_add(),
        );
        let mut shift = shift.reduce();
        if ONE_PHASE {
            // Σ V_j W_ij over the owner's side is the sum over all; ∇c stays zero.
            shift.w_own = shift.w_all;
        }
        (rate, shift)
    }

    /// The Riemann factors of an owner of `phase` with neighbour j (plain for a wall).
    #[inline(always)]
    fn interface_factors(
        &self,
        table: &interface::InterfaceRiemann,
        phase: u8,
        j: usize,
    ) -> PairFactors<f32> {
        let p = self.particles;
        if p.kind[j] == Kind::Wall as u8 {
            PairFactors::plain()
        } else {
            table.factors(phase, p.phase[j])
        }
    }

    /// 1 if neighbour j is of the owner's phase or a wall, else 0.
    #[inline(always)]
    fn own_side(&self, phase: u8, j: usize) -> f32 {
        let p = self.particles;
        f32::from(u8::from(
            p.phase[j] == phase || p.kind[j] == Kind::Wall as u8,
        ))
    }

    /// Scalar reference of [`Self::rate_lanes`] (unpadded row, same pair functions).
    fn rate_scalar<const SHIFT: bool, const WALL_FUNCTION: bool>(
        &self,
        pass: &PassConstants<f32, D>,
        i: usize,
    ) -> (Rate<D>, ShiftSums<f32, D>) {
        let p = self.particles;
        let own = self.owner(pass, i);
        let mut sums = Sums {
            force: [0.0f32; D],
            drho: 0.0f32,
        };
        let mut shift = ShiftSums::<f32, D>::zero();
        for &j in self.neighbours.row(i) {
            let j = j as usize;
            let r = &self.records[j];
            let dx: [f32; D] = std::array::from_fn(|a| {
                self.periodicity.delta(p.pos_m[a][i], p.pos_m[a][j], a) as f32
            });
            let [p_j, rho_j] = self.seen(j, p.phase[i], r);
            let nb = Neighbour {
                dx,
                vel: std::array::from_fn(|a| r.vel(a)),
                visc_vel: std::array::from_fn(|a| r.visc_vel(a)),
                rho: rho_j,
                p: p_j,
                vol: r.head[VOL],
                mu: r.head[MU],
                real: 1.0,
                own_side: self.own_side(p.phase[i], j),
                mu_weight: self.mu_weight(i, j),
                interface: match &self.model.interface_riemann {
                    None => PairFactors::plain(),
                    Some(table) => self.interface_factors(table, p.phase[i], j),
                },
            };
            accumulate::<f32, D, SHIFT, false, WALL_FUNCTION>(
                self.model, pass, &own, &nb, &mut sums, &mut shift,
            );
        }
        (self.finish(i, sums.force, sums.drho), shift)
    }
}

fn for_integrated<const D: usize, F>(
    inputs: &RateInputs<'_, D>,
    out: &mut Vec<Rate<D>>,
    shift_out: Option<&mut Vec<ShiftSums<f32, D>>>,
    rate: F,
) where
    F: Fn(usize) -> (Rate<D>, ShiftSums<f32, D>) + Sync,
{
    let n = inputs.particles.len();
    out.resize(n, Rate::default());
    let kind = &inputs.particles.kind;
    let integrated = |i: usize| Kind::from_code(kind[i]).is_some_and(Kind::is_integrated);
    // Outflow particles are frozen (no rate) but shifted: the shifting pass sums their rows.
    let shifted_only = |i: usize| kind[i] == Kind::Outflow as u8;
    match shift_out {
        None => out
            .par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (k, o) in chunk.iter_mut().enumerate() {
                    let i = c * PARTICLE_CHUNK + k;
                    *o = if integrated(i) {
                        rate(i).0
                    } else {
                        Rate::default()
                    };
                }
            }),
        Some(shift) => {
            shift.resize(n, ShiftSums::zero());
            out.par_chunks_mut(PARTICLE_CHUNK)
                .zip(shift.par_chunks_mut(PARTICLE_CHUNK))
                .enumerate()
                .for_each(|(c, (chunk, shift_chunk))| {
                    for (k, (o, s)) in chunk.iter_mut().zip(shift_chunk).enumerate() {
                        let i = c * PARTICLE_CHUNK + k;
                        (*o, *s) = if integrated(i) {
                            rate(i)
                        } else if shifted_only(i) {
                            (Rate::default(), rate(i).1)
                        } else {
                            (Rate::default(), ShiftSums::zero())
                        };
                    }
                });
        }
    }
}

/// The rate loop in its four forms (SIMD or scalar reference, with or without the wall
/// function's instantiation), then the wall shear when the wall function is on.
fn rates_with<const D: usize, const SHIFT: bool>(
    inputs: &RateInputs<'_, D>,
    out: &mut Vec<Rate<D>>,
    shift: Option<&mut Vec<ShiftSums<f32, D>>>,
    simd: bool,
) {
    let wall_function = inputs.model.wall_function.as_ref();
    let (pass, scalar_pass) = (
        &PassConstants::<Lane, D>::new(inputs),
        &PassConstants::<f32, D>::new(inputs),
    );
    // The shifting sums of one phase skip the other phase's terms (a plain pass has none).
    let one_phase = SHIFT && inputs.model.phases.len() == 1;
    match (simd, wall_function.is_some(), one_phase) {
        (true, false, false) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_lanes::<SHIFT, false, false>(pass, i)
        }),
        (true, false, true) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_lanes::<SHIFT, true, false>(pass, i)
        }),
        (true, true, false) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_lanes::<SHIFT, false, true>(pass, i)
        }),
        (true, true, true) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_lanes::<SHIFT, true, true>(pass, i)
        }),
        (false, false, _) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_scalar::<SHIFT, false>(scalar_pass, i)
        }),
        (false, true, _) => for_integrated(inputs, out, shift, |i| {
            inputs.rate_scalar::<SHIFT, true>(scalar_pass, i)
        }),
    }
    if let Some(wall_function) = wall_function {
        wall_function::add_wall_shear(inputs, wall_function, out);
    }
}

/// du/dt and dρ/dt of every integrated particle (SIMD). Others get zero rates.
pub fn compute_rates<const D: usize>(inputs: &RateInputs<'_, D>, out: &mut Vec<Rate<D>>) {
    rates_with::<D, false>(inputs, out, None, true);
}

/// Scalar reference of [`compute_rates`].
pub fn compute_rates_scalar<const D: usize>(inputs: &RateInputs<'_, D>, out: &mut Vec<Rate<D>>) {
    rates_with::<D, false>(inputs, out, None, false);
}

/// [`compute_rates`] plus the shifting sums of every integrated and every outflow particle
/// (frozen: zero rate, but shifted), in the same pass.
pub fn compute_rates_and_shift_sums<const D: usize>(
    inputs: &RateInputs<'_, D>,
    out: &mut Vec<Rate<D>>,
    shift: &mut Vec<ShiftSums<f32, D>>,
) {
    rates_with::<D, true>(inputs, out, Some(shift), true);
}

/// Scalar reference of [`compute_rates_and_shift_sums`].
pub fn compute_rates_and_shift_sums_scalar<const D: usize>(
    inputs: &RateInputs<'_, D>,
    out: &mut Vec<Rate<D>>,
    shift: &mut Vec<ShiftSums<f32, D>>,
) {
    rates_with::<D, true>(inputs, out, Some(shift), false);
}
