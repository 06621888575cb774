//! The leapfrog integrator (`pipesph::integrate::Leapfrog`) on one particle with prescribed
//! rates: exact under a constant force, energy and phase kept on an oscillator, prescribed
//! particles drifting without a pending kick.

use crate::common::repo;
use pipesph::integrate::Leapfrog;
use pipesph::neighbours::Periodicity;
use pipesph::particles::{Kind, ParticleRecord, Particles};
use pipesph::physics::pairs::Rate;
use pipesph::physics::Model;
fn model() -> Model<2> {
    let path = repo().join("cases/poiseuille_2d.toml");
    let path = path.as_path();
    let text = std::fs::read_to_string(path).unwrap();
    let case = pipesph::case::resolve(pipesph::case::parse(&text, path, &[]).unwrap(), path);
    pipesph::setup::model(&case.unwrap())
}

/// One particle of `kind` at `x` with velocity `u`.
fn store(kind: Kind, x: f64, u: f64, rho: f64) -> Particles<2> {
    let mut p = Particles::default();
    p.push(ParticleRecord {
        pos_m: [x, 0.0],
        vel_m_s: [u, 0.0],
        pending_kick_m_s: [0.0; 2],
        rho_kg_m3: rho,
        pending_drho_kg_m3: 0.0,
        kick_pending: 0,
        p_pa: 0.0,
        mass_kg: 1.0,
        phase: 0,
        kind: kind as u8,
        id: 0,
    });
    p
}

/// `steps` leapfrog steps of length `dt`, the rates from `rate(x, u)` of the state each
/// step evaluates (the predicted one, as the solver does).
fn leapfrog(p: &mut Particles<2>, steps: usize, dt: f64, rate: impl Fn(f64, f64) -> Rate<2>) {
    let (model, per) = (model(), Periodicity::none());
    let mut previous_dt = 0.0;
    for _ in 0..steps {
        let rates = [rate(p.pos_m[0][0], p.vel_m_s[0][0])];
        Leapfrog::complete(p, &rates, previous_dt, &model);
        Leapfrog::advance(p, &rates, dt, &per, &model);
        previous_dt = dt;
    }
    let rates = [rate(p.pos_m[0][0], p.vel_m_s[0][0])];
    Leapfrog::complete(p, &rates, previous_dt, &model);
}

#[test]
fn the_leapfrog_is_exact_under_a_constant_force_and_density_rate() {
    let (g, d) = (-9.81f32, 0.5f32);
    let mut p = store(Kind::Fluid, 1.0, 2.0, 1000.0);
    let (steps, dt) = (1000, 1e-3);
    leapfrog(&mut p, steps, dt, |_, _| Rate {
        acc: [g, 0.0],
        drho: d,
    });
    let t = steps as f64 * dt;
    let (g, d) = (g as f64, d as f64);
    assert!((p.pos_m[0][0] - (1.0 + 2.0 * t + 0.5 * g * t * t)).abs() < 1e-12);
    assert!((p.vel_m_s[0][0] - (2.0 + g * t)).abs() < 1e-12);
    // Four f64 roundings a step of half an ulp at 1000 kg/m³ (5.7e-14) bound the error.
    let rho_error = (p.rho_kg_m3[0] - (1000.0 + d * t)).abs();
    assert!(rho_error < 4.0 * 1000.0 * 5.7e-14, "{rho_error}");
}

#[test]
fn the_leapfrog_keeps_an_oscillators_energy_and_phase_over_twenty_periods() {
    // ẍ = −ω² x from x = 1 at rest, ω Δt = 0.05: velocity Verlet bounds the energy error
    // by (ω Δt)²/4 and shifts the frequency by (ω Δt)²/24; an explicit Euler step would
    // grow the energy by e^{ω² Δt t} (a factor 500 here), a first-order completion by
    // several per cent.
    let omega = 2.0 * std::f64::consts::PI;
    let dt = 0.05 / omega;
    let steps = (20.0 / (omega * dt / (2.0 * std::f64::consts::PI))) as usize;
    let mut p = store(Kind::Fluid, 1.0, 0.0, 1000.0);
    let mut worst = 0.0f64;
    let (model, per) = (model(), Periodicity::none());
    let mut previous_dt = 0.0;
    let rate = |x: f64| Rate {
        acc: [(-omega * omega * x) as f32, 0.0],
        drho: 0.0,
    };
    for _ in 0..steps {
        let rates = [rate(p.pos_m[0][0])];
        Leapfrog::complete(&mut p, &rates, previous_dt, &model);
        let (x, u) = (p.pos_m[0][0], p.vel_m_s[0][0]);
        worst = worst.max(((omega * x).powi(2) + u * u) / (omega * omega) - 1.0);
        Leapfrog::advance(&mut p, &rates, dt, &per, &model);
        previous_dt = dt;
    }
    assert!(
        worst.abs() < 0.25 * 0.05f64.powi(2) * 1.01,
        "energy error {worst}"
    );
    let t = steps as f64 * dt;
    let drift = (p.pos_m[0][0] - (omega * t).cos()).abs();
    assert!(drift < 0.02, "phase error: x = {}", p.pos_m[0][0]);
}

#[test]
fn prescribed_particles_drift_a_whole_step_and_keep_no_pending_kick() {
    let mut p = store(Kind::Inflow, 0.0, 3.0, 1000.0);
    leapfrog(&mut p, 10, 1e-3, |_, _| Rate {
        acc: [5.0, 0.0],
        drho: 1.0,
    });
    assert!((p.pos_m[0][0] - 0.03).abs() < 1e-12);
    assert_eq!(p.vel_m_s[0][0], 3.0);
    assert_eq!(p.rho_kg_m3[0], 1000.0);
    assert_eq!((p.kick_pending[0], p.pending_kick_m_s[0][0]), (0, 0.0));
}
