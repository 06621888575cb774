//! Transient Poiseuille flow from rest between plates (Morris, Fox & Zhu 1997) and in a round
//! pipe (Hagen–Poiseuille; method.md I.2).
//!
//! Plates at y = 0 and y = L, body force F along x, fluid at rest at t = 0:
//!
//! ```text
//! u(y, t) = F y (L − y) / (2ν) − Σ_{n≥0} 4 F L² / (ν π³ (2n+1)³) sin(π y (2n+1)/L) exp(−(2n+1)² π² ν t / L²)
//! ```
//!
//! A pipe of radius R along x, ρ = r/R, λ_n the zeros of J0 (Batchelor 1967, §4.3; the
//! starting flow as a Fourier–Bessel series of the parabola, 1 − ρ² = Σ 8 J0(λ_n ρ)/(λ_n³ J1(λ_n))):
//!
//! ```text
//! u(r, t) = F R²/(4ν) [ 1 − ρ² − Σ_{n≥1} 8 J0(λ_n ρ) / (λ_n³ J1(λ_n)) exp(−λ_n² ν t / R²) ]
//! ```
//!
//! The SPH profile is the average of u_x over fluid particles in bins one spacing wide, by
//! height between plates and by distance from the axis in a pipe; the metric is the relative L2
//! error over the bins, `sqrt(Σ_b (ū_b − u(ȳ_b, t))² / Σ_b u(ȳ_b, t)²)`, evaluated at the mean
//! coordinate ȳ_b of each bin.

use crate::particles::Particles;

/// Steady-state tolerance on the relative L2 error at 40 particles across the gap (issue #2)
/// and at 20 across the pipe (issue 31).
pub const STEADY_TOLERANCE: f64 = 0.01;
/// Transient tolerance on the relative L2 error (issues #2 and 31).
pub const TRANSIENT_TOLERANCE: f64 = 0.03;
/// Series terms: the n-th plate term decays like (2n+1)^-3 and exp(−(2n+1)²…); 200 terms are
/// far below f32 resolution even at t = 0. The pipe's terms decay like λ_n^-3/2.
const SERIES_TERMS: usize = 200;

/// Where the flow runs.
#[derive(Clone, Debug, PartialEq)]
pub enum Section {
    /// Between plates normal to y.
    Plates {
        /// Gap between the walls [m].
        gap_m: f64,
        /// Height of the lower wall surface [m].
        y0_m: f64,
    },
    /// In a round pipe along x.
    Pipe {
        /// Radius of the wall surface [m].
        radius_m: f64,
        /// The axis' (y, z) [m].
        centre_m: [f64; 2],
        /// λ_n, the first `SERIES_TERMS` zeros of J0, with 8/(λ_n³ J1(λ_n)).
        modes: Vec<(f64, f64)>,
    },
}

impl Section {
    /// A pipe, with its series' modes.
    pub fn pipe(radius_m: f64, centre_m: [f64; 2]) -> Self {
        let modes = (1..=SERIES_TERMS)
            .map(|n| {
                let lambda = bessel_j0_zero(n);
                (lambda, 8.0 / (lambda.powi(3) * bessel_j(1, lambda)))
            })
            .collect();
        Section::Pipe {
            radius_m,
            centre_m,
            modes,
        }
    }

    /// The width of the profile's coordinate range: L between plates, R in a pipe [m].
    pub fn width_m(&self) -> f64 {
        match self {
            Section::Plates { gap_m, .. } => *gap_m,
            Section::Pipe { radius_m, .. } => *radius_m,
        }
    }

    /// The start of the profile's coordinate range: y0 between plates, the axis (0) in a pipe.
    pub fn start_m(&self) -> f64 {
        match self {
            Section::Plates { y0_m, .. } => *y0_m,
            Section::Pipe { .. } => 0.0,
        }
    }

    /// The profile coordinate's name in charts.
    pub fn coordinate_label(&self) -> &'static str {
        match self {
            Section::Plates { .. } => "y / L",
            Section::Pipe { .. } => "r / R",
        }
    }
}

/// Parameters of the analytic solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Poiseuille {
    /// Body acceleration along x [m/s²].
    pub force_m_s2: f64,
    /// Kinematic viscosity [m²/s].
    pub nu_m2_s: f64,
    /// Plates or pipe.
    pub section: Section,
    /// Velocity of the walls along x [m/s]: the frame the solution is written in.
    pub frame_velocity_m_s: f64,
}

impl Poiseuille {
    /// The reference's name in `summary.json` (`poiseuille`, `hagen_poiseuille`).
    pub fn name(&self) -> &'static str {
        match self.section {
            Section::Plates { .. } => "poiseuille",
            Section::Pipe { .. } => "hagen_poiseuille",
        }
    }

    /// u_x at the profile coordinate `y_m` (height between plates, distance from the axis in a
    /// pipe) and time `t_s` [m/s].
    pub fn velocity(&self, y_m: f64, t_s: f64) -> f64 {
        let (f, nu) = (self.force_m_s2, self.nu_m2_s);
        match &self.section {
            Section::Plates { gap_m, y0_m } => {
                let l = *gap_m;
                let y = y_m - y0_m;
                let mut u = f * y * (l - y) / (2.0 * nu);
                let pi = std::f64::consts::PI;
                for n in 0..SERIES_TERMS {
                    let k = (2 * n + 1) as f64;
                    let decay = (-k * k * pi * pi * nu * t_s / (l * l)).exp();
                    if decay < 1e-300 {
                        break;
                    }
                    u -= 4.0 * f * l * l / (nu * pi.powi(3) * k.powi(3))
                        * (pi * y * k / l).sin()
                        * decay;
                }
                u
            }
            Section::Pipe {
                radius_m, modes, ..
            } => {
                let r = *radius_m;
                let rho = y_m / r;
                let mut shape = 1.0 - rho * rho;
                for &(lambda, coefficient) in modes {
                    let decay = (-lambda * lambda * nu * t_s / (r * r)).exp();
                    if decay < 1e-300 {
                        break;
                    }
                    shape -= coefficient * bessel_j(0, lambda * rho) * decay;
                }
                f * r * r / (4.0 * nu) * shape
            }
        }
    }

    /// Largest steady velocity, F L²/(8ν) between plates and F R²/(4ν) in a pipe [m/s].
    pub fn max_velocity(&self) -> f64 {
        let w = self.section.width_m();
        let divisor = match self.section {
            Section::Plates { .. } => 8.0,
            Section::Pipe { .. } => 4.0,
        };
        self.force_m_s2 * w * w / (divisor * self.nu_m2_s)
    }

    /// SPH profile: (mean coordinate, mean u_x) per non-empty bin one spacing `dx_m` wide.
    pub fn profile<const D: usize>(&self, particles: &Particles<D>, dx_m: f64) -> Vec<(f64, f64)> {
        match &self.section {
            Section::Plates { gap_m, y0_m } => super::binned_profile(
                particles,
                *y0_m,
                *gap_m,
                dx_m,
                self.frame_velocity_m_s,
                |_| true,
            ),
            Section::Pipe {
                radius_m, centre_m, ..
            } => super::binned_profile_by(
                particles,
                |i| {
                    (particles.pos_m[1][i] - centre_m[0])
                        .hypot(particles.pos_m[D - 1][i] - centre_m[1])
                },
                (0.0, *radius_m, dx_m),
                self.frame_velocity_m_s,
                |_| true,
            ),
        }
    }

    /// Relaxation time of the slowest mode, L²/(π² ν) between plates, R²/(λ_1² ν) in a pipe
    /// [s].
    pub fn relaxation_time_s(&self) -> f64 {
        let w = self.section.width_m();
        let eigenvalue = match &self.section {
            Section::Plates { .. } => std::f64::consts::PI,
            Section::Pipe { modes, .. } => modes[0].0,
        };
        w * w / (eigenvalue * eigenvalue * self.nu_m2_s)
    }

    /// RMS of the steady profile over a binned profile's coordinates [m/s].
    pub fn velocity_scale(&self, profile: &[(f64, f64)]) -> f64 {
        super::rms(profile, |y| self.velocity(y, f64::INFINITY))
    }

    /// Relative L2 error of a binned profile against u(y, t).
    pub fn relative_l2(&self, profile: &[(f64, f64)], t_s: f64) -> f64 {
        super::relative_l2(profile, |y| self.velocity(y, t_s))
    }
}

/// Bessel function of the first kind J_n(x), from Bessel's integral
/// `J_n(x) = (1/π) ∫_0^π cos(nτ − x sin τ) dτ` by the trapezoidal rule, which converges
/// geometrically for this periodic integrand once the points outnumber |x| (Trefethen &
/// Weideman 2014, SIAM Review 56, §3): 32 + 2|x| points give double precision.
pub fn bessel_j(n: u32, x: f64) -> f64 {
    let points = 32 + 2 * x.abs().ceil() as usize;
    let step = std::f64::consts::PI / points as f64;
    let integrand = |tau: f64| (n as f64 * tau - x * tau.sin()).cos();
    let ends = 0.5 * (integrand(0.0) + integrand(std::f64::consts::PI));
    let inner: f64 = (1..points).map(|k| integrand(k as f64 * step)).sum();
    (ends + inner) * step / std::f64::consts::PI
}

/// The n-th positive zero of J0 (n ≥ 1): McMahon's asymptotic start β + 1/(8β), β = (n − ¼)π,
/// refined by Newton's method with J0' = −J1.
pub fn bessel_j0_zero(n: usize) -> f64 {
    let beta = (n as f64 - 0.25) * std::f64::consts::PI;
    let mut x = beta + 1.0 / (8.0 * beta);
    for _ in 0..20 {
        let dx = bessel_j(0, x) / bessel_j(1, x);
        x += dx;
        if dx.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plates() -> Poiseuille {
        Poiseuille {
            force_m_s2: 2e-4,
            nu_m2_s: 1e-6,
            section: Section::Plates {
                gap_m: 1e-3,
                y0_m: 0.0,
            },
            frame_velocity_m_s: 0.0,
        }
    }

    #[test]
    fn starts_at_rest_and_tends_to_the_parabola() {
        let p = plates();
        for k in 1..10 {
            let y = k as f64 * 1e-4;
            assert!(
                p.velocity(y, 0.0).abs() < 1e-4 * p.max_velocity(),
                "t=0 at y={y}"
            );
            let steady = 2e-4 * y * (1e-3 - y) / 2e-6;
            assert!((p.velocity(y, 5.0) - steady).abs() < 1e-9 * p.max_velocity());
        }
        assert!((p.velocity(5e-4, 100.0) - p.max_velocity()).abs() < 1e-12);
        // Monotone growth at the centre line.
        let mut last = 0.0;
        for k in 1..20 {
            let u = p.velocity(5e-4, 0.05 * k as f64);
            assert!(u > last);
            last = u;
        }
    }

    #[test]
    fn bessel_functions_match_tabulated_values_and_zeros() {
        // Abramowitz & Stegun, tables 9.1 and 9.5.
        assert!((bessel_j(0, 1.0) - 0.765_197_686_557_966_6).abs() < 1e-15);
        assert!((bessel_j(1, 1.0) - 0.440_050_585_744_933_5).abs() < 1e-15);
        assert!((bessel_j(0, 10.0) - -0.245_935_764_451_348_3).abs() < 1e-14);
        assert!((bessel_j(1, 10.0) - 0.043_472_746_168_861_4).abs() < 1e-14);
        assert!((bessel_j0_zero(1) - 2.404_825_557_695_773).abs() < 1e-13);
        assert!((bessel_j0_zero(2) - 5.520_078_110_286_311).abs() < 1e-13);
        assert!((bessel_j0_zero(10) - 30.634_606_468_431_98).abs() < 1e-12);
        // Far out, the zeros stay a half period apart and J0 vanishes there.
        let (a, b) = (bessel_j0_zero(199), bessel_j0_zero(200));
        assert!((b - a - std::f64::consts::PI).abs() < 1e-5);
        assert!(bessel_j(0, b).abs() < 1e-13);
    }

    #[test]
    fn the_pipe_starts_at_rest_and_tends_to_the_hagen_poiseuille_parabola() {
        let r = 5e-4;
        let p = Poiseuille {
            force_m_s2: 2e-4,
            nu_m2_s: 1e-6,
            section: Section::pipe(r, [0.0, 0.0]),
            frame_velocity_m_s: 0.0,
        };
        let umax = p.max_velocity();
        assert!((umax - 2e-4 * r * r / 4e-6).abs() < 1e-18);
        for k in 0..10 {
            let y = k as f64 * 0.1 * r;
            // The series of the parabola converges like n^-3/2 at t = 0: a small remainder.
            assert!(p.velocity(y, 0.0).abs() < 1e-3 * umax, "t=0 at r={y}");
            let steady = umax * (1.0 - (y / r).powi(2));
            assert!((p.velocity(y, 10.0) - steady).abs() < 1e-9 * umax);
        }
        // The slowest mode: after one relaxation time the centre line is short of u_max by
        // the first coefficient times e^-1 (the next mode is e^-5 smaller).
        let tau = p.relaxation_time_s();
        let lambda = bessel_j0_zero(1);
        let deficit = 8.0 / (lambda.powi(3) * bessel_j(1, lambda)) * (-1.0f64).exp();
        let next = bessel_j0_zero(2);
        let second = 8.0 / (next.powi(3) * bessel_j(1, next)) * (-(next / lambda).powi(2)).exp();
        let centre = p.velocity(0.0, tau) / umax;
        assert!((centre - (1.0 - deficit - second)).abs() < 1e-6, "{centre}");
    }
}
