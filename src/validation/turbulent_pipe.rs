//! Mean-flow references of developed turbulent flow in a smooth round pipe (method.md J.5),
//! reported as ratios for `validation.reference = { profile = "turbulent_pipe" }`: at the
//! resolutions a 3D pipe affords here (D/Δx ≈ 20, the first particle at y⁺ of several
//! hundred) the LES resolves no near-wall turbulence, so these are numbers to read, not
//! pass/fail checks.
//!
//! A pipe of diameter D = 2R with bulk velocity U_b and kinematic viscosity ν, Re = U_b D/ν:
//!
//! * **Friction factor** (Prandtl's friction law for smooth pipes, Pope 2000 §7.3):
//!   1/√f = 2.0 log₁₀(Re √f) − 0.8, with the Darcy factor f = 8 τ_w/(ρU_b²); friction
//!   velocity u_τ = U_b sqrt(f/8), Re_τ = u_τ R/ν; mean pressure gradient
//!   dp/dx = −2 τ_w/R.
//! * **Power law**: u = U_c (y/R)^(1/n), y = R − r the distance from the wall, with
//!   U_c/U_b = (n + 1)(2n + 1)/(2n²) in a pipe (the section average of the law); by default
//!   n = 1/√f (the exponent of the channel's J.3, there from Dean's C_f).
//! * **Log law**: u⁺ = ln(y⁺)/κ + B with the channel's κ and B
//!   ([`super::turbulent_channel::KARMAN`], [`super::turbulent_channel::LOG_LAW_INTERCEPT`]),
//!   over the radial rows with y⁺ ≥ 30 and y ≤ 0.2 R.
//!
//! At Re = 4e5, U_b = 2 m/s, D = 0.2 m, water: f = 0.01371, u_τ = 0.0828 m/s, n = 8.54,
//! U_c/U_b = 1.182, dp/dx = −137 Pa/m.

use super::turbulent_channel::{LogLawFit, LOG_LAYER_OUTER_FRACTION};

/// Slope of Prandtl's friction law 1/√f = A log₁₀(Re √f) + B.
pub const PRANDTL_SLOPE: f64 = 2.0;
/// Intercept of Prandtl's friction law.
pub const PRANDTL_INTERCEPT: f64 = -0.8;
/// Darcy friction factor over the wall stress in dynamic heads: f = 8 τ_w/(ρ U_b²).
const DARCY_OVER_WALL_STRESS: f64 = 8.0;
/// Fixed-point iterations of Prandtl's law in 1/√f (it contracts by a factor of about
/// 2/(ln 10 · 1/√f) ≈ 0.1 per step at Re ≥ 1e4).
const FRICTION_ITERATIONS: usize = 60;

/// Darcy friction factor of a smooth pipe at Re = U_b D/ν from Prandtl's friction law.
pub fn prandtl_friction_factor(reynolds: f64) -> f64 {
    let mut inverse_sqrt = 1.0 / 0.1; // f = 0.01, near the law's value over 1e4..1e7
    for _ in 0..FRICTION_ITERATIONS {
        inverse_sqrt = PRANDTL_SLOPE * (reynolds / inverse_sqrt).log10() + PRANDTL_INTERCEPT;
    }
    1.0 / (inverse_sqrt * inverse_sqrt)
}

/// Friction velocity u_τ = U_b sqrt(f/8) [m/s].
pub fn friction_velocity_m_s(bulk_velocity_m_s: f64, friction_factor: f64) -> f64 {
    bulk_velocity_m_s * (friction_factor / DARCY_OVER_WALL_STRESS).sqrt()
}

/// Mean pressure gradient of developed pipe flow, dp/dx = −2 τ_w/R [Pa/m] (flow along +x).
pub fn developed_pressure_gradient_pa_m(wall_shear_stress_pa: f64, radius_m: f64) -> f64 {
    -2.0 * wall_shear_stress_pa / radius_m
}

/// U_c/U_b = (n + 1)(2n + 1)/(2n²) of the power law over a circular section.
pub fn power_law_centre_over_bulk(exponent: f64) -> f64 {
    (exponent + 1.0) * (2.0 * exponent + 1.0) / (2.0 * exponent * exponent)
}

/// Power-law velocity u = U_c ((R − r)/R)^(1/n) at the radius `radius_m` (clamped to
/// [0, R]) [m/s].
pub fn power_law_velocity_m_s(
    radius_m: f64,
    pipe_radius_m: f64,
    centre_velocity_m_s: f64,
    exponent: f64,
) -> f64 {
    let eta = (1.0 - radius_m / pipe_radius_m).clamp(0.0, 1.0);
    centre_velocity_m_s * eta.powf(1.0 / exponent)
}

/// What the mean flow of a run is compared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pipe {
    /// Radius R [m].
    pub radius_m: f64,
    /// Bulk velocity U_b [m/s].
    pub bulk_velocity_m_s: f64,
    /// Density of τ_w [kg/m³].
    pub density_kg_m3: f64,
    /// Kinematic viscosity ν [m²/s].
    pub kinematic_viscosity_m2_s: f64,
    /// Power-law exponent n (None: 1/√f).
    pub exponent: Option<f64>,
}

/// The `turbulent_pipe_reference` block of `summary.json`: the measured mean flow over the
/// steady window against the smooth-pipe correlations (null where a quantity could not be
/// measured).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TurbulentPipeReference {
    /// Bulk velocity U_b: the steady window's mass flux into the fluid region over the
    /// threshold's mean density and πR² [m/s].
    pub bulk_velocity_m_s: f64,
    /// Density of τ_w: the threshold's mean (mixture) density [kg/m³].
    pub density_kg_m3: f64,
    /// ν of the first phase [m²/s].
    pub kinematic_viscosity_m2_s: f64,
    /// Re = U_b D/ν.
    pub reynolds_number: f64,
    /// Prandtl's Darcy friction factor f.
    pub friction_factor_prandtl: f64,
    /// u_τ = U_b sqrt(f/8) [m/s].
    pub friction_velocity_prandtl_m_s: f64,
    /// Re_τ = u_τ R/ν with that u_τ.
    pub friction_reynolds_number_prandtl: f64,
    /// n of the power law.
    pub power_law_exponent: f64,
    /// Relative L2 difference of the time-averaged radial profile at the outflow threshold
    /// (bins of Δx in r) from the power law.
    pub power_law_relative_l2: f64,
    /// The radial rows in the log layer (y ≤ 0.2 R) against the log law with Prandtl's u_τ.
    #[serde(flatten)]
    pub log_law: LogLawFit,
    /// Measured mean dp/dx over the fluid region (as the channel's: the steps' mean of the
    /// least-squares slope of the x-binned mean pressure) [Pa/m].
    pub pressure_gradient_pa_m: Option<f64>,
    /// Steps of that mean.
    pub pressure_gradient_steps: usize,
    /// dp/dx = −2 τ_w/R with Prandtl's f [Pa/m].
    pub pressure_gradient_prandtl_pa_m: f64,
    /// Measured over Prandtl's dp/dx.
    pub pressure_gradient_ratio: Option<f64>,
    /// Mean radius of the innermost radial bin (r < Δx) [m].
    pub centre_bin_radius_m: Option<f64>,
    /// Measured mean velocity of that bin [m/s].
    pub centre_velocity_m_s: Option<f64>,
    /// That velocity over U_b.
    pub centre_over_bulk: Option<f64>,
    /// The power law's u/U_b at the same radius.
    pub centre_over_bulk_power_law: Option<f64>,
    /// Measured over the power law's.
    pub centre_over_bulk_ratio: Option<f64>,
}

impl Pipe {
    /// Compares the time-averaged radial `rows` (mean r [m], mean u_x [m/s], by increasing r)
    /// and the measured mean pressure gradient over `gradient_steps` steps.
    pub fn compare(
        &self,
        rows: &[(f64, f64)],
        pressure_gradient_pa_m: Option<f64>,
        gradient_steps: usize,
    ) -> TurbulentPipeReference {
        let (u_b, nu, radius) = (
            self.bulk_velocity_m_s,
            self.kinematic_viscosity_m2_s,
            self.radius_m,
        );
        let re = u_b * 2.0 * radius / nu;
        let f = prandtl_friction_factor(re);
        let u_tau = friction_velocity_m_s(u_b, f);
        let n = self.exponent.unwrap_or_else(|| 1.0 / f.sqrt());
        let u_c = u_b * power_law_centre_over_bulk(n);
        let power = |r: f64| power_law_velocity_m_s(r, radius, u_c, n);
        let log_law = LogLawFit::of(
            rows.iter().map(|&(r, u)| (radius - r, u)),
            LOG_LAYER_OUTER_FRACTION * radius,
            u_tau,
            nu,
            u_b,
        );
        let tau_w = self.density_kg_m3 * u_tau * u_tau;
        let dpdx = developed_pressure_gradient_pa_m(tau_w, radius);
        let centre = rows.first().copied();
        let centre_law = centre.map(|(r, _)| power(r) / u_b);
        TurbulentPipeReference {
            bulk_velocity_m_s: u_b,
            density_kg_m3: self.density_kg_m3,
            kinematic_viscosity_m2_s: nu,
            reynolds_number: re,
            friction_factor_prandtl: f,
            friction_velocity_prandtl_m_s: u_tau,
            friction_reynolds_number_prandtl: u_tau * radius / nu,
            power_law_exponent: n,
            power_law_relative_l2: super::relative_l2(rows, power),
            log_law,
            pressure_gradient_pa_m,
            pressure_gradient_steps: gradient_steps,
            pressure_gradient_prandtl_pa_m: dpdx,
            pressure_gradient_ratio: pressure_gradient_pa_m.map(|g| g / dpdx),
            centre_bin_radius_m: centre.map(|c| c.0),
            centre_velocity_m_s: centre.map(|c| c.1),
            centre_over_bulk: centre.map(|c| c.1 / u_b),
            centre_over_bulk_power_law: centre_law,
            centre_over_bulk_ratio: centre.zip(centre_law).map(|(c, law)| c.1 / u_b / law),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validation::turbulent_channel::log_law_velocity_m_s;

    /// method.md J.5: Re = 4e5, U_b = 2 m/s, D = 0.2 m, water.
    const U_B: f64 = 2.0;
    const R: f64 = 0.1;
    const NU: f64 = 1.0e-6;
    const RHO: f64 = 1000.0;

    fn close(value: f64, expected: f64, relative: f64) -> bool {
        (value / expected - 1.0).abs() < relative
    }

    #[test]
    fn prandtl_law_gives_the_method_numbers_and_satisfies_itself() {
        let re = U_B * 2.0 * R / NU;
        let f = prandtl_friction_factor(re);
        assert!(close(f, 0.01371, 2e-3), "f = {f}");
        // The fixed point solves the law to rounding.
        let residual = 1.0 / f.sqrt() - (2.0 * (re * f.sqrt()).log10() - 0.8);
        assert!(residual.abs() < 1e-12, "residual {residual}");
        // Moody-chart values of a smooth pipe: f ≈ 0.0309 at 1e4 and 0.0116 at 1e6.
        assert!(close(prandtl_friction_factor(1.0e4), 0.0309, 5e-3));
        assert!(close(prandtl_friction_factor(1.0e6), 0.01165, 5e-3));
        let u_tau = friction_velocity_m_s(U_B, f);
        assert!(close(u_tau, 0.0828, 2e-3), "u_τ = {u_tau}");
        let dpdx = developed_pressure_gradient_pa_m(RHO * u_tau * u_tau, R);
        // Darcy–Weisbach: dp/dx = −f ρ U_b²/(2D).
        assert!(close(dpdx, -f * RHO * U_B * U_B / (4.0 * R), 1e-12));
        assert!(close(dpdx, -137.1, 2e-3), "dp/dx = {dpdx}");
    }

    #[test]
    fn the_power_law_carries_the_bulk_velocity_over_the_circle() {
        let n = 8.54;
        assert!(close(power_law_centre_over_bulk(n), 1.182, 1e-3));
        assert!(close(power_law_centre_over_bulk(7.0), 1.2245, 1e-3));
        // Midpoint quadrature of 2π r u dr over πR² gives U_b.
        let u_c = U_B * power_law_centre_over_bulk(n);
        let k = 200_000;
        let dr = R / k as f64;
        let flux: f64 = (0..k)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                2.0 * r * power_law_velocity_m_s(r, R, u_c, n) * dr
            })
            .sum();
        assert!(close(flux / (R * R), U_B, 1e-5), "bulk {}", flux / (R * R));
        assert_eq!(power_law_velocity_m_s(0.0, R, u_c, n), u_c);
        assert_eq!(power_law_velocity_m_s(R, R, u_c, n), 0.0);
    }

    #[test]
    fn a_flow_on_the_references_reports_unit_ratios() {
        let pipe = Pipe {
            radius_m: R,
            bulk_velocity_m_s: U_B,
            density_kg_m3: RHO,
            kinematic_viscosity_m2_s: NU,
            exponent: None,
        };
        let f = prandtl_friction_factor(4.0e5);
        let n = 1.0 / f.sqrt();
        let u_c = U_B * power_law_centre_over_bulk(n);
        let bins = 50;
        let dr = R / bins as f64;
        let radii: Vec<f64> = (0..bins).map(|k| (k as f64 + 0.5) * dr).collect();
        let power_rows: Vec<(f64, f64)> = radii
            .iter()
            .map(|&r| (r, power_law_velocity_m_s(r, R, u_c, n)))
            .collect();
        let u_tau = friction_velocity_m_s(U_B, f);
        let dpdx = developed_pressure_gradient_pa_m(RHO * u_tau * u_tau, R);
        let report = pipe.compare(&power_rows, Some(dpdx), 7);
        assert!(report.power_law_relative_l2 < 1e-12);
        assert!(close(report.pressure_gradient_ratio.unwrap(), 1.0, 1e-12));
        assert_eq!(report.pressure_gradient_steps, 7);
        assert!(close(report.centre_over_bulk_ratio.unwrap(), 1.0, 1e-12));
        assert_eq!(report.centre_bin_radius_m, Some(0.5 * dr));
        // Rows on the log law with Prandtl's u_τ: y ≤ 0.2 R holds 10 of the 50 bins, all
        // beyond y⁺ = 30 (y⁺ = 83 at the outermost).
        let log_rows: Vec<(f64, f64)> = radii
            .iter()
            .map(|&r| (r, log_law_velocity_m_s(R - r, u_tau, NU)))
            .collect();
        let report = pipe.compare(&log_rows, None, 0);
        assert_eq!(report.log_law.log_law_rows, 10);
        assert!(report.log_law.log_law_relative_l2.unwrap() < 1e-12);
        assert!(close(
            report.log_law.friction_velocity_ratio.unwrap(),
            1.0,
            1e-9
        ));
        assert!(report.pressure_gradient_ratio.is_none());
        // A profile 10 % fast everywhere is 10 % off the power law.
        let fast: Vec<(f64, f64)> = power_rows.iter().map(|&(r, u)| (r, 1.1 * u)).collect();
        let report = pipe.compare(&fast, None, 0);
        assert!(close(report.power_law_relative_l2, 0.1, 1e-9));
        assert!(close(report.centre_over_bulk_ratio.unwrap(), 1.1, 1e-12));
        // No rows at all: nothing measured is reported as a number.
        let report = pipe.compare(&[], None, 0);
        assert!(
            report.centre_velocity_m_s.is_none() && report.log_law.log_law_relative_l2.is_none()
        );
    }
}
