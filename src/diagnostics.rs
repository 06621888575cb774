//! Health checks and deterministic reductions.
//!
//! [`health_check`] runs after every step: a NaN or infinite field, a density outside
//! `ρ0 (1 ± max_density_deviation)`, a particle outside the domain grown by the wall layers, a
//! particle beyond the surface of a wall (the domain face the wall stands on), or, with open
//! boundaries, a fluid-like particle count N with |N/N0 − 1| above `max_particle_count_drift`
//! stops the run, and so does a fluid-like particle faster than `max_mach_number` times its
//! phase's sound speed. A particle's failure names the first offending particle (lowest array index,
//! so the report does not depend on the thread count) by its stable id, its position and its
//! phase; a count failure has particle id −1 and the count as its value.

use crate::geometry::{Surface, Wall};
use crate::particles::{Kind, Particles};
use crate::physics::Model;
use rayon::prelude::*;

/// What went unphysical, where and when.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Unphysical {
    /// Step at which it was detected.
    pub step: u64,
    /// Simulated time [s].
    pub time_s: f64,
    /// Stable id of the first offending particle (−1 for the particle count).
    pub particle_id: i64,
    /// Its position [m] (empty for the particle count).
    pub position_m: Vec<f64>,
    /// Its phase's name (empty for the particle count).
    pub phase: String,
    /// Field name (`rho_kg_m3`, `p_pa`, `vel_m_s`, `pos_m`, `particle_count`).
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
    /// What is wrong with it.
    pub reason: String,
}

impl std::fmt::Display for Unphysical {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "step {} (t = {:.6e} s): ", self.step, self.time_s)?;
        if self.particle_id >= 0 {
            let at: Vec<String> = self.position_m.iter().map(|x| format!("{x:.6e}")).collect();
            write!(
                f,
                "particle id {} (phase {}, at ({}) m): ",
                self.particle_id,
                self.phase,
                at.join(", ")
            )?;
        }
        write!(f, "{} = {:e}: {}", self.field, self.value, self.reason)
    }
}

/// Limits checked by [`health_check`].
#[derive(Clone, Debug, PartialEq)]
pub struct HealthLimits<const D: usize> {
    /// Largest |ρ/ρ0 − 1|.
    pub max_density_deviation: f64,
    /// Lower corner of the box particles must stay in [m].
    pub lower_m: [f64; D],
    /// Upper corner [m].
    pub upper_m: [f64; D],
    /// The walls whose surface a particle must not cross (empty when the check is off).
    pub walls: Vec<Wall<D>>,
    /// Allowed count drift of the fluid-like particles against N0, for open boundaries.
    pub count: Option<CountLimit>,
    /// Largest |u|/c of a fluid-like particle (c its phase's sound speed).
    pub max_mach_number: f64,
}

/// The fluid-like particle count an open-boundary run must keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CountLimit {
    /// N0: the count at step 0 (from the case's setup, so a restarted run has the same).
    pub reference: usize,
    /// Largest allowed |N/N0 − 1|.
    pub max_drift: f64,
}

type Finding = (usize, &'static str, f64, String);

/// First unphysical particle, if any (checks fluid-like particles).
pub fn health_check<const D: usize>(
    particles: &Particles<D>,
    model: &Model<D>,
    limits: &HealthLimits<D>,
    step: u64,
    time_s: f64,
) -> Option<Unphysical> {
    let found: Option<Finding> = (0..particles.len())
        .into_par_iter()
        .with_min_len(1024)
        .filter_map(|i| check_particle(particles, model, limits, i))
        .min_by_key(|f| f.0);
    if let Some((i, field, value, reason)) = found {
        return Some(Unphysical {
            step,
            time_s,
            particle_id: particles.id[i],
            position_m: (0..D).map(|a| particles.pos_m[a][i]).collect(),
            phase: model
                .phases
                .get(particles.phase[i] as usize)
                .map_or_else(|| particles.phase[i].to_string(), |p| p.name.clone()),
            field,
            value,
            reason,
        });
    }
    let limit = limits.count?;
    let n = particles
        .kind
        .iter()
        .filter(|&&k| k != Kind::Wall as u8)
        .count();
    let drift = n as f64 / limit.reference.max(1) as f64 - 1.0;
    (drift.abs() > limit.max_drift).then(|| Unphysical {
        step,
        time_s,
        particle_id: -1,
        position_m: Vec::new(),
        phase: String::new(),
        field: "particle_count",
        value: n as f64,
        reason: format!(
            "the fluid-like particle count drifted by {:+.2} % from {} (allowed ±{} %)",
            100.0 * drift,
            limit.reference,
            100.0 * limit.max_drift
        ),
    })
}

fn check_particle<const D: usize>(
    p: &Particles<D>,
    model: &Model<D>,
    limits: &HealthLimits<D>,
    i: usize,
) -> Option<Finding> {
    if p.kind[i] == Kind::Wall as u8 {
        return None;
    }
    let rho = p.rho_kg_m3[i];
    if !rho.is_finite() {
        return Some((i, "rho_kg_m3", rho, "not finite".into()));
    }
    if !p.p_pa[i].is_finite() {
        return Some((i, "p_pa", p.p_pa[i] as f64, "not finite".into()));
    }
    for a in 0..D {
        let v = p.vel_m_s[a][i];
        if !v.is_finite() {
            return Some((i, "vel_m_s", v, "not finite".into()));
        }
        let x = p.pos_m[a][i];
        if !x.is_finite() {
            return Some((i, "pos_m", x, "not finite".into()));
        }
        if x < limits.lower_m[a] || x > limits.upper_m[a] {
            return Some((i, "pos_m", x, "left the domain".into()));
        }
    }
    let x: [f64; D] = std::array::from_fn(|a| p.pos_m[a][i]);
    for wall in &limits.walls {
        if wall.distance_m(&x) < -wall.surface.crossing_slack_m(model.dx_m) {
            let (value, reason) = match wall.surface {
                Surface::Plane { axis, .. } => {
                    (x[axis], format!("inside the wall on face {}", wall.name))
                }
                Surface::Pipe { centre_m, radius_m } => (
                    (x[1] - centre_m[0]).hypot(x[D - 1] - centre_m[1]),
                    format!(
                        "inside the pipe wall: its distance from the axis exceeds R = {radius_m} m by more than {} spacings",
                        crate::geometry::CURVED_SURFACE_SLACK_SPACINGS
                    ),
                ),
            };
            return Some((i, "pos_m", value, reason));
        }
    }
    let eos = model.eos(p.phase[i]);
    let speed = (0..D)
        .map(|a| p.vel_m_s[a][i] * p.vel_m_s[a][i])
        .sum::<f64>()
        .sqrt();
    let mach = speed / eos.sound_speed_m_s as f64;
    if mach > limits.max_mach_number {
        return Some((
            i,
            "vel_m_s",
            speed,
            format!(
                "Mach number {mach:.3} (|u| over the phase's sound speed {} m/s) exceeds health.max_mach_number = {}",
                eos.sound_speed_m_s, limits.max_mach_number
            ),
        ));
    }
    let rho0 = eos.rest_density_kg_m3;
    if (rho / rho0 as f64 - 1.0).abs() > limits.max_density_deviation {
        return Some((
            i,
            "rho_kg_m3",
            rho,
            "density outside the allowed band".into(),
        ));
    }
    None
}

/// Total mass of fluid-like particles [kg], summed in a fixed order.
pub fn fluid_mass<const D: usize>(particles: &Particles<D>) -> f64 {
    let mut total = 0.0;
    for i in 0..particles.len() {
        if particles.kind[i] != Kind::Wall as u8 {
            total += particles.mass_kg[i] as f64;
        }
    }
    total
}

/// Total momentum of fluid-like particles [kg m/s], summed in a fixed order.
pub fn fluid_momentum<const D: usize>(particles: &Particles<D>) -> [f64; D] {
    let mut m = [0.0; D];
    for i in 0..particles.len() {
        if particles.kind[i] != Kind::Wall as u8 {
            for a in 0..D {
                m[a] += particles.mass_kg[i] as f64 * particles.vel_m_s[a][i];
            }
        }
    }
    m
}
