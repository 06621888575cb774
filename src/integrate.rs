//! Time integration (method.md H.1) and the time-step criteria (method.md C.5): the
//! symplectic predictor–corrector (Leimkuhler; DualSPHysics "Symplectic"), two rate
//! evaluations per step, and the kick–drift–kick leapfrog (velocity Verlet), one.
//!
//! ```text
//! symplectic, predictor:  u½ = uⁿ + ½Δt Fⁿ,   r½ = rⁿ + ½Δt uⁿ,    ρ½ = ρⁿ + ½Δt Dⁿ
//!             corrector:  uⁿ⁺¹ = u½ + ½Δt F½,  rⁿ⁺¹ = r½ + ½Δt uⁿ⁺¹,  ρⁿ⁺¹ = ρⁿ (2 − ε)/(2 + ε),  ε = −(D½/ρ½) Δt
//! leapfrog:   u½ = uⁿ + ½Δt Fⁿ,   rⁿ⁺¹ = rⁿ + Δt u½,   ρ½ = ρⁿ + ½Δt Dⁿ
//!             predicted end state ũⁿ⁺¹ = u½ + ½Δt Fⁿ,  ρ̃ⁿ⁺¹ = ρ½ + ½Δt Dⁿ   (the rates are evaluated on it)
//!             completed by the next step's rates: uⁿ⁺¹ = ũⁿ⁺¹ + ½Δt (Fⁿ⁺¹ − Fⁿ),  ρ likewise
//! Δt = min( C_a h/(c_max + |u|max),  C_v h²/ν_max,  C_f sqrt(h/|a|max) )
//! ```
//!
//! The symplectic integrator owns its scratch (the density at tⁿ). The leapfrog keeps its
//! pending half kick in the store (`pending_kick_m_s`, `pending_drho_kg_m3`, `kick_pending`),
//! so that a Morton sort, a spawn or a deletion between two steps carries it along. Only fluid
//! and buffer particles are integrated; walls stay put; inflow particles drift along x with
//! their prescribed velocity (their lattice rows stay rows) and outflow particles with their
//! frozen one.

use crate::neighbours::Periodicity;
use crate::particles::{Kind, Particles};
use crate::physics::pairs::Rate;
use crate::physics::Model;
use rayon::prelude::*;

/// Time-step factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepFactors {
    /// Acoustic CFL factor C_a.
    pub acoustic: f64,
    /// Viscous factor C_v.
    pub viscous: f64,
    /// Body-force factor C_f.
    pub force: f64,
}

/// Δt [s] from the current maximum speed and acceleration of the integrated particles.
pub fn time_step<const D: usize>(
    model: &Model<D>,
    factors: &TimeStepFactors,
    max_speed_m_s: f64,
    max_acceleration_m_s2: f64,
    max_closure_diffusivity_m2_s: f64,
) -> f64 {
    let h = model.kernel.h_m;
    let acoustic = factors.acoustic * h / (model.max_sound_speed() + max_speed_m_s);
    let nu = model.max_kinematic_viscosity() + max_closure_diffusivity_m2_s;
    let viscous = if nu > 0.0 {
        factors.viscous * h * h / nu
    } else {
        f64::INFINITY
    };
    let force = if max_acceleration_m_s2 > 0.0 {
        factors.force * (h / max_acceleration_m_s2).sqrt()
    } else {
        f64::INFINITY
    };
    acoustic.min(viscous).min(force)
}

/// Largest |u| over fluid-like particles (prescribed inflow and frozen outflow particles move
/// too) and |du/dt| over integrated ones (exact max: independent of threads).
pub fn max_speed_and_acceleration<const D: usize>(
    particles: &Particles<D>,
    rates: &[Rate<D>],
) -> (f64, f64) {
    (0..particles.len())
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&i| Kind::from_code(particles.kind[i]).is_some_and(Kind::is_fluid_like))
        .map(|i| {
            let u2: f64 = (0..D).map(|a| particles.vel_m_s[a][i].powi(2)).sum();
            let a2: f32 = rates
                .get(i)
                .map_or(0.0, |r| r.acc.iter().map(|x| x * x).sum());
            (u2.sqrt(), a2.sqrt() as f64)
        })
        .reduce(|| (0.0, 0.0), |x, y| (x.0.max(y.0), x.1.max(y.1)))
}

/// The time integration scheme (case key `time.integrator`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scheme {
    /// Symplectic predictor–corrector: two rate evaluations per step.
    #[default]
    Symplectic,
    /// Kick–drift–kick leapfrog: one rate evaluation per step.
    Leapfrog,
}

impl Scheme {
    /// The share of the viscous time-step factor C_v the scheme takes. With one evaluation
    /// per step the leapfrog's stable range for a velocity-dependent force is a quarter of the
    /// predictor–corrector's two half steps (on the negative real axis, z = λΔt ≥ −1 against
    /// −4: the linear analysis in method.md H.1), so it takes a quarter of C_v to keep the same
    /// margin. Measured: the stacked 1:1000 co-current flow diverges with the leapfrog at the
    /// full C_v = 0.125 and passes with the symplectic errors at half of it.
    pub fn viscous_share(self) -> f64 {
        match self {
            Scheme::Symplectic => 1.0,
            Scheme::Leapfrog => 0.25,
        }
    }
}

/// Symplectic integrator with its saved state at tⁿ.
#[derive(Clone, Debug, Default)]
pub struct Symplectic<const D: usize> {
    rho_n: Vec<f64>,
}

/// The kick–drift–kick leapfrog: one rate evaluation per step (the evaluation at the start of
/// step n + 1 serves both the closing half kick of step n and the opening one of step n + 1).
/// Stateless: the pending half kick lives in the store.
pub struct Leapfrog;

impl Leapfrog {
    /// Completes the closing half kick of the previous step (length `previous_dt`) with the
    /// rates of the current state: u = ũ − pending + ½Δt F, ρ likewise, for the particles whose
    /// kick the previous step predicted. The prediction added the pending kick as the very
    /// `f32` it is stored as, so taking it back leaves u½ + ½Δt F to `f64` rounding: the
    /// `f32` store of the kick never reaches the state.
    pub fn complete<const D: usize>(
        particles: &mut Particles<D>,
        rates: &[Rate<D>],
        previous_dt: f64,
        model: &Model<D>,
    ) {
        let half = 0.5 * previous_dt;
        let Particles {
            vel_m_s,
            pending_kick_m_s,
            rho_kg_m3,
            pending_drho_kg_m3,
            kick_pending,
            ..
        } = particles;
        for a in 0..D {
            let pending = &pending_kick_m_s[a];
            vel_m_s[a].par_iter_mut().enumerate().for_each(|(i, v)| {
                if kick_pending[i] != 0 {
                    *v += half * rates[i].acc[a] as f64 - pending[i] as f64;
                }
            });
        }
        rho_kg_m3.par_iter_mut().enumerate().for_each(|(i, r)| {
            if kick_pending[i] != 0 {
                *r += half * rates[i].drho as f64 - pending_drho_kg_m3[i] as f64;
            }
        });
        refresh_pressure(particles, model);
    }

    /// The opening half kick with the current rates, the drift over Δt, and the predicted
    /// closing half kick (recorded as pending); inflow and outflow particles drift over Δt.
    pub fn advance<const D: usize>(
        particles: &mut Particles<D>,
        rates: &[Rate<D>],
        dt: f64,
        per: &Periodicity<D>,
        model: &Model<D>,
    ) {
        let half = 0.5 * dt;
        let Particles {
            pos_m,
            vel_m_s,
            pending_kick_m_s,
            rho_kg_m3,
            pending_drho_kg_m3,
            kick_pending,
            kind: kinds,
            ..
        } = particles;
        let (inflow, outflow) = (Kind::Inflow as u8, Kind::Outflow as u8);
        for a in 0..D {
            pos_m[a]
                .par_iter_mut()
                .zip(vel_m_s[a].par_iter_mut())
                .zip(pending_kick_m_s[a].par_iter_mut())
                .enumerate()
                .for_each(|(i, ((x, v), pending))| {
                    let k = kinds[i];
                    if is_integrated(k) {
                        let kick = half * rates[i].acc[a] as f64;
                        let v_half = *v + kick;
                        *x = per.wrap(*x + dt * v_half, a);
                        // The prediction adds the kick as the `f32` it is stored as.
                        *pending = kick as f32;
                        *v = v_half + *pending as f64;
                    } else {
                        if k == outflow || (k == inflow && a == 0) {
                            *x += dt * *v;
                        }
                        *pending = 0.0;
                    }
                });
        }
        rho_kg_m3
            .par_iter_mut()
            .zip(pending_drho_kg_m3.par_iter_mut())
            .zip(kick_pending.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((r, pending), flag))| {
                if is_integrated(kinds[i]) {
                    let step = half * rates[i].drho as f64;
                    *pending = step as f32;
                    *r += step + *pending as f64;
                    *flag = 1;
                } else {
                    *pending = 0.0;
                    *flag = 0;
                }
            });
        refresh_pressure(particles, model);
    }
}

impl<const D: usize> Symplectic<D> {
    /// Predictor half step: advances integrated particles from tⁿ to tⁿ⁺½ with rates Fⁿ, Dⁿ.
    pub fn predict(
        &mut self,
        particles: &mut Particles<D>,
        rates: &[Rate<D>],
        dt: f64,
        per: &Periodicity<D>,
        model: &Model<D>,
    ) {
        self.rho_n.clear();
        self.rho_n.extend_from_slice(&particles.rho_kg_m3);
        let half = 0.5 * dt;
        update(particles, half, |a, x, u_n, i| {
            let v_half = u_n + half * rates[i].acc[a] as f64;
            (per.wrap(x + half * u_n, a), v_half)
        });
        let Particles {
            rho_kg_m3, kind, ..
        } = particles;
        rho_kg_m3.par_iter_mut().enumerate().for_each(|(i, r)| {
            if is_integrated(kind[i]) {
                *r += half * rates[i].drho as f64;
            }
        });
        refresh_pressure(particles, model);
    }

    /// Corrector half step: from tⁿ⁺½ to tⁿ⁺¹ with the rates F½, D½ of the half state.
    pub fn correct(
        &mut self,
        particles: &mut Particles<D>,
        rates: &[Rate<D>],
        dt: f64,
        per: &Periodicity<D>,
        model: &Model<D>,
    ) {
        let half = 0.5 * dt;
        update(particles, half, |a, x, v, i| {
            let v_new = v + half * rates[i].acc[a] as f64;
            (per.wrap(x + half * v_new, a), v_new)
        });
        let rho_n = &self.rho_n;
        let Particles {
            rho_kg_m3, kind, ..
        } = particles;
        rho_kg_m3.par_iter_mut().enumerate().for_each(|(i, r)| {
            if is_integrated(kind[i]) {
                let eps = -(rates[i].drho as f64 / *r) * dt;
                *r = rho_n[i] * (2.0 - eps) / (2.0 + eps);
            }
        });
        refresh_pressure(particles, model);
    }
}

#[inline]
fn is_integrated(kind: u8) -> bool {
    Kind::from_code(kind).is_some_and(Kind::is_integrated)
}

/// Applies `f(axis, x, v, i) -> (x', v')` to integrated particles, axis by axis, and drifts
/// inflow (along x only) and outflow particles by `half_dt` with their own velocity.
fn update<const D: usize, F>(particles: &mut Particles<D>, half_dt: f64, f: F)
where
    F: Fn(usize, f64, f64, usize) -> (f64, f64) + Sync,
{
    let Particles {
        pos_m,
        vel_m_s,
        kind: kinds,
        ..
    } = particles;
    let (inflow, outflow) = (Kind::Inflow as u8, Kind::Outflow as u8);
    for a in 0..D {
        pos_m[a]
            .par_iter_mut()
            .zip(vel_m_s[a].par_iter_mut())
            .enumerate()
            .for_each(|(i, (x, v))| {
                let k = kinds[i];
                if is_integrated(k) {
                    let (x1, v1) = f(a, *x, *v, i);
                    *x = x1;
                    *v = v1;
                } else if k == outflow || (k == inflow && a == 0) {
                    *x += half_dt * *v;
                }
            });
    }
}

/// p = EoS(ρ) for every fluid-like particle (walls get theirs from the wall pass).
pub fn refresh_pressure<const D: usize>(particles: &mut Particles<D>, model: &Model<D>) {
    let Particles {
        rho_kg_m3,
        p_pa,
        phase,
        kind,
        ..
    } = particles;
    p_pa.par_iter_mut().enumerate().for_each(|(i, p)| {
        if kind[i] != Kind::Wall as u8 {
            *p = model.eos(phase[i]).pressure(rho_kg_m3[i]) as f32;
        }
    });
}
