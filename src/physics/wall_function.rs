//! Optional log-law wall function (method.md J.4; not in the paper, off by default).
//!
//! At the turbulent pipe's resolution the first particle sits at y⁺ ≈ 75–150 (method.md J.1),
//! far outside the viscous sublayer, and no-slip walls then under-predict the wall shear. With
//! `physics.wall_function = { kind = "log_law" }` the viscous term of every wall pair is
//! replaced by the shear stress of the law of the wall. Spalding's composite law (Spalding
//! 1961; method.md J.3) holds from the sublayer to the log layer:
//!
//! ```text
//! y⁺ = u⁺ + e^{−κB} [e^{κu⁺} − 1 − κu⁺ − (κu⁺)²/2 − (κu⁺)³/6],   u⁺ = |u_t|/u_τ,  y⁺ = y u_τ/ν
//! ```
//!
//! It is solved for u_τ from the tangential velocity |u_t| relative to the wall at the
//! particle's wall distance y_p. Writing `Re_y = y_p |u_t|/ν` (known) and `y⁺ = Re_y/u⁺`,
//! the unknown is u⁺, the root of
//!
//! ```text
//! g(u⁺) = u⁺ y⁺(u⁺) = Re_y,
//! ```
//!
//! found by Newton's method ([`Spalding::u_plus_from_reynolds`]). g is increasing and convex
//! on u⁺ ≥ 0 (a power series with non-negative coefficients), so Newton started above the root
//! descends onto it monotonically and never overshoots. The start is the smaller of two upper
//! bounds, `√Re_y` (since g ≥ u⁺²) and the exponential-regime bound of [`EXPONENTIAL_REGIME_X`];
//! the iteration stops at a relative residual of [`NEWTON_TOLERANCE`] or after
//! [`MAX_NEWTON_ITERATIONS`] steps. Re_y = 0 (a particle at rest relative to the wall) gives
//! u⁺ = 0 without iterating, and the remainder `e^x − 1 − x − x²/2 − x³/6` is summed as a
//! series for small x, so tiny y⁺ suffers no cancellation and y⁺ = 10¹⁰ no overflow.
//!
//! The wall shear is `τ_w = ρ_i u_τ² = μ_i (y⁺/u⁺) |u_t|/y_p`: the laminar stress μ|u_t|/y_p of
//! a linear profile times the **wall viscosity ratio** y⁺/u⁺ ([`Spalding::wall_viscosity_ratio`]),
//! which tends to 1 in the viscous sublayer (u⁺ = y⁺) and grows like κy⁺/ln y⁺ in the log layer.
//! Written this way the force is linear in u_t near u_t = 0 and needs no direction of a zero
//! vector. For each walled face f within the kernel support of particle i:
//!
//! ```text
//! a_i += −2 (τ_w,f/ρ_i) (u_t,f/|u_t,f|) Σ_{w beyond f} V_w |∇_iW_iw · n_f|
//!      = −2 ν_i (y⁺/u⁺) (u_t,f/y_p) Σ_{w beyond f} V_w |∇_iW_iw · n_f|
//! ```
//!
//! **The factor 2** (method.md J.4 prints the sum without it): it is the symmetric divergence
//! form `(σ_i + σ_w)·∇W` with a uniform stress σ_i = σ_w = τ_w, and it is exactly what the
//! Morris term of [`super::viscosity`] gives for a linear profile u = γ y continued into the
//! wall (pair: `2 μ V_w F (u_i − u_w) = 2 μ γ V_w F (y_i − y_w) = 2 τ_w V_w ∂W/∂y`). It is also
//! what delivers the full τ_w per unit wall area: summed over the fluid, `Σ_i V_i Σ_w V_w
//! |∂W/∂n|` tends to `∫_0^∞ s |W₁'(s)| ds = ½` (W₁ the kernel integrated over the wall-parallel
//! directions), so without the 2 the wall would carry half its stress. The simpler form of J.4,
//! `−τ_w/(ρ_i Δx)` on the first layer only, has the same total. Measured on the lattice (h =
//! 1.5Δx, `tests/integration/wall_function.rs`): the fluid carries 0.997 of the wall stress, and the first
//! layer's acceleration is 0.84 τ_w/(ρ Δx).
//!
//! Geometry: y_p and n_f are analytic, the signed distance and outward normal of each wall
//! surface ([`crate::geometry`]: a domain face, half a spacing beyond the outermost fluid row,
//! or a pipe's r = R), n_f taken at the point of the surface nearest the particle. A wall
//! particle counts for wall f when it lies beyond f's surface, so a corner particle counts for
//! both of its faces (the sum is then the half-space integral of each face). u_t is the
//! velocity relative to the wall's prescribed one (a moving lid) less its normal part. y_p is
//! floored at [`MIN_WALL_DISTANCE_OVER_DX`] Δx.
//!
//! Choices:
//! * **What is replaced**: the whole viscous term of every fluid–wall pair (in
//!   [`super::rates`], a const generic: the off path's loop is the unchanged code); the
//!   continuity, density-diffusion and pressure terms of wall pairs, Adami's pressure boundary
//!   condition and the ghost velocity used by the closure and shifting are kept.
//! * **Turbulence closure, no double counting**: τ_w is the total (viscous + turbulent) wall
//!   stress, so the eddy viscosity takes no part in wall pairs (they carry no Morris term at
//!   all), and ν in Re_y and in the force is the laminar ν_i = μ_k(i)/ρ_i of the owner's phase,
//!   not the effective one. Fluid–fluid pairs near the wall keep their eddy viscosity: it
//!   carries the resolved stress between particle layers, not the wall's.
//! * **Cost**: one extra scalar pass ([`add_wall_shear`]) over the rows of the particles within
//!   one kernel support of a walled face, only when the wall function is on.
//! * **Time step**: the wall term acts like a viscosity ν y⁺/u⁺; the solver's viscous limit
//!   covers it through [`WallFunction::extra_viscosity_bound_m2_s`], y⁺/u⁺ at the largest
//!   possible Re_y (kernel support × the fastest speed relative to a wall).
//!
//! Constants: κ = 0.41, B = 5.2 by default (channel, classic values; method.md J.3 lists the
//! modern channel and pipe values). The accepted ranges are in [`VON_KARMAN_RANGE`] and
//! [`LOG_LAW_INTERCEPT_RANGE`].

use super::pairs::{Rate, RateInputs, PARTICLE_CHUNK, VOL};
use crate::geometry::Wall;
use crate::particles::Kind;
use rayon::prelude::*;

/// Default von Kármán constant κ (channel, classic value; method.md J.3).
pub const DEFAULT_VON_KARMAN_CONSTANT: f64 = 0.41;
/// Default log-law intercept B (channel, classic value; method.md J.3).
pub const DEFAULT_LOG_LAW_INTERCEPT: f64 = 5.2;
/// Accepted κ, exclusive: measured values lie in 0.37–0.43 (Lee & Moser 2015, McKeon 2004);
/// the range leaves room for studies without admitting a law with no log layer.
pub const VON_KARMAN_RANGE: (f64, f64) = (0.2, 0.6);
/// Accepted B, exclusive: measured values lie in 4–6.1 (smooth walls).
pub const LOG_LAW_INTERCEPT_RANGE: (f64, f64) = (0.0, 10.0);

/// Most Newton steps of the Spalding inversion (monotone descent from above; a start at the
/// exponential-regime bound converges in under ten).
pub const MAX_NEWTON_ITERATIONS: usize = 60;
/// Relative residual at which the Newton iteration stops.
pub const NEWTON_TOLERANCE: f64 = 1e-13;
/// x = κu⁺ from which `e^x − 1 − x − x²/2 − x³/6 ≥ e^x/2` (at x = 4: 30.93 ≥ 27.30, and the
/// gap widens beyond): above it, upper bounds of the root follow from the exponential alone.
pub const EXPONENTIAL_REGIME_X: f64 = 4.0;
/// Below this x the Taylor remainders are summed as a series (no cancellation).
const SERIES_LIMIT_X: f64 = 2.0;
/// Series terms: at x = 2 the first omitted term, 2^24/24!, is 3e-17 of e^x.
const SERIES_TERMS: usize = 20;
/// Floor of the wall distance y_p as a fraction of Δx: a particle pushed closer to the wall
/// than this is treated as at this distance (keeps the laminar limit μ|u_t|/y_p bounded).
pub const MIN_WALL_DISTANCE_OVER_DX: f64 = 0.25;

/// `e^x − Σ_{k<n} x^k/k!`, the Taylor remainder after n terms (x ≥ 0).
fn exp_remainder(x: f64, n: usize) -> f64 {
    if x < SERIES_LIMIT_X {
        // Σ_{k≥n} x^k/k!, first term x^n/n!.
        let mut term = (1..=n).fold(1.0, |t, k| t * x / k as f64);
        let mut sum = 0.0;
        for k in n + 1..n + SERIES_TERMS {
            sum += term;
            term *= x / k as f64;
        }
        sum
    } else {
        let mut partial = 0.0;
        let mut term = 1.0;
        for k in 0..n {
            partial += term;
            term *= x / (k + 1) as f64;
        }
        x.exp() - partial
    }
}

/// Newton's method from above on an increasing convex g with g(start) ≥ target ≥ 0:
/// `value_and_slope(u) = (g(u), g'(u))`.
fn newton_from_above(start: f64, target: f64, value_and_slope: impl Fn(f64) -> (f64, f64)) -> f64 {
    let mut u = start;
    for _ in 0..MAX_NEWTON_ITERATIONS {
        let (value, slope) = value_and_slope(u);
        let excess = value - target;
        if excess <= NEWTON_TOLERANCE * target || slope <= 0.0 {
            break;
        }
        let next = (u - excess / slope).max(0.0);
        // Round-off: a step that no longer descends ends the iteration.
        if next >= u {
            break;
        }
        u = next;
    }
    u
}

/// Spalding's law of the wall with von Kármán constant κ and intercept B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spalding {
    /// κ.
    pub von_karman_constant: f64,
    /// B.
    pub log_law_intercept: f64,
}

impl Default for Spalding {
    fn default() -> Self {
        Self {
            von_karman_constant: DEFAULT_VON_KARMAN_CONSTANT,
            log_law_intercept: DEFAULT_LOG_LAW_INTERCEPT,
        }
    }
}

impl Spalding {
    /// e^{−κB}.
    fn damping(&self) -> f64 {
        (-self.von_karman_constant * self.log_law_intercept).exp()
    }

    /// y⁺ of u⁺ ≥ 0 (the law as written).
    pub fn y_plus(&self, u_plus: f64) -> f64 {
        u_plus + self.damping() * exp_remainder(self.von_karman_constant * u_plus, 4)
    }

    /// dy⁺/du⁺.
    fn y_plus_slope(&self, u_plus: f64) -> f64 {
        let k = self.von_karman_constant;
        1.0 + k * self.damping() * exp_remainder(k * u_plus, 3)
    }

    /// u⁺ above which the exponential alone bounds: for κu⁺ ≥ [`EXPONENTIAL_REGIME_X`],
    /// `target ≤ prefactor e^{−κB} e^{κu⁺}/2` implies a value ≥ target.
    fn exponential_bound(&self, target_over_prefactor: f64) -> f64 {
        let k = self.von_karman_constant;
        let from_exponential =
            ((2.0 * target_over_prefactor).ln() + k * self.log_law_intercept) / k;
        from_exponential.max(EXPONENTIAL_REGIME_X / k)
    }

    /// u⁺ of y⁺ ≥ 0, the inverse of [`Self::y_plus`] (Newton from above; u⁺ ≤ y⁺ always).
    pub fn u_plus(&self, y_plus: f64) -> f64 {
        if y_plus.is_nan() || y_plus <= 0.0 {
            return 0.0;
        }
        let start = y_plus.min(self.exponential_bound(y_plus));
        newton_from_above(start, y_plus, |u| (self.y_plus(u), self.y_plus_slope(u)))
    }

    /// u⁺ from the local Reynolds number `Re_y = y |u_t|/ν`: the root of u⁺ y⁺(u⁺) = Re_y
    /// (0 for Re_y ≤ 0).
    pub fn u_plus_from_reynolds(&self, reynolds_y: f64) -> f64 {
        if reynolds_y.is_nan() || reynolds_y <= 0.0 {
            return 0.0;
        }
        // g(u) ≥ u² gives √Re; for κu ≥ X, g ≥ (X/κ) e^{−κB} e^{κu}/2.
        let prefactor = EXPONENTIAL_REGIME_X / self.von_karman_constant;
        let start = reynolds_y
            .sqrt()
            .min(self.exponential_bound(reynolds_y / prefactor));
        newton_from_above(start, reynolds_y, |u| {
            (
                u * self.y_plus(u),
                self.y_plus(u) + u * self.y_plus_slope(u),
            )
        })
    }

    /// The wall viscosity ratio y⁺/u⁺ = τ_w y/(μ |u_t|) at `Re_y` (1 in the sublayer and at
    /// Re_y = 0; ≥ 1 always).
    pub fn wall_viscosity_ratio(&self, reynolds_y: f64) -> f64 {
        let u = self.u_plus_from_reynolds(reynolds_y);
        if u > 0.0 {
            1.0 + self.damping() * exp_remainder(self.von_karman_constant * u, 4) / u
        } else {
            1.0
        }
    }

    /// Friction velocity u_τ [m/s] of a tangential speed `speed_m_s` at wall distance
    /// `distance_m` in a fluid of kinematic viscosity `nu_m2_s` (0 at rest).
    pub fn friction_velocity(&self, speed_m_s: f64, distance_m: f64, nu_m2_s: f64) -> f64 {
        let reynolds_y = distance_m * speed_m_s / nu_m2_s;
        // u_τ² = ν (y⁺/u⁺) |u_t|/y, finite at |u_t| = 0.
        (nu_m2_s * self.wall_viscosity_ratio(reynolds_y) * speed_m_s / distance_m).sqrt()
    }
}

/// The resolved wall function.
#[derive(Clone, Debug, PartialEq)]
pub struct WallFunction<const D: usize> {
    /// The law of the wall.
    pub law: Spalding,
    /// Floor of the wall distance, [`MIN_WALL_DISTANCE_OVER_DX`] Δx [m].
    pub min_wall_distance_m: f64,
}

impl<const D: usize> WallFunction<D> {
    /// The extra kinematic viscosity the wall term can act with beyond the laminar `nu_m2_s`,
    /// ν (y⁺/u⁺ − 1) at the largest Re_y (the kernel support `support_m` and the speed
    /// `max_speed_m_s` plus the fastest of `walls`) [m²/s]: the viscous time-step limit covers
    /// it.
    pub fn extra_viscosity_bound_m2_s(
        &self,
        walls: &[Wall<D>],
        nu_m2_s: f64,
        support_m: f64,
        max_speed_m_s: f64,
    ) -> f64 {
        if nu_m2_s.is_nan() || nu_m2_s <= 0.0 {
            return 0.0;
        }
        let wall_speed = walls
            .iter()
            .map(|f| f.velocity_m_s.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let reynolds_y = support_m * (max_speed_m_s + wall_speed) / nu_m2_s;
        nu_m2_s * (self.law.wall_viscosity_ratio(reynolds_y) - 1.0)
    }
}

/// Adds the wall shear of every integrated particle within one kernel support of a walled face
/// to its rate (the wall pairs' viscous term being left out of the rate loop; see the module
/// docs). Scalar loop over the unpadded rows; each particle writes only its own rate.
pub fn add_wall_shear<const D: usize>(
    inputs: &RateInputs<'_, D>,
    wall_function: &WallFunction<D>,
    out: &mut [Rate<D>],
) {
    let support = inputs.model.kernel.support_m();
    out.par_chunks_mut(PARTICLE_CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, rate) in chunk.iter_mut().enumerate() {
                let i = c * PARTICLE_CHUNK + k;
                if !Kind::from_code(inputs.particles.kind[i]).is_some_and(Kind::is_integrated) {
                    continue;
                }
                let x: [f64; D] = std::array::from_fn(|a| inputs.particles.pos_m[a][i]);
                for wall in &inputs.model.walls {
                    let y = wall.distance_m(&x);
                    if y < support {
                        let shear = wall_shear(inputs, wall_function, wall, i, &x, y);
                        for a in 0..D {
                            rate.acc[a] += shear[a] as f32;
                        }
                    }
                }
            }
        });
}

/// The wall-shear acceleration of particle i at `x_i` from `wall`, at signed wall distance
/// `y_m`.
fn wall_shear<const D: usize>(
    inputs: &RateInputs<'_, D>,
    wall_function: &WallFunction<D>,
    wall: &Wall<D>,
    i: usize,
    x_i: &[f64; D],
    y_m: f64,
) -> [f64; D] {
    let p = inputs.particles;
    let n = wall.outward_normal(x_i);
    // Σ_{w beyond the wall} V_w |∇_iW_iw · n|, with ∇_iW_iw = F(r) r_iw.
    let mut normal_gradient_sum = 0.0f64;
    for &j in inputs.neighbours.row(i) {
        let j = j as usize;
        let x_j: [f64; D] = std::array::from_fn(|a| p.pos_m[a][j]);
        if p.kind[j] != Kind::Wall as u8 || wall.distance_m(&x_j) >= 0.0 {
            continue;
        }
        let dx: [f64; D] = std::array::from_fn(|a| inputs.periodicity.delta(x_i[a], x_j[a], a));
        let r = dx.iter().map(|d| d * d).sum::<f64>().sqrt() as f32;
        let f = inputs.model.kernel.grad_factor(r) as f64;
        normal_gradient_sum += inputs.records[j].head[VOL] as f64 * (f * along(&dx, &n)).abs();
    }
    if normal_gradient_sum == 0.0 {
        return [0.0; D];
    }
    // The slip velocity less its normal part (for a face: the other axes' components, exactly).
    let slip: [f64; D] = std::array::from_fn(|a| p.vel_m_s[a][i] - wall.velocity_m_s[a]);
    let normal_slip = along(&slip, &n);
    let tangential: [f64; D] = std::array::from_fn(|a| slip[a] - normal_slip * n[a]);
    let speed = tangential.iter().map(|v| v * v).sum::<f64>().sqrt();
    let nu = inputs.model.viscosity(p.phase[i]) as f64 / p.rho_kg_m3[i];
    let y = y_m.max(wall_function.min_wall_distance_m);
    let ratio = wall_function.law.wall_viscosity_ratio(y * speed / nu);
    // −2 (τ_w/ρ_i) ê_t S = −2 ν (y⁺/u⁺) (u_t/y) S.
    let factor = -2.0 * nu * ratio * normal_gradient_sum / y;
    tangential.map(|v| factor * v)
}

/// `v · n`.
#[inline]
fn along<const D: usize>(v: &[f64; D], n: &[f64; D]) -> f64 {
    (0..D).map(|a| v[a] * n[a]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_and_direct_remainders_agree_at_the_switch() {
        for n in [3, 4] {
            let below = exp_remainder(SERIES_LIMIT_X * (1.0 - 1e-12), n);
            let above = exp_remainder(SERIES_LIMIT_X, n);
            assert!(
                (below / above - 1.0).abs() < 1e-10,
                "n = {n}: {below} {above}"
            );
        }
        // x⁴/24 leading term at small x.
        let x = 1e-3;
        assert!((exp_remainder(x, 4) / (x.powi(4) / 24.0) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn the_exponential_regime_bound_holds() {
        let x = EXPONENTIAL_REGIME_X;
        assert!(exp_remainder(x, 4) >= 0.5 * x.exp());
    }
}
