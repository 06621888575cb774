//! Transient plane Poiseuille flow (Morris, Fox & Zhu 1997; method.md I.2).
//!
//! Plates at y = 0 and y = L, body force F along x, fluid at rest at t = 0:
//!
//! ```text
//! u(y, t) = F y (L − y) / (2ν) − Σ_{n≥0} 4 F L² / (ν π³ (2n+1)³) sin(π y (2n+1)/L) exp(−(2n+1)² π² ν t / L²)
//! ```
//!
//! The SPH profile is the x- (and z-) average of u_x over fluid particles in bins one spacing
//! high; the metric is the relative L2 error over the bins,
//! `sqrt(Σ_b (ū_b − u(ȳ_b, t))² / Σ_b u(ȳ_b, t)²)`, evaluated at the mean height ȳ_b of each bin.

use crate::particles::Particles;

/// Steady-state tolerance on the relative L2 error at 40 particles across the gap (issue #2).
pub const STEADY_TOLERANCE: f64 = 0.01;
/// Transient tolerance on the relative L2 error at 40 particles across the gap (issue #2).
pub const TRANSIENT_TOLERANCE: f64 = 0.03;
/// Series terms: the n-th term decays like (2n+1)^-3 and exp(−(2n+1)²…); 200 terms are far
/// below f32 resolution even at t = 0.
const SERIES_TERMS: usize = 200;

/// Parameters of the analytic solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poiseuille {
    /// Body acceleration along x [m/s²].
    pub force_m_s2: f64,
    /// Kinematic viscosity [m²/s].
    pub nu_m2_s: f64,
    /// Gap between the walls [m].
    pub gap_m: f64,
    /// Height of the lower wall surface [m].
    pub y0_m: f64,
    /// Velocity of both walls along x [m/s]: the frame the solution is written in.
    pub frame_velocity_m_s: f64,
}

impl Poiseuille {
    /// u_x(y, t) [m/s].
    pub fn velocity(&self, y_m: f64, t_s: f64) -> f64 {
        let (f, nu, l) = (self.force_m_s2, self.nu_m2_s, self.gap_m);
        let y = y_m - self.y0_m;
        let mut u = f * y * (l - y) / (2.0 * nu);
        let pi = std::f64::consts::PI;
        for n in 0..SERIES_TERMS {
            let k = (2 * n + 1) as f64;
            let decay = (-k * k * pi * pi * nu * t_s / (l * l)).exp();
            if decay < 1e-300 {
                break;
            }
            u -= 4.0 * f * l * l / (nu * pi.powi(3) * k.powi(3)) * (pi * y * k / l).sin() * decay;
        }
        u
    }

    /// Largest steady velocity F L²/(8ν) [m/s].
    pub fn max_velocity(&self) -> f64 {
        self.force_m_s2 * self.gap_m * self.gap_m / (8.0 * self.nu_m2_s)
    }

    /// SPH profile binned by height: (mean height, mean u_x) per non-empty bin of height `dx_m`.
    pub fn profile<const D: usize>(&self, particles: &Particles<D>, dx_m: f64) -> Vec<(f64, f64)> {
        super::binned_profile(
            particles,
            self.y0_m,
            self.gap_m,
            dx_m,
            self.frame_velocity_m_s,
            |_| true,
        )
    }

    /// Relaxation time of the slowest mode, L²/(π² ν) [s].
    pub fn relaxation_time_s(&self) -> f64 {
        self.gap_m * self.gap_m / (std::f64::consts::PI.powi(2) * self.nu_m2_s)
    }

    /// RMS of the steady profile over a binned profile's heights [m/s].
    pub fn velocity_scale(&self, profile: &[(f64, f64)]) -> f64 {
        super::rms(profile, |y| self.velocity(y, f64::INFINITY))
    }

    /// Relative L2 error of a binned profile against u(y, t).
    pub fn relative_l2(&self, profile: &[(f64, f64)], t_s: f64) -> f64 {
        super::relative_l2(profile, |y| self.velocity(y, t_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_at_rest_and_tends_to_the_parabola() {
        let p = Poiseuille {
            force_m_s2: 2e-4,
            nu_m2_s: 1e-6,
            gap_m: 1e-3,
            y0_m: 0.0,
            frame_velocity_m_s: 0.0,
        };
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
}
