//! Particle shifting (the paper's eq. 2; method.md D), with the multiphase interface treatment
//! of D.4 and the Taylor correction of D.5.
//!
//! ```text
//! ∇C_i  = Σ_j [1 + R (W_ij / W(Δx))^n] ∇_i W_ij V_j           (all neighbours, walls included)
//! δr_i  = −ξ_i (h²/2) ∇C_i
//! ```
//!
//! The coefficient ξ_i by `physics.shifting.kind`:
//!
//! | kind         | ξ_i                                                     | source                |
//! |--------------|---------------------------------------------------------|-----------------------|
//! | `none`       | 0                                                       |                       |
//! | `lind`       | 1                                                       | Lind et al. 2012      |
//! | `delta_plus` | 8 U_max Δt / h (one value for all particles)            | Sun et al. 2017       |
//! | `adaptive`   | 2 A max(|u_i|, ε_u U_ref) Δt / h · f_i^m  (A = 2, ε_u = 0.1, m = 1) | method.md D.2, K.1 |
//!
//! `f_i = Σ_{j own phase or wall} V_j W_ij / Σ_j V_j W_ij` (self included) is the own-phase kernel
//! fraction: 1 in the bulk, about ½ at an interface, so interface particles shift less.
//!
//! Interface (D.4): with the colour gradient `∇c_i = −Σ_{j other phase} ∇_i W_ij V_j`, a particle
//! with `|∇c_i| > 0.1/h` is an interface particle and keeps only the tangential part,
//! `δr_i ← (I − n_i ⊗ n_i) δr_i`, `n_i = ∇c_i/|∇c_i|`: no migration across the interface.
//! Then `|δr_i| ≤ β Δx` (β = 0.1, DualSPHysics' cap).
//!
//! Taylor correction (D.5), with gradients over all neighbours (walls by their ghost velocity
//! and their pressure as the owner's phase sees it):
//!
//! ```text
//! u_i ← u_i + (∇u)_i δr_i,   p_i ← p_i + (∇p)_i · δr_i,   ρ_i = EoS_k(i)^{-1}(p_i)
//! (∇φ)_i = Σ_j (φ_j − φ_i) ⊗ ∇_i W_ij V_j
//! ```
//!
//! Pressure, not density, is corrected: it is continuous across the interface, ρ is not.
//!
//! Volume relaxation (D.7, `volume_relaxation_time_s`, off by default): on a fluid particle,
//! after the correction, `ρ_i ← ρ_i (C_i/C_0)^(Δt/τ)` with `C_i = Σ_j V_j W_ij` (self
//! included) and C_0 its lattice value, so the particles' volumes keep filling their space.
//! The sums run inside the rate pass of the step's first evaluation (no extra neighbour pass);
//! the shift is applied before the predictor, and only to fluid particles.

use super::Model;
use crate::neighbours::Periodicity;
use crate::particles::{Kind, Particles};
use crate::simd::Real;
use rayon::prelude::*;

/// Which shifting coefficient.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ShiftingKind {
    /// No shifting.
    None,
    /// ξ = 1 (Lind et al. 2012).
    Lind,
    /// ξ = 8 U_max Δt / h (Sun et al. 2017, δ⁺-SPH).
    DeltaPlus,
    /// ξ_i = 2 A max(|u_i|, ε_u U_ref) Δt / h · f_i^m (method.md D.2).
    #[default]
    Adaptive,
}

/// Resolved shifting constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shifting {
    /// Coefficient.
    pub kind: ShiftingKind,
    /// R in eq. (2).
    pub r: f32,
    /// n in eq. (2) (the paper prints 2, the literature uses 4).
    pub n: u32,
    /// 1/W(Δx) [m^D].
    pub inv_w_dx: f32,
    /// A of the adaptive coefficient.
    pub velocity_factor: f32,
    /// Speed floor ε_u U_ref of the adaptive coefficient [m/s].
    pub velocity_floor_m_s: f32,
    /// Exponent m of the own-phase fraction.
    pub interface_exponent: i32,
    /// Remove the interface-normal component (D.4).
    pub interface_treatment: bool,
    /// |∇c| above which a particle is at an interface [1/m] (0.1/h).
    pub interface_threshold_1_m: f32,
    /// Largest displacement per step β Δx [m].
    pub max_displacement_m: f32,
    /// Taylor-correct the velocity.
    pub correct_velocity: bool,
    /// Taylor-correct the pressure (and the density through the EoS).
    pub correct_pressure: bool,
    /// Steps from one shift to the next (1: every step).
    pub interval_steps: u64,
    /// 1/τ of the volume relaxation (D.7) [1/s]; 0: off.
    pub inv_volume_relaxation_time_1_s: f32,
    /// C_0 = Σ_j W_ij V_j of the undisturbed lattice, self included (D.7).
    pub lattice_sum: f32,
}

impl Shifting {
    /// Whether any shifting happens.
    pub fn is_on(&self) -> bool {
        self.kind != ShiftingKind::None
    }

    /// Whether step number `step` shifts (the first step does, then every
    /// `interval_steps`-th; a restart keeps the step count and so the rhythm).
    pub fn shifts_at(&self, step: u64) -> bool {
        self.is_on() && step.is_multiple_of(self.interval_steps)
    }

    /// The volume relaxation's density factor (C_i/C_0)^(Δt/τ) of a particle whose kernel sum
    /// is `kernel_sum` = Σ_j V_j W_ij (self included), over the shift's time `dt_s` (D.7);
    /// 1 when off.
    pub fn volume_factor(&self, kernel_sum: f32, dt_s: f32) -> f32 {
        if self.inv_volume_relaxation_time_1_s == 0.0 || kernel_sum <= 0.0 {
            return 1.0;
        }
        let rate = (dt_s * self.inv_volume_relaxation_time_1_s).min(1.0);
        (kernel_sum / self.lattice_sum).powf(rate)
    }
}

/// Row sums of one particle for its shift.
#[derive(Clone, Copy, Debug)]
pub struct ShiftSums<T, const D: usize> {
    /// ∇C_i [1/m].
    pub grad_c: [T; D],
    /// ∇c_i, the colour gradient [1/m].
    pub grad_colour: [T; D],
    /// Σ_{own phase or wall} V_j W_ij (without self).
    pub w_own: T,
    /// Σ_j V_j W_ij (without self).
    pub w_all: T,
    /// (∇u)_i: `grad_u[a][b]` = ∂u_a/∂x_b [1/s].
    pub grad_u: [[T; D]; D],
    /// (∇p)_i [Pa/m].
    pub grad_p: [T; D],
}

impl<T: Real, const D: usize> ShiftSums<T, D> {
    /// All zero.
    pub fn zero() -> Self {
        let z = T::splat(0.0);
        Self {
            grad_c: [z; D],
            grad_colour: [z; D],
            w_own: z,
            w_all: z,
            grad_u: [[z; D]; D],
            grad_p: [z; D],
        }
    }
}

impl<const D: usize> ShiftSums<crate::simd::Lane, D> {
    /// Adds the lanes.
    pub fn reduce(&self) -> ShiftSums<f32, D> {
        ShiftSums {
            grad_c: self.grad_c.map(|x| x.reduce_add()),
            grad_colour: self.grad_colour.map(|x| x.reduce_add()),
            w_own: self.w_own.reduce_add(),
            w_all: self.w_all.reduce_add(),
            grad_u: self.grad_u.map(|r| r.map(|x| x.reduce_add())),
            grad_p: self.grad_p.map(|x| x.reduce_add()),
        }
    }
}

/// What neighbour j brings to the shift of i.
pub struct ShiftPair<T, const D: usize> {
    /// W_ij (zero for a padding lane).
    pub w: T,
    /// ∇_i W_ij = F r_ij.
    pub grad_w: [T; D],
    /// V_j.
    pub vol: T,
    /// 1 for a neighbour of the owner's phase or a wall, 0 for another phase.
    pub own_side: T,
    /// u_j − u_i (walls: ghost velocity).
    pub du: [T; D],
    /// p_j − p_i.
    pub dp: T,
}

/// One pair's contribution to the shift sums. With `ONE_PHASE` every neighbour is on the
/// owner's side: `w_own` and `grad_colour` are left alone (the caller sets `w_own = w_all`;
/// the colour gradient of one phase is zero), which gives the same sums bit for bit.
#[inline(always)]
pub fn accumulate<T: Real, const D: usize, const ONE_PHASE: bool>(
    shifting: &Shifting,
    pair: &ShiftPair<T, D>,
    sums: &mut ShiftSums<T, D>,
) {
    let ratio = pair.w * T::splat(shifting.inv_w_dx);
    let mut ratio_n = ratio;
    for _ in 1..shifting.n {
        ratio_n = ratio_n * ratio;
    }
    let weight = (T::splat(1.0) + T::splat(shifting.r) * ratio_n) * pair.vol;
    let other = (T::splat(1.0) - pair.own_side) * pair.vol;
    let wv = pair.w * pair.vol;
    sums.w_all += wv;
    if !ONE_PHASE {
        sums.w_own += wv * pair.own_side;
    }
    for b in 0..D {
        let g = pair.grad_w[b];
        sums.grad_c[b] += weight * g;
        if !ONE_PHASE {
            sums.grad_colour[b] += -(other * g);
        }
        let gv = g * pair.vol;
        sums.grad_p[b] += pair.dp * gv;
        for a in 0..D {
            sums.grad_u[a][b] += pair.du[a] * gv;
        }
    }
}

/// The shift of one particle and its Taylor corrections.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shift<const D: usize> {
    /// δr_i [m].
    pub dr: [f32; D],
    /// Velocity correction (∇u)_i δr_i [m/s].
    pub du: [f32; D],
    /// Pressure correction (∇p)_i · δr_i [Pa].
    pub dp: f32,
    /// Factor on the density after the pressure correction (the volume relaxation, D.7).
    pub rho_factor: f32,
    /// Whether the particle was treated as an interface particle.
    pub interface: bool,
}

impl<const D: usize> Default for Shift<D> {
    fn default() -> Self {
        Self {
            dr: [0.0; D],
            du: [0.0; D],
            dp: 0.0,
            rho_factor: 1.0,
            interface: false,
        }
    }
}

/// State of the step the shift belongs to.
#[derive(Clone, Copy, Debug)]
pub struct StepState {
    /// Δt [s].
    pub dt_s: f32,
    /// Largest fluid speed [m/s].
    pub u_max_m_s: f32,
    /// Smoothing length h [m].
    pub h_m: f32,
}

/// δr_i and its corrections from the row sums; `speed` = |u_i|, `self_w` = V_i W(0).
pub fn shift<const D: usize>(
    shifting: &Shifting,
    sums: &ShiftSums<f32, D>,
    speed: f32,
    self_w: f32,
    step: &StepState,
) -> Shift<D> {
    let h = step.h_m;
    let xi = match shifting.kind {
        ShiftingKind::None => return Shift::default(),
        ShiftingKind::Lind => 1.0,
        ShiftingKind::DeltaPlus => 8.0 * step.u_max_m_s * step.dt_s / h,
        ShiftingKind::Adaptive => {
            let fraction = (sums.w_own + self_w) / (sums.w_all + self_w);
            2.0 * shifting.velocity_factor * speed.max(shifting.velocity_floor_m_s) * step.dt_s / h
                * fraction.powi(shifting.interface_exponent)
        }
    };
    let scale = -xi * 0.5 * h * h;
    let mut dr: [f32; D] = std::array::from_fn(|a| scale * sums.grad_c[a]);
    let colour = norm(&sums.grad_colour);
    let interface = shifting.interface_treatment && colour > shifting.interface_threshold_1_m;
    if interface {
        let n: [f32; D] = std::array::from_fn(|a| sums.grad_colour[a] / colour);
        let along: f32 = (0..D).map(|a| dr[a] * n[a]).sum();
        for a in 0..D {
            dr[a] -= along * n[a];
        }
    }
    let len = norm(&dr);
    if len > shifting.max_displacement_m {
        let f = shifting.max_displacement_m / len;
        dr = dr.map(|x| x * f);
    }
    let du = if shifting.correct_velocity {
        std::array::from_fn(|a| (0..D).map(|b| sums.grad_u[a][b] * dr[b]).sum())
    } else {
        [0.0; D]
    };
    let dp = if shifting.correct_pressure {
        (0..D).map(|b| sums.grad_p[b] * dr[b]).sum()
    } else {
        0.0
    };
    Shift {
        dr,
        du,
        dp,
        rho_factor: 1.0,
        interface,
    }
}

/// δr_i and the corrections of every shifted particle (fluid, buffer, outflow; others get
/// none) into `out`; `sums` come
/// from the step's first rate pass. Returns the largest |δr_i| [m].
pub fn compute<const D: usize>(
    particles: &Particles<D>,
    model: &Model<D>,
    sums: &[ShiftSums<f32, D>],
    step: &StepState,
    out: &mut Vec<Shift<D>>,
) -> f64 {
    let n = particles.len();
    out.clear();
    if !model.shifting.is_on() || sums.len() != n {
        out.resize(n, Shift::default());
        return 0.0;
    }
    let self_w = model.kernel.w(0.0f32);
    let p = particles;
    out.par_extend((0..n).into_par_iter().map(|i| {
        let kind = Kind::from_code(p.kind[i]);
        if !kind.is_some_and(Kind::is_shifted) {
            return Shift::default();
        }
        let speed = (0..D)
            .map(|a| p.vel_m_s[a][i] * p.vel_m_s[a][i])
            .sum::<f64>()
            .sqrt() as f32;
        let vol = p.mass_kg[i] / p.rho_kg_m3[i] as f32;
        let mut s = shift(&model.shifting, &sums[i], speed, self_w * vol, step);
        // Buffer and outflow densities belong to their zones' relaxation and outlet.
        if kind == Some(Kind::Fluid) {
            s.rho_factor = model
                .shifting
                .volume_factor(sums[i].w_all + self_w * vol, step.dt_s);
        }
        s
    }));
    out.par_iter()
        .map(|s| norm(&s.dr) as f64)
        .reduce(|| 0.0, f64::max)
}

/// Moves the particles by their shifts and applies the Taylor corrections: velocity; pressure,
/// then density through the phase's EoS.
pub fn apply<const D: usize>(
    particles: &mut Particles<D>,
    model: &Model<D>,
    periodicity: &Periodicity<D>,
    shifts: &[Shift<D>],
) {
    let Particles {
        pos_m,
        vel_m_s,
        rho_kg_m3,
        p_pa,
        phase,
        ..
    } = particles;
    rho_kg_m3
        .par_iter_mut()
        .zip(p_pa.par_iter_mut())
        .zip(shifts.par_iter())
        .enumerate()
        .for_each(|(i, ((rho, p), s))| {
            if s.dp != 0.0 || s.rho_factor != 1.0 {
                let eos = model.eos(phase[i]);
                if s.dp != 0.0 {
                    *rho = eos.density(eos.pressure(*rho) + s.dp as f64);
                }
                *rho *= f64::from(s.rho_factor);
                *p = eos.pressure(*rho) as f32;
            }
        });
    for a in 0..D {
        pos_m[a]
            .par_iter_mut()
            .zip(vel_m_s[a].par_iter_mut())
            .zip(shifts.par_iter())
            .for_each(|((x, v), s)| {
                *x = periodicity.wrap(*x + s.dr[a] as f64, a);
                *v += s.du[a] as f64;
            });
    }
}

fn norm<const D: usize>(v: &[f32; D]) -> f32 {
    v.iter().map(|x| x * x).sum::<f32>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(kind: ShiftingKind) -> Shifting {
        Shifting {
            kind,
            r: 0.2,
            n: 2,
            inv_w_dx: 1.0,
            velocity_factor: 2.0,
            velocity_floor_m_s: 0.01,
            interface_exponent: 1,
            interface_treatment: true,
            interface_threshold_1_m: 10.0,
            max_displacement_m: 1.0,
            correct_velocity: true,
            correct_pressure: true,
            interval_steps: 1,
            inv_volume_relaxation_time_1_s: 0.0,
            lattice_sum: 1.0,
        }
    }

    #[test]
    fn volume_factor_pulls_the_density_towards_the_kernel_sum() {
        let off = config(ShiftingKind::Adaptive);
        assert_eq!(off.volume_factor(0.9, 0.1), 1.0);
        let on = Shifting {
            inv_volume_relaxation_time_1_s: 1.0,
            lattice_sum: 1.01,
            ..off
        };
        // A particle whose neighbours fill 2 % less than the lattice: its density falls,
        // by (C/C_0)^(Δt/τ); at the lattice sum nothing changes; Δt ≥ τ is capped at the full
        // factor.
        let f = on.volume_factor(0.98 * 1.01, 0.1);
        assert!((f - 0.98f32.powf(0.1)).abs() < 1e-6, "{f}");
        assert_eq!(on.volume_factor(1.01, 0.1), 1.0);
        assert!((on.volume_factor(0.98 * 1.01, 5.0) - 0.98).abs() < 1e-6);
    }

    #[test]
    fn shifts_at_the_first_step_and_then_every_interval() {
        let every_third = Shifting {
            interval_steps: 3,
            ..config(ShiftingKind::Adaptive)
        };
        let shifting: Vec<u64> = (0..10).filter(|&s| every_third.shifts_at(s)).collect();
        assert_eq!(shifting, [0, 3, 6, 9]);
        assert!((0..10).all(|s| config(ShiftingKind::Adaptive).shifts_at(s)));
        assert!((0..10).all(|s| !config(ShiftingKind::None).shifts_at(s)));
    }

    const STEP: StepState = StepState {
        dt_s: 1e-3,
        u_max_m_s: 1.0,
        h_m: 0.01,
    };

    #[test]
    fn interface_particle_keeps_only_the_tangential_shift() {
        let mut sums = ShiftSums::<f32, 2>::zero();
        sums.grad_c = [3.0, 4.0];
        sums.grad_colour = [0.0, -50.0];
        sums.w_own = 1.0;
        sums.w_all = 2.0;
        let s = shift(&config(ShiftingKind::Lind), &sums, 0.0, 0.0, &STEP);
        assert!(s.interface);
        assert_eq!(s.dr[1], 0.0);
        assert!((s.dr[0] - (-0.5 * 0.01 * 0.01 * 3.0)).abs() < 1e-9);
        // Away from the interface the full shift applies.
        sums.grad_colour = [0.0, -5.0];
        let s = shift(&config(ShiftingKind::Lind), &sums, 0.0, 0.0, &STEP);
        assert!(!s.interface);
        assert!(s.dr[1] < 0.0);
    }

    #[test]
    fn adaptive_coefficient_follows_speed_and_own_phase_fraction() {
        let mut sums = ShiftSums::<f32, 2>::zero();
        sums.grad_c = [1.0, 0.0];
        sums.w_own = 1.0;
        sums.w_all = 1.0;
        let cfg = config(ShiftingKind::Adaptive);
        let fast = shift(&cfg, &sums, 0.5, 0.0, &STEP).dr[0];
        let slow = shift(&cfg, &sums, 0.25, 0.0, &STEP).dr[0];
        let still = shift(&cfg, &sums, 0.0, 0.0, &STEP).dr[0];
        assert!((fast / slow - 2.0).abs() < 1e-5);
        assert!(
            (still / fast - 0.02).abs() < 1e-5,
            "floor 0.01 m/s of 0.5 m/s"
        );
        sums.w_all = 2.0;
        let half = shift(&cfg, &sums, 0.5, 0.0, &STEP).dr[0];
        assert!((half / fast - 0.5).abs() < 1e-5);
    }

    #[test]
    fn cap_and_taylor_correction() {
        let mut sums = ShiftSums::<f32, 2>::zero();
        sums.grad_c = [-1.0e6, 0.0];
        sums.grad_u = [[0.0, 0.0], [2.0, 0.0]];
        sums.grad_p = [100.0, 0.0];
        let mut cfg = config(ShiftingKind::Lind);
        cfg.max_displacement_m = 1e-4;
        let s = shift(&cfg, &sums, 0.0, 0.0, &STEP);
        assert!((s.dr[0] - 1e-4).abs() < 1e-10);
        assert!((s.du[1] - 2e-4).abs() < 1e-9);
        assert!((s.dp - 1e-2).abs() < 1e-7);
        assert_eq!(
            shift(&config(ShiftingKind::None), &sums, 0.0, 0.0, &STEP),
            Shift::default()
        );
    }
}
