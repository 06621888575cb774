//! Reference solutions and the metrics that compare a run against them.

pub mod co_current;
pub mod developing_pipe;
pub mod hydrostatic;
pub mod open_channel;
pub mod pipe_stokes;
pub mod poiseuille;
pub mod steady;
pub mod stratified_pipe;
pub mod turbulent_channel;
pub mod turbulent_pipe;

use crate::particles::{Kind, Particles};

/// One entry of `summary.json`'s `validation` list.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ValidationEntry {
    /// What is compared (e.g. `poiseuille_steady`).
    pub name: String,
    /// The metric (e.g. `relative_l2_velocity`).
    pub metric: String,
    /// Measured value.
    pub value: f64,
    /// Largest acceptable value.
    pub tolerance: f64,
    /// `value <= tolerance`.
    pub passed: bool,
}

impl ValidationEntry {
    /// An entry that passes when `value <= tolerance` (NaN fails).
    pub fn within(name: impl Into<String>, metric: &str, value: f64, tolerance: f64) -> Self {
        Self {
            name: name.into(),
            metric: metric.into(),
            value,
            tolerance,
            passed: value <= tolerance,
        }
    }
}

/// x-averaged profile of u_x − `frame_m_s` (the velocity relative to walls moving at
/// `frame_m_s` along x) over the fluid particles that `select` accepts (by phase), in bins of
/// height `dx_m` between `y0_m` and `y0_m + gap_m`: (mean height, mean relative u_x) per
/// non-empty bin.
pub fn binned_profile<const D: usize>(
    particles: &Particles<D>,
    y0_m: f64,
    gap_m: f64,
    dx_m: f64,
    frame_m_s: f64,
    select: impl Fn(u8) -> bool,
) -> Vec<(f64, f64)> {
    binned_profile_by(
        particles,
        |i| particles.pos_m[1][i],
        (y0_m, gap_m, dx_m),
        frame_m_s,
        select,
    )
}

/// [`binned_profile`] over any coordinate of particle i (height, distance from a pipe's
/// axis, ...): bins of width `dx_m` from `start_m` over `width_m`, `(start_m, width_m, dx_m)`.
pub fn binned_profile_by<const D: usize>(
    particles: &Particles<D>,
    coordinate: impl Fn(usize) -> f64,
    (start_m, width_m, dx_m): (f64, f64, f64),
    frame_m_s: f64,
    select: impl Fn(u8) -> bool,
) -> Vec<(f64, f64)> {
    let bins = (width_m / dx_m).round().max(1.0) as usize;
    let mut acc = vec![(0.0f64, 0.0f64, 0usize); bins];
    for i in 0..particles.len() {
        if particles.kind[i] != Kind::Fluid as u8 || !select(particles.phase[i]) {
            continue;
        }
        let y = coordinate(i);
        let b = ((y - start_m) / dx_m).floor();
        if b < 0.0 || b >= bins as f64 {
            continue;
        }
        let slot = &mut acc[b as usize];
        slot.0 += y;
        slot.1 += particles.vel_m_s[0][i] - frame_m_s;
        slot.2 += 1;
    }
    acc.iter()
        .filter(|s| s.2 > 0)
        .map(|s| (s.0 / s.2 as f64, s.1 / s.2 as f64))
        .collect()
}

/// Relative L2 error `sqrt(Σ (u − exact(y))² / Σ exact(y)²)` of a binned profile.
pub fn relative_l2(profile: &[(f64, f64)], exact: impl Fn(f64) -> f64) -> f64 {
    relative_l2_of(profile.iter().map(|&(y, u)| (u, exact(y))))
}

/// Relative L2 error `sqrt(Σ (u − e)² / Σ e²)` over (measured u, exact e) pairs (infinite
/// when every exact value is zero).
pub fn relative_l2_of(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (u, e) in pairs {
        num += (u - e).powi(2);
        den += e * e;
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::INFINITY
    }
}

/// Signed relative offset `Σ (u − exact(y)) / Σ exact(y)` of a binned profile.
pub fn mean_offset(profile: &[(f64, f64)], exact: impl Fn(f64) -> f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for &(y, u) in profile {
        let e = exact(y);
        num += u - e;
        den += e;
    }
    num / den
}

/// RMS `sqrt(Σ exact(y)² / n)` of the reference over a binned profile's heights (0 for none).
pub fn rms(profile: &[(f64, f64)], exact: impl Fn(f64) -> f64) -> f64 {
    if profile.is_empty() {
        return 0.0;
    }
    let sum: f64 = profile.iter().map(|&(y, _)| exact(y).powi(2)).sum();
    (sum / profile.len() as f64).sqrt()
}
