//! Immiscible two-phase co-current flow between walls (Huang & Lu 2009; the paper's Fig. 3;
//! method.md I.1): steady Stokes flow driven by a body force per unit volume `G_k = ρ_k g_k` on
//! either phase, periodic along x, walls on the y faces, no slip, continuous velocity and shear
//! stress at the interfaces.
//!
//! Stacked layers (walls at y = 0 and H, interface at y = h, phase 1 below, d = H − h):
//!
//! ```text
//! u1(y) = −G1 y²/(2μ1) + A1 y                       0 ≤ y ≤ h
//! u2(y) = −G2 (H − y)²/(2μ2) + A2 (H − y)           h ≤ y ≤ H
//! A1 = [G1 h² μ2/(2μ1) + G1 h d + G2 d²/2] / (μ2 h + μ1 d)
//! A2 = [G2 d² μ1/(2μ2) + G2 h d + G1 h²/2] / (μ2 h + μ1 d)
//! ```
//!
//! Core–annular (phase 1 in the core |Y| < a, phase 2 in the films a < |Y| < b, Y measured from
//! the channel centre line):
//!
//! ```text
//! u2(Y) = G2 (b² − Y²)/(2μ2) + (G1 − G2) a (b − |Y|)/μ2
//! u1(Y) = G1 (a² − Y²)/(2μ1) + G2 (b² − a²)/(2μ2) + (G1 − G2) a (b − a)/μ2
//! ```
//!
//! The SPH profile of each phase is the x-average of u_x over that phase's fluid particles in
//! bins one spacing high, measured relative to the walls (which may move together along x: the
//! same flow in a moving frame, which must give the same error); the metric is the relative
//! L2 error of each phase against its own analytic values, so a phase with tiny velocities
//! (force on the light phase at ratio 1000) is judged on its own scale.

use crate::particles::Particles;

/// Steady-state tolerance on each phase's relative L2 error (issue #3).
pub const STEADY_TOLERANCE: f64 = 0.02;

/// Geometry of the two-phase layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layout {
    /// Phase 1 below `y0 + h`, phase 2 above.
    Stacked {
        /// Height of the interface above the lower wall [m].
        interface_height_m: f64,
    },
    /// Phase 1 in the core |Y| < a, phase 2 in the wall films.
    CoreAnnular {
        /// Half width a of the core [m].
        core_half_width_m: f64,
    },
}

/// Parameters of the analytic solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoCurrent {
    /// Layout.
    pub layout: Layout,
    /// Lower wall surface [m].
    pub y0_m: f64,
    /// Gap between the walls [m].
    pub gap_m: f64,
    /// Driving force per unit volume of each phase G_k = ρ_k g_k [N/m^3].
    pub force_n_m3: [f64; 2],
    /// Dynamic viscosity of each phase [Pa s].
    pub mu_pa_s: [f64; 2],
    /// Rest density of each phase [kg/m^3] (the relaxation time).
    pub rho_kg_m3: [f64; 2],
    /// Velocity of both walls along x [m/s]: the frame the solution is written in.
    pub frame_velocity_m_s: f64,
}

impl CoCurrent {
    /// Steady u_x(y) [m/s] and the phase (0 or 1) that occupies y.
    pub fn velocity(&self, y_m: f64) -> (f64, usize) {
        let [g1, g2] = self.force_n_m3;
        let [m1, m2] = self.mu_pa_s;
        match self.layout {
            Layout::Stacked {
                interface_height_m: h,
            } => {
                let big_h = self.gap_m;
                let d = big_h - h;
                let y = y_m - self.y0_m;
                let den = m2 * h + m1 * d;
                if y <= h {
                    let a1 = (g1 * h * h * m2 / (2.0 * m1) + g1 * h * d + g2 * d * d / 2.0) / den;
                    (-g1 * y * y / (2.0 * m1) + a1 * y, 0)
                } else {
                    let a2 = (g2 * d * d * m1 / (2.0 * m2) + g2 * h * d + g1 * h * h / 2.0) / den;
                    let z = big_h - y;
                    (-g2 * z * z / (2.0 * m2) + a2 * z, 1)
                }
            }
            Layout::CoreAnnular {
                core_half_width_m: a,
            } => {
                let b = 0.5 * self.gap_m;
                let yy = (y_m - self.y0_m - b).abs();
                if yy <= a {
                    let u = g1 * (a * a - yy * yy) / (2.0 * m1)
                        + g2 * (b * b - a * a) / (2.0 * m2)
                        + (g1 - g2) * a * (b - a) / m2;
                    (u, 0)
                } else {
                    (
                        g2 * (b * b - yy * yy) / (2.0 * m2) + (g1 - g2) * a * (b - yy) / m2,
                        1,
                    )
                }
            }
        }
    }

    /// Binned SPH profile of each phase: (mean height, mean u_x relative to the walls) per
    /// non-empty bin.
    pub fn profiles<const D: usize>(
        &self,
        particles: &Particles<D>,
        dx_m: f64,
    ) -> [Vec<(f64, f64)>; 2] {
        std::array::from_fn(|k| {
            super::binned_profile(
                particles,
                self.y0_m,
                self.gap_m,
                dx_m,
                self.frame_velocity_m_s,
                |phase| phase as usize == k,
            )
        })
    }

    /// Relative L2 error of each phase's profile against its analytic values.
    pub fn relative_l2(&self, profiles: &[Vec<(f64, f64)>; 2]) -> [f64; 2] {
        std::array::from_fn(|k| super::relative_l2(&profiles[k], |y| self.velocity(y).0))
    }

    /// Signed relative offset of each phase's profile, Σ (ū_b − u(ȳ_b)) / Σ u(ȳ_b): how far
    /// the phase as a whole is ahead (> 0) of its analytic values.
    pub fn mean_offset(&self, profiles: &[Vec<(f64, f64)>; 2]) -> [f64; 2] {
        std::array::from_fn(|k| super::mean_offset(&profiles[k], |y| self.velocity(y).0))
    }

    /// Each phase's velocity scale: the RMS of its analytic values over its bins [m/s].
    pub fn velocity_scales(&self, profiles: &[Vec<(f64, f64)>; 2]) -> [f64; 2] {
        std::array::from_fn(|k| super::rms(&profiles[k], |y| self.velocity(y).0))
    }

    /// Relaxation time of the layered flow's slowest mode [s] ([`super::steady`]).
    pub fn relaxation_time_s(&self) -> f64 {
        super::steady::slowest_relaxation_time_s(self.gap_m, |y| {
            let k = self.velocity(self.y0_m + y).1;
            (self.rho_kg_m3[k], self.mu_pa_s[k])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Velocity jump (in units of the change a continuous profile shows over the probe gap)
    /// and relative shear-stress jump at an interface, by second-order one-sided differences.
    fn numeric_shear_jump(c: &CoCurrent, y_interface: f64) -> (f64, f64) {
        let e = 1e-7;
        let u = |y: f64| c.velocity(y).0;
        let (_, p_lo) = c.velocity(y_interface - e);
        let (_, p_hi) = c.velocity(y_interface + e);
        let y = y_interface;
        // Values at the interface extrapolated from each side, and one-sided slopes.
        // Quadratic through the three samples of each side, evaluated at the interface.
        let u_lo = 3.0 * u(y - e) - 3.0 * u(y - 2.0 * e) + u(y - 3.0 * e);
        let u_hi = 3.0 * u(y + e) - 3.0 * u(y + 2.0 * e) + u(y + 3.0 * e);
        let slope_lo = (5.0 * u(y - e) - 8.0 * u(y - 2.0 * e) + 3.0 * u(y - 3.0 * e)) / (2.0 * e);
        let slope_hi = -(5.0 * u(y + e) - 8.0 * u(y + 2.0 * e) + 3.0 * u(y + 3.0 * e)) / (2.0 * e);
        let tau_lo = c.mu_pa_s[p_lo] * slope_lo;
        let tau_hi = c.mu_pa_s[p_hi] * slope_hi;
        let jump = (u_hi - u_lo).abs() / (e * slope_lo.abs().max(slope_hi.abs()) + 1e-300);
        (
            jump,
            (tau_hi - tau_lo).abs() / tau_lo.abs().max(tau_hi.abs()).max(1e-300),
        )
    }

    #[test]
    fn stacked_solution_satisfies_its_conditions() {
        for (g, mu) in [
            ([1.0, 0.0], [1e-3, 1e-5]),
            ([0.0, 1e-3], [1e-3, 5e-4]),
            ([2.0, 1.0], [1e-3, 1e-3]),
        ] {
            let c = CoCurrent {
                layout: Layout::Stacked {
                    interface_height_m: 4e-4,
                },
                y0_m: 0.0,
                gap_m: 1e-3,
                force_n_m3: g,
                mu_pa_s: mu,
                rho_kg_m3: [1000.0, 1.0],
                frame_velocity_m_s: 0.0,
            };
            assert!(c.velocity(0.0).0.abs() < 1e-15);
            assert!(c.velocity(1e-3).0.abs() < 1e-12 * c.velocity(4e-4).0.abs().max(1e-30));
            let (du, dtau) = numeric_shear_jump(&c, 4e-4);
            assert!(du < 1e-3, "velocity jump {du} (in units of e·slope)");
            assert!(dtau < 1e-5, "shear-stress jump {dtau}");
        }
        // Single-phase limit: the Poiseuille parabola.
        let c = CoCurrent {
            layout: Layout::Stacked {
                interface_height_m: 3e-4,
            },
            y0_m: 0.0,
            gap_m: 1e-3,
            force_n_m3: [0.2, 0.2],
            mu_pa_s: [1e-3, 1e-3],
            rho_kg_m3: [1000.0, 1000.0],
            frame_velocity_m_s: 0.0,
        };
        for k in 1..10 {
            let y = k as f64 * 1e-4;
            let exact = 0.2 * y * (1e-3 - y) / 2e-3;
            assert!((c.velocity(y).0 - exact).abs() < 1e-12);
        }
    }

    #[test]
    fn core_annular_solution_satisfies_its_conditions() {
        let c = CoCurrent {
            layout: Layout::CoreAnnular {
                core_half_width_m: 2e-4,
            },
            y0_m: 0.0,
            gap_m: 1e-3,
            force_n_m3: [1.0, 0.0],
            mu_pa_s: [1e-3, 1e-4],
            rho_kg_m3: [1000.0, 100.0],
            frame_velocity_m_s: 0.0,
        };
        assert!(c.velocity(0.0).0.abs() < 1e-12 && c.velocity(1e-3).0.abs() < 1e-12);
        for y in [3e-4, 7e-4] {
            let (du, dtau) = numeric_shear_jump(&c, y);
            assert!(du < 1e-3, "velocity jump {du} (in units of e·slope)");
            assert!(dtau < 1e-5, "shear jump {dtau}");
        }
        assert_eq!(c.velocity(5e-4).1, 0);
        assert_eq!(c.velocity(1e-4).1, 1);
    }
}
