//! Time integration: the symplectic predictor–corrector (Leimkuhler; DualSPHysics
//! "Symplectic"; method.md H.1) and the time-step criteria (method.md C.5).
//!
//! ```text
//! predictor:  u½ = uⁿ + ½Δt Fⁿ,   r½ = rⁿ + ½Δt uⁿ,    ρ½ = ρⁿ + ½Δt Dⁿ
//! corrector:  uⁿ⁺¹ = u½ + ½Δt F½,  rⁿ⁺¹ = r½ + ½Δt uⁿ⁺¹,  ρⁿ⁺¹ = ρⁿ (2 − ε)/(2 + ε),  ε = −(D½/ρ½) Δt
//! Δt = min( C_a h/(c_max + |u|max),  C_v h²/ν_max,  C_f sqrt(h/|a|max) )
//! ```
//!
//! The integrator owns its scratch (the state at tⁿ); the particle store stays
//! integrator-agnostic. Only fluid and buffer particles are integrated; walls stay put; inflow
//! particles drift along x with their prescribed velocity (their lattice rows stay rows) and
//! outflow particles with their frozen one, half a step per half step.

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

/// Symplectic integrator with its saved state at tⁿ.
#[derive(Clone, Debug, Default)]
pub struct Symplectic<const D: usize> {
    rho_n: Vec<f64>,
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
