//! The state a cross-phase fluid pair shares (`physics.interface_state`, method.md C.6).
//!
//! `plain` (the default): the pair enters the continuity with u_i − u_j and the pressure
//! gradient with p_i + p_j, as a same-phase pair does.
//!
//! `riemann`: the pair shares the star state of the linearised acoustic Riemann problem
//! between i (left) and j (right) along e_ij = (r_j − r_i)/|r_ij|, with the phases' rest
//! impedances Z_k = ρ0_k c_k (Rezavand, Zhang & Hu 2020, after Zhang, Hu & Adams 2017):
//!
//! ```text
//! U* = (Z_i U_i + Z_j U_j + p_i − p_j)/(Z_i + Z_j),                   U = u·e_ij
//! p* = (Z_j p_i + Z_i p_j)/(Z_i + Z_j) + Z_i Z_j/(Z_i + Z_j) min(3 ΔU/c̄, 1) ΔU,
//!      ΔU = max(U_i − U_j, 0),  c̄ = (c_i + c_j)/2
//! dρ_i/dt ∋ 2 ρ_i (u_i − U* e_ij)·∇_i W_ij V_j       ρ_i a_i ∋ −2 p* ∇_i W_ij V_j
//! ```
//!
//! Why: a light particle beside water (Z_i ≪ Z_j) then sees the water as a wall moving at
//! the water's velocity with the light particle's own pressure, p* ≈ p_i, U* ≈ U_j, and no
//! longer takes the water's pressure noise into its density: that noise over c_light² is what
//! drives a light phase at a low sound speed out of its density band (docs/performance.md,
//! "The time step at high density ratio"). The water sees the light phase as a free surface
//! under the light phase's pressure, p* ≈ p_j, U* ≈ U_i. p* is symmetric in i and j, so the
//! pair force stays antisymmetric (momentum is conserved). The dissipation is the limited
//! (low-dissipation) form of Zhang, Hu & Adams: zero for separating pairs, and of order
//! 3 Z ΔU²/c̄ at low Mach number. For equal impedances the velocity weight is 1 and the
//! pressure weights are 1, but the pressure-difference and dissipation terms remain: so only
//! cross-phase fluid pairs take this path; same-phase and wall pairs keep the plain form.
//!
//! As the rate loop uses them, with u_dot_r = (u_i − u_j)·r_ij = −|r| (U_i − U_j):
//!
//! ```text
//! (u_i − u_j)·r_ij  →  a u_dot_r + b |r| (p_i − p_j)        a = 2Z_j/(Z_i+Z_j), b = 2/(Z_i+Z_j)
//! p_i + p_j         →  c p_i + d p_j + e min(k ΔU, 1) ΔU     c = 2Z_j/(Z_i+Z_j), d = 2Z_i/(Z_i+Z_j),
//!                                                             e = 2Z_iZ_j/(Z_i+Z_j), k = 3/c̄
//! ```
//!
//! In the continuity, p_i − p_j is the pair's difference less its hydrostatic part (as in the
//! density diffusion), so that a layered fluid at rest keeps its density.

#[cfg(doc)]
use super::Model;
use super::{Phase, MAX_PHASES};
use crate::simd::{lane, Lane, Real, LANES};

/// The factors of one pair as the rate loop applies them (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairFactors<T> {
    /// a: the weight of the relative velocity in the continuity.
    pub velocity: T,
    /// b [m² s/kg]: the weight of the pressure difference in the continuity.
    pub pressure_difference: T,
    /// c: the weight of the owner's pressure in the pressure gradient.
    pub own_pressure: T,
    /// d: the weight of the neighbour's pressure in the pressure gradient.
    pub neighbour_pressure: T,
    /// e [kg/(m² s)]: the dissipation's impedance 2 Z_i Z_j/(Z_i + Z_j).
    pub dissipation: T,
    /// k = 3/c̄ [s/m]: the dissipation's limiter slope.
    pub limiter: T,
}

impl<T: Real> PairFactors<T> {
    /// The plain pair: u_i − u_j and p_i + p_j.
    pub fn plain() -> Self {
        Self {
            velocity: T::splat(1.0),
            pressure_difference: T::splat(0.0),
            own_pressure: T::splat(1.0),
            neighbour_pressure: T::splat(1.0),
            dissipation: T::splat(0.0),
            limiter: T::splat(0.0),
        }
    }

    /// `same` where `same_side` is 1 and `cross` where it is 0, lane by lane (exact: each
    /// lane is 1·x + 0·y).
    pub fn select(same_side: T, same: &PairFactors<f32>, cross: &PairFactors<f32>) -> Self {
        let other = T::splat(1.0) - same_side;
        let pick = |a: f32, b: f32| same_side * T::splat(a) + other * T::splat(b);
        Self {
            velocity: pick(same.velocity, cross.velocity),
            pressure_difference: pick(same.pressure_difference, cross.pressure_difference),
            own_pressure: pick(same.own_pressure, cross.own_pressure),
            neighbour_pressure: pick(same.neighbour_pressure, cross.neighbour_pressure),
            dissipation: pick(same.dissipation, cross.dissipation),
            limiter: pick(same.limiter, cross.limiter),
        }
    }
}

impl PairFactors<f32> {
    /// The factors of an owner of impedance `z_i` with a neighbour of `z_j` [kg/(m² s)], the
    /// pair's mean sound speed `c_mean` [m/s].
    pub fn between(z_i: f64, z_j: f64, c_mean: f64) -> Self {
        let sum = z_i + z_j;
        Self {
            velocity: (2.0 * z_j / sum) as f32,
            pressure_difference: (2.0 / sum) as f32,
            own_pressure: (2.0 * z_j / sum) as f32,
            neighbour_pressure: (2.0 * z_i / sum) as f32,
            dissipation: (2.0 * z_i * z_j / sum) as f32,
            limiter: (LIMITER_SLOPE / c_mean) as f32,
        }
    }
}

impl PairFactors<Lane> {
    /// Lane by lane from scalar factors (`f(lane)`).
    pub fn from_lanes(f: impl Fn(usize) -> PairFactors<f32>) -> Self {
        let all: [PairFactors<f32>; LANES] = std::array::from_fn(f);
        Self {
            velocity: lane(all.map(|x| x.velocity)),
            pressure_difference: lane(all.map(|x| x.pressure_difference)),
            own_pressure: lane(all.map(|x| x.own_pressure)),
            neighbour_pressure: lane(all.map(|x| x.neighbour_pressure)),
            dissipation: lane(all.map(|x| x.dissipation)),
            limiter: lane(all.map(|x| x.limiter)),
        }
    }
}

/// The factors of every (owner phase, neighbour phase) pair; the diagonal is plain.
#[derive(Clone, Debug, PartialEq)]
pub struct InterfaceRiemann {
    factors: [[PairFactors<f32>; MAX_PHASES]; MAX_PHASES],
    phase_count: usize,
}

impl InterfaceRiemann {
    /// The table of `phases` (a phase past the last reads the last, as [`Model::eos`]).
    pub fn new(phases: &[Phase]) -> Self {
        let last = phases.len() - 1;
        let eos = |k: usize| &phases[k.min(last)].eos;
        let factors = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let (ei, ej) = (eos(i), eos(j));
                if i.min(last) == j.min(last) {
                    return PairFactors::plain();
                }
                let z_i = (ei.rest_density_kg_m3 * ei.sound_speed_m_s) as f64;
                let z_j = (ej.rest_density_kg_m3 * ej.sound_speed_m_s) as f64;
                let c_mean = 0.5 * (ei.sound_speed_m_s + ej.sound_speed_m_s) as f64;
                PairFactors::between(z_i, z_j, c_mean)
            })
        });
        Self {
            factors,
            phase_count: phases.len(),
        }
    }

    /// With exactly two phases, the factors of an owner of `phase_i` with any neighbour of
    /// the other phase (the rate loop then selects per lane between these and plain).
    #[inline(always)]
    pub fn two_phase_factors(&self, phase_i: u8) -> Option<PairFactors<f32>> {
        (self.phase_count == 2).then(|| self.factors(phase_i, 1 - phase_i.min(1)))
    }

    /// The factors of an owner of `phase_i` with a fluid neighbour of `phase_j`.
    #[inline(always)]
    pub fn factors(&self, phase_i: u8, phase_j: u8) -> PairFactors<f32> {
        let slot = |k: u8| (k as usize).min(MAX_PHASES - 1);
        self.factors[slot(phase_i)][slot(phase_j)]
    }
}

/// The limiter's slope in units of 1/c̄: the dissipation grows as 3ΔU/c̄ up to the full
/// acoustic value (Zhang, Hu & Adams 2017).
const LIMITER_SLOPE: f64 = 3.0;

/// The pair's continuity term, (u_i − u_j)·r_ij replaced by a u_dot_r + b |r| (p_i − p_j).
#[inline(always)]
pub fn continuity_velocity<T: Real>(f: &PairFactors<T>, u_dot_r: T, r: T, dp: T) -> T {
    f.velocity * u_dot_r + f.pressure_difference * r * dp
}

/// The pair's pressure, p_i + p_j replaced by c p_i + d p_j + e min(kΔU, 1) ΔU, with
/// ΔU = max(−u_dot_r/|r|, 0) (zero for a padding lane, r = 0).
#[inline(always)]
pub fn pair_pressure<T: Real>(f: &PairFactors<T>, p_i: T, p_j: T, u_dot_r: T, r: T) -> T {
    let approach =
        (T::splat(0.0) - u_dot_r / r.maximum(T::splat(f32::MIN_POSITIVE))).maximum(T::splat(0.0));
    let limited = (f.limiter * approach).minimum(T::splat(1.0));
    f.own_pressure * p_i + f.neighbour_pressure * p_j + f.dissipation * limited * approach
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factors(z_i: f64, z_j: f64) -> PairFactors<f32> {
        PairFactors::between(z_i, z_j, 25.0)
    }

    #[test]
    fn plain_factors_reproduce_the_plain_pair() {
        let f = PairFactors::<f32>::plain();
        assert_eq!(continuity_velocity(&f, 0.3, 0.002, 50.0), 0.3);
        assert_eq!(pair_pressure(&f, 100.0, 200.0, -0.4, 0.002), 300.0);
    }

    #[test]
    fn each_phase_sees_the_other_in_its_impedance_limit() {
        // (Z_i, Z_j, p_i, p_j, 2p* expected, continuity velocity expected for u_dot_r = 1e-3)
        let cases = [
            // A light owner (Z = 25) beside water (Z = 25,000) sees a moving wall under its
            // own pressure: 2p* → 2p_i, and twice the relative velocity, as against a wall.
            (25.0, 25_000.0, 1000.0f32, 1400.0f32, 2000.0f32, 2e-3f32),
            // The water sees a free surface under the light pressure: 2p* → 2p_j, and an
            // approaching light particle hardly changes its density.
            (25_000.0, 25.0, 1400.0, 1000.0, 2000.0, 0.0),
        ];
        for (z_i, z_j, p_i, p_j, two_p_star, cont) in cases {
            let f = factors(z_i, z_j);
            let got = pair_pressure(&f, p_i, p_j, 0.0, 0.002);
            assert!(
                (got - two_p_star).abs() < 2.0 * 0.001 * p_i.max(p_j),
                "{got}"
            );
            let got = continuity_velocity(&f, 1e-3, 0.002, 0.0);
            assert!((got - cont).abs() < 3e-6, "{got}");
        }
    }

    #[test]
    fn the_pair_pressure_is_symmetric_and_dissipates_only_on_approach() {
        let (a, b) = (factors(25.0, 25_000.0), factors(25_000.0, 25.0));
        // u_dot_r = (u_i − u_j)·r_ij is the same seen from either side.
        for u_dot_r in [-1e-3f32, 0.0, 1e-3] {
            let ij = pair_pressure(&a, 1000.0, 1400.0, u_dot_r, 0.002);
            let ji = pair_pressure(&b, 1400.0, 1000.0, u_dot_r, 0.002);
            assert!((ij - ji).abs() <= 1e-3 * ij.abs(), "{ij} vs {ji}");
        }
        let rest = pair_pressure(&a, 1000.0, 1400.0, 0.0, 0.002);
        // Approach: u_dot_r < 0.
        assert!(pair_pressure(&a, 1000.0, 1400.0, -1e-3, 0.002) > rest);
        assert_eq!(pair_pressure(&a, 1000.0, 1400.0, 1e-3, 0.002), rest);
        // A padding lane (r = 0, u_dot_r = 0) adds nothing.
        assert_eq!(pair_pressure(&a, 1000.0, 1400.0, 0.0, 0.0), rest);
    }

    #[test]
    fn a_higher_pressure_moves_the_interface_away_from_the_owner() {
        // p_i > p_j at rest: U* points from i to j, so the owner expands: the continuity's
        // (u_i − u*)·r_ij term is positive (r_ij points from j to i), and dρ_i/dt ∝ F·that
        // with F < 0 falls.
        let f = factors(25.0, 25_000.0);
        assert!(continuity_velocity(&f, 0.0, 0.002, 10.0) > 0.0);
    }

    #[test]
    fn the_table_is_plain_on_the_diagonal_and_past_the_last_phase() {
        use crate::physics::eos::{Eos, EosKind};
        let phase = |rho: f32, c: f32| crate::physics::Phase {
            name: String::new(),
            eos: Eos {
                kind: EosKind::Linear,
                rest_density_kg_m3: rho,
                sound_speed_m_s: c,
                background_pressure_pa: 0.0,
            },
            dynamic_viscosity_pa_s: 1e-3,
        };
        let table = InterfaceRiemann::new(&[phase(1000.0, 25.0), phase(1.0, 25.0)]);
        assert_eq!(table.factors(0, 0), PairFactors::plain());
        assert_eq!(table.factors(1, 3), PairFactors::plain());
        let f = table.factors(1, 0);
        assert!((f.own_pressure - 2.0 * 25_000.0 / 25_025.0).abs() < 1e-6);
        assert!((f.limiter - 3.0 / 25.0).abs() < 1e-7);
    }
}
