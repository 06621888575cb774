//! Mean-flow references of a turbulent plane channel (method.md J.2, J.3), reported as ratios
//! for `validation.reference = { profile = "turbulent_channel" }`: a 2D LES is not 3D
//! turbulence (method.md J.1), so these are numbers to read, not pass/fail checks.
//!
//! A channel of height H = 2δ with bulk velocity U_b and kinematic viscosity ν, Reynolds
//! number Re = U_b H/ν (Re_m of Dean 1978, as quoted in Pope 2000 §7.1):
//!
//! * **Skin friction** (Dean): C_f = τ_w/(½ρU_b²) = 0.073 Re^(−1/4); friction velocity
//!   u_τ = U_b sqrt(C_f/2), Re_τ = u_τ δ/ν; mean pressure gradient dp/dx = −τ_w/δ.
//! * **Centre-line velocity** (Dean): U_c/U_b = 1.28 Re^(−0.0116).
//! * **Power law**: u = U_c (y/δ)^(1/n), y the distance from the nearer wall, with
//!   U_c/U_b = (n + 1)/n in a channel; by default n = 1/sqrt(f) with the Darcy friction
//!   factor f = 4 C_f of Dean's C_f (method.md J.3 gives n ≈ 1/√f; n = 9.3 at Re = 4e5).
//! * **Log law**: u⁺ = ln(y⁺)/κ + B, κ = 0.41, B = 5.2, u⁺ = u/u_τ, y⁺ = y u_τ/ν, valid for
//!   y⁺ ≥ 30 and y/δ ≤ 0.2 (method.md J.3). The measured u_τ is the mean over those rows of the
//!   friction velocity for which each row's mean velocity satisfies the log law (the rows
//!   are picked with Dean's u_τ, so the window does not move with the fit).
//!
//! At Re = 4e5, U_b = 2 m/s, H = 0.2 m, water (method.md J.2): C_f = 2.90e-3,
//! U_c/U_b = 1.102, u_τ = 0.0762 m/s, dp/dx = −58 Pa/m.

/// Coefficient of Dean's skin-friction correlation C_f = 0.073 Re^(−1/4).
pub const DEAN_SKIN_FRICTION_COEFFICIENT: f64 = 0.073;
/// Exponent of Dean's skin-friction correlation.
pub const DEAN_SKIN_FRICTION_EXPONENT: f64 = -0.25;
/// Coefficient of Dean's centre-line correlation U_c/U_b = 1.28 Re^(−0.0116).
pub const DEAN_CENTRE_COEFFICIENT: f64 = 1.28;
/// Exponent of Dean's centre-line correlation.
pub const DEAN_CENTRE_EXPONENT: f64 = -0.0116;
/// Darcy friction factor over the Fanning skin friction C_f (f = 4 C_f).
pub const DARCY_OVER_FANNING: f64 = 4.0;
/// von Kármán constant κ of the log law (channel, classic value).
pub const KARMAN: f64 = 0.41;
/// Additive constant B of the log law (channel, classic value).
pub const LOG_LAW_INTERCEPT: f64 = 5.2;
/// Lower end of the log layer in wall units, y⁺ ≥ 30.
pub const LOG_LAYER_Y_PLUS_MIN: f64 = 30.0;
/// Upper end of the log layer as a fraction of the half height, y/δ ≤ 0.2 (y⁺ ≤ 0.2 Re_τ).
pub const LOG_LAYER_OUTER_FRACTION: f64 = 0.2;
/// Rows of the log layer needed for a fitted friction velocity.
pub const MIN_LOG_LAYER_ROWS: usize = 2;
/// Bracket of the per-row friction velocity, in bulk velocities (upper end).
const FRICTION_VELOCITY_MAX_OVER_BULK: f64 = 1.0;
/// Bisection steps of the per-row friction velocity (2^-80 of the bracket).
const BISECTION_STEPS: usize = 80;

/// Dean's skin friction C_f = 0.073 Re^(−1/4), Re = U_b H/ν.
pub fn dean_skin_friction(reynolds: f64) -> f64 {
    DEAN_SKIN_FRICTION_COEFFICIENT * reynolds.powf(DEAN_SKIN_FRICTION_EXPONENT)
}

/// Dean's centre-line over bulk velocity U_c/U_b = 1.28 Re^(−0.0116).
pub fn dean_centre_over_bulk(reynolds: f64) -> f64 {
    DEAN_CENTRE_COEFFICIENT * reynolds.powf(DEAN_CENTRE_EXPONENT)
}

/// Friction velocity u_τ = U_b sqrt(C_f/2) [m/s].
pub fn friction_velocity_m_s(bulk_velocity_m_s: f64, skin_friction: f64) -> f64 {
    bulk_velocity_m_s * (0.5 * skin_friction).sqrt()
}

/// Wall shear stress τ_w = C_f ½ ρ U_b² [Pa].
pub fn wall_shear_stress_pa(skin_friction: f64, density_kg_m3: f64, bulk_velocity_m_s: f64) -> f64 {
    skin_friction * 0.5 * density_kg_m3 * bulk_velocity_m_s * bulk_velocity_m_s
}

/// Mean pressure gradient of the developed channel, dp/dx = −τ_w/(H/2) [Pa/m] (flow along +x).
pub fn dean_pressure_gradient_pa_m(wall_shear_stress_pa: f64, height_m: f64) -> f64 {
    -wall_shear_stress_pa / (0.5 * height_m)
}

/// The power-law exponent n = 1/sqrt(f) with the Darcy friction factor f = 4 C_f.
pub fn power_law_exponent(skin_friction: f64) -> f64 {
    1.0 / (DARCY_OVER_FANNING * skin_friction).sqrt()
}

/// U_c/U_b = (n + 1)/n of the power law in a channel.
pub fn power_law_centre_over_bulk(exponent: f64) -> f64 {
    (exponent + 1.0) / exponent
}

/// Power-law velocity u = U_c (y/δ)^(1/n) at the distance `wall_distance_m` from the nearer
/// wall (clamped to [0, δ]) [m/s].
pub fn power_law_velocity_m_s(
    wall_distance_m: f64,
    half_height_m: f64,
    centre_velocity_m_s: f64,
    exponent: f64,
) -> f64 {
    let eta = (wall_distance_m / half_height_m).clamp(0.0, 1.0);
    centre_velocity_m_s * eta.powf(1.0 / exponent)
}

/// Log-law velocity u = u_τ (ln(y u_τ/ν)/κ + B) at the wall distance `wall_distance_m` [m/s].
pub fn log_law_velocity_m_s(
    wall_distance_m: f64,
    friction_velocity_m_s: f64,
    kinematic_viscosity_m2_s: f64,
) -> f64 {
    let y_plus = wall_distance_m * friction_velocity_m_s / kinematic_viscosity_m2_s;
    friction_velocity_m_s * (y_plus.ln() / KARMAN + LOG_LAW_INTERCEPT)
}

/// The friction velocity for which the log law gives `velocity_m_s` at `wall_distance_m`
/// (bisection between y⁺ = 1, where u⁺ = B and the law is increasing in u_τ, and
/// u_τ = U_b), or None if `velocity_m_s` lies outside that bracket.
pub fn log_law_friction_velocity_m_s(
    wall_distance_m: f64,
    velocity_m_s: f64,
    kinematic_viscosity_m2_s: f64,
    bulk_velocity_m_s: f64,
) -> Option<f64> {
    let law = |u_tau: f64| log_law_velocity_m_s(wall_distance_m, u_tau, kinematic_viscosity_m2_s);
    let (mut lo, mut hi) = (
        kinematic_viscosity_m2_s / wall_distance_m,
        FRICTION_VELOCITY_MAX_OVER_BULK * bulk_velocity_m_s,
    );
    if !(lo < hi && law(lo) <= velocity_m_s && velocity_m_s <= law(hi)) {
        return None;
    }
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if law(mid) < velocity_m_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Slope of the least-squares line through `points` (x, y), or None with fewer than two
/// distinct abscissae.
pub fn least_squares_slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let x_mean = points.iter().map(|p| p.0).sum::<f64>() / n;
    let y_mean = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - x_mean).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - x_mean) * (p.1 - y_mean)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Linear interpolation of the rows (height, value) (ordered by height) at `y_m`, or None
/// outside them.
fn interpolate(rows: &[(f64, f64)], y_m: f64) -> Option<f64> {
    rows.windows(2)
        .find(|w| w[0].0 <= y_m && y_m <= w[1].0)
        .map(|w| {
            let span = w[1].0 - w[0].0;
            if span > 0.0 {
                w[0].1 + (w[1].1 - w[0].1) * (y_m - w[0].0) / span
            } else {
                0.5 * (w[0].1 + w[1].1)
            }
        })
}

/// The rows of a mean profile in the log layer (y⁺ ≥ 30 and y at most an outer bound, with a
/// correlation's u_τ), against the log law with that u_τ, and the friction velocity fitted to
/// them: the mean over the rows of the u_τ that puts each on the law.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LogLawFit {
    /// Rows in the log layer.
    pub log_law_rows: usize,
    /// Relative L2 difference of those rows from the log law with the correlation's u_τ.
    pub log_law_relative_l2: Option<f64>,
    /// Friction velocity fitted to those rows (with at least [`MIN_LOG_LAYER_ROWS`]) [m/s].
    pub friction_velocity_fitted_m_s: Option<f64>,
    /// Fitted over the correlation's u_τ.
    pub friction_velocity_ratio: Option<f64>,
}

impl LogLawFit {
    /// The fit over `rows` (wall distance [m], mean u [m/s]) within `outer_m` of the wall,
    /// with the correlation's `friction_velocity_m_s`, ν and the bulk velocity (the bracket of
    /// the per-row friction velocity).
    pub fn of(
        rows: impl Iterator<Item = (f64, f64)>,
        outer_m: f64,
        friction_velocity_m_s: f64,
        kinematic_viscosity_m2_s: f64,
        bulk_velocity_m_s: f64,
    ) -> Self {
        let (u_tau, nu) = (friction_velocity_m_s, kinematic_viscosity_m2_s);
        let log_rows: Vec<(f64, f64)> = rows
            .filter(|&(d, _)| d * u_tau / nu >= LOG_LAYER_Y_PLUS_MIN && d <= outer_m)
            .collect();
        let relative_l2 = (!log_rows.is_empty())
            .then(|| super::relative_l2(&log_rows, |d| log_law_velocity_m_s(d, u_tau, nu)));
        let fitted = (log_rows.len() >= MIN_LOG_LAYER_ROWS)
            .then(|| {
                log_rows
                    .iter()
                    .map(|&(d, u)| log_law_friction_velocity_m_s(d, u, nu, bulk_velocity_m_s))
                    .collect::<Option<Vec<f64>>>()
            })
            .flatten()
            .map(|v| v.iter().sum::<f64>() / v.len() as f64);
        Self {
            log_law_rows: log_rows.len(),
            log_law_relative_l2: relative_l2,
            friction_velocity_fitted_m_s: fitted,
            friction_velocity_ratio: fitted.map(|f| f / u_tau),
        }
    }
}

/// The steady window's mean pressure gradient over the fluid region, as measured: the mean
/// over `steps` steps of each step's least-squares slope (None without a step).
pub fn measured_gradient_pa_m(slope_sum_pa_m: f64, steps: usize) -> Option<f64> {
    (steps > 0).then(|| slope_sum_pa_m / steps as f64)
}

/// What the mean flow of a run is compared with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel {
    /// Lower wall [m].
    pub y0_m: f64,
    /// Height H [m].
    pub height_m: f64,
    /// Bulk velocity U_b [m/s].
    pub bulk_velocity_m_s: f64,
    /// Density of τ_w [kg/m³].
    pub density_kg_m3: f64,
    /// Kinematic viscosity ν [m²/s].
    pub kinematic_viscosity_m2_s: f64,
    /// Power-law exponent n (None: 1/sqrt(4 C_f)).
    pub exponent: Option<f64>,
}

/// The `turbulence_reference` block of `summary.json`: the measured mean flow over the
/// steady window against the correlations (null where a quantity could not be measured).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TurbulenceReference {
    /// Bulk velocity U_b: the steady window's mass flux into the fluid region over the
    /// threshold's mean density and the section [m/s].
    pub bulk_velocity_m_s: f64,
    /// Density of τ_w: the threshold's mean (mixture) density [kg/m³].
    pub density_kg_m3: f64,
    /// ν of the first phase [m²/s].
    pub kinematic_viscosity_m2_s: f64,
    /// Re = U_b H/ν.
    pub reynolds_number: f64,
    /// Dean's C_f.
    pub skin_friction_dean: f64,
    /// Dean's u_τ [m/s].
    pub friction_velocity_dean_m_s: f64,
    /// Re_τ = u_τ δ/ν with Dean's u_τ.
    pub friction_reynolds_number_dean: f64,
    /// n of the power law.
    pub power_law_exponent: f64,
    /// Relative L2 difference of the time-averaged threshold profile from the power law
    /// (both halves, each against the distance from its own wall).
    pub power_law_relative_l2: f64,
    /// The same over the lower and the upper half.
    pub power_law_relative_l2_halves: [f64; 2],
    /// The rows in the log layer (y ≤ 0.2 δ, both walls) against the log law with Dean's u_τ.
    #[serde(flatten)]
    pub log_law: LogLawFit,
    /// Measured mean dp/dx over the fluid region: the mean over the steady window's steps
    /// of the slope of a line fitted to the mean pressure of x bins [Pa/m].
    pub pressure_gradient_pa_m: Option<f64>,
    /// Steps of that mean.
    pub pressure_gradient_steps: usize,
    /// Dean's dp/dx = −τ_w/(H/2) [Pa/m].
    pub pressure_gradient_dean_pa_m: f64,
    /// Measured over Dean's dp/dx.
    pub pressure_gradient_ratio: Option<f64>,
    /// Measured centre-line velocity U_c (the rows interpolated at mid-height) [m/s].
    pub centre_velocity_m_s: Option<f64>,
    /// Measured U_c/U_b.
    pub centre_over_bulk: Option<f64>,
    /// Dean's U_c/U_b.
    pub centre_over_bulk_dean: f64,
    /// Measured over Dean's U_c/U_b.
    pub centre_over_bulk_ratio: Option<f64>,
}

impl Channel {
    /// Compares the time-averaged `rows` (mean height [m], mean u_x [m/s], by increasing
    /// height) and the measured mean pressure gradient over `gradient_steps` steps.
    pub fn compare(
        &self,
        rows: &[(f64, f64)],
        pressure_gradient_pa_m: Option<f64>,
        gradient_steps: usize,
    ) -> TurbulenceReference {
        let (u_b, nu) = (self.bulk_velocity_m_s, self.kinematic_viscosity_m2_s);
        let half = 0.5 * self.height_m;
        let re = u_b * self.height_m / nu;
        let c_f = dean_skin_friction(re);
        let u_tau = friction_velocity_m_s(u_b, c_f);
        let n = self.exponent.unwrap_or_else(|| power_law_exponent(c_f));
        let u_c = u_b * power_law_centre_over_bulk(n);
        let wall_distance = |y: f64| (y - self.y0_m).min(self.y0_m + self.height_m - y);
        let power = |y: f64| power_law_velocity_m_s(wall_distance(y), half, u_c, n);
        let centre = self.y0_m + half;
        let halves = [
            rows.iter()
                .copied()
                .filter(|r| r.0 < centre)
                .collect::<Vec<_>>(),
            rows.iter().copied().filter(|r| r.0 >= centre).collect(),
        ];
        let log_law = LogLawFit::of(
            rows.iter().map(|&(y, u)| (wall_distance(y), u)),
            LOG_LAYER_OUTER_FRACTION * half,
            u_tau,
            nu,
            u_b,
        );
        let tau_w = wall_shear_stress_pa(c_f, self.density_kg_m3, u_b);
        let dpdx_dean = dean_pressure_gradient_pa_m(tau_w, self.height_m);
        let centre_velocity = interpolate(rows, centre);
        let centre_dean = dean_centre_over_bulk(re);
        TurbulenceReference {
            bulk_velocity_m_s: u_b,
            density_kg_m3: self.density_kg_m3,
            kinematic_viscosity_m2_s: nu,
            reynolds_number: re,
            skin_friction_dean: c_f,
            friction_velocity_dean_m_s: u_tau,
            friction_reynolds_number_dean: u_tau * half / nu,
            power_law_exponent: n,
            power_law_relative_l2: super::relative_l2(rows, power),
            power_law_relative_l2_halves: halves.map(|h| super::relative_l2(&h, power)),
            log_law,
            pressure_gradient_pa_m,
            pressure_gradient_steps: gradient_steps,
            pressure_gradient_dean_pa_m: dpdx_dean,
            pressure_gradient_ratio: pressure_gradient_pa_m.map(|g| g / dpdx_dean),
            centre_velocity_m_s: centre_velocity,
            centre_over_bulk: centre_velocity.map(|u| u / u_b),
            centre_over_bulk_dean: centre_dean,
            centre_over_bulk_ratio: centre_velocity.map(|u| u / u_b / centre_dean),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// method.md J.2: Re = 4e5, U_b = 2 m/s, H = 0.2 m, water.
    const U_B: f64 = 2.0;
    const H: f64 = 0.2;
    const NU: f64 = 1.0e-6;
    const RHO: f64 = 1000.0;

    fn close(value: f64, expected: f64, relative: f64) -> bool {
        (value / expected - 1.0).abs() < relative
    }

    #[test]
    fn dean_correlations_give_the_method_numbers() {
        let re = U_B * H / NU;
        assert!((re - 4.0e5).abs() < 1e-6);
        let c_f = dean_skin_friction(re);
        assert!(close(c_f, 2.90e-3, 2e-3), "C_f = {c_f}");
        assert!(close(dean_centre_over_bulk(re), 1.102, 1e-3));
        let u_tau = friction_velocity_m_s(U_B, c_f);
        assert!(close(u_tau, 0.0762, 1e-3), "u_τ = {u_tau}");
        assert!(close(u_tau * 0.5 * H / NU, 7.6e3, 5e-3));
        let dpdx = dean_pressure_gradient_pa_m(wall_shear_stress_pa(c_f, RHO, U_B), H);
        assert!(close(dpdx, -58.0, 2e-3), "dp/dx = {dpdx}");
        // τ_w = ρ u_τ².
        assert!(close(
            wall_shear_stress_pa(c_f, RHO, U_B),
            RHO * u_tau * u_tau,
            1e-12
        ));
    }

    #[test]
    fn power_law_carries_the_bulk_velocity() {
        let n = power_law_exponent(dean_skin_friction(4.0e5));
        assert!(close(n, 9.28, 1e-3), "n = {n}");
        assert!(close(power_law_centre_over_bulk(8.0), 1.125, 1e-12));
        // Midpoint quadrature of u over the half height gives U_b.
        let u_c = U_B * power_law_centre_over_bulk(n);
        let k = 100_000;
        let half = 0.5 * H;
        let mean: f64 = (0..k)
            .map(|i| power_law_velocity_m_s((i as f64 + 0.5) * half / k as f64, half, u_c, n))
            .sum::<f64>()
            / k as f64;
        assert!(close(mean, U_B, 1e-5), "bulk {mean}");
        assert_eq!(power_law_velocity_m_s(2.0 * half, half, u_c, n), u_c);
    }

    #[test]
    fn log_law_inverts_to_its_friction_velocity() {
        let u_tau = 0.0762;
        for y in [4.0e-4, 2.0e-3, 1.5e-2] {
            let u = log_law_velocity_m_s(y, u_tau, NU);
            let back = log_law_friction_velocity_m_s(y, u, NU, U_B).unwrap();
            assert!(close(back, u_tau, 1e-10), "{back} at y = {y}");
        }
        // u⁺ at y⁺ = 1000: ln(1000)/0.41 + 5.2 = 22.05.
        let y = 1000.0 * NU / u_tau;
        assert!(close(
            log_law_velocity_m_s(y, u_tau, NU) / u_tau,
            22.048,
            1e-4
        ));
        // Faster than the law allows with u_τ = U_b, or negative: no solution.
        assert!(log_law_friction_velocity_m_s(1e-3, 100.0, NU, U_B).is_none());
        assert!(log_law_friction_velocity_m_s(1e-3, -1.0, NU, U_B).is_none());
    }

    #[test]
    fn least_squares_slope_of_a_line_and_of_too_few_points() {
        let pts: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 3.0 - 58.0 * i as f64)).collect();
        assert!(close(least_squares_slope(&pts).unwrap(), -58.0, 1e-12));
        assert!(least_squares_slope(&pts[..1]).is_none());
        assert!(least_squares_slope(&[(1.0, 0.0), (1.0, 2.0)]).is_none());
    }

    #[test]
    fn a_flow_on_the_references_reports_unit_ratios() {
        let channel = Channel {
            y0_m: 0.0,
            height_m: H,
            bulk_velocity_m_s: U_B,
            density_kg_m3: RHO,
            kinematic_viscosity_m2_s: NU,
            exponent: None,
        };
        let re = 4.0e5;
        let c_f = dean_skin_friction(re);
        let n = power_law_exponent(c_f);
        let u_c = U_B * power_law_centre_over_bulk(n);
        let rows_n = 100;
        let dy = H / rows_n as f64;
        let power_rows: Vec<(f64, f64)> = (0..rows_n)
            .map(|k| {
                let y = (k as f64 + 0.5) * dy;
                (y, power_law_velocity_m_s(y.min(H - y), 0.5 * H, u_c, n))
            })
            .collect();
        let dpdx = dean_pressure_gradient_pa_m(wall_shear_stress_pa(c_f, RHO, U_B), H);
        let r = channel.compare(&power_rows, Some(dpdx), 10);
        assert!(r.power_law_relative_l2 < 1e-12);
        assert!(r.power_law_relative_l2_halves.iter().all(|&e| e < 1e-12));
        assert!(close(r.pressure_gradient_ratio.unwrap(), 1.0, 1e-12));
        // Mid-height interpolated between the two central rows of the power law.
        assert!(close(r.centre_over_bulk.unwrap(), (n + 1.0) / n, 2e-3));
        let dean = dean_centre_over_bulk(re);
        assert!(close(
            r.centre_over_bulk_ratio.unwrap(),
            (n + 1.0) / n / dean,
            2e-3
        ));
        // Rows on the log law with Dean's u_τ: y⁺ from 38 to 0.2 Re_τ, both walls.
        let u_tau = friction_velocity_m_s(U_B, c_f);
        let log_rows: Vec<(f64, f64)> = power_rows
            .iter()
            .map(|&(y, _)| (y, log_law_velocity_m_s(y.min(H - y), u_tau, NU)))
            .collect();
        let r = channel.compare(&log_rows, None, 0);
        assert_eq!(r.log_law.log_law_rows, 20, "y ≤ 0.2 δ = 10 rows per wall");
        assert!(r.log_law.log_law_relative_l2.unwrap() < 1e-12);
        assert!(close(r.log_law.friction_velocity_ratio.unwrap(), 1.0, 1e-9));
        assert!(r.pressure_gradient_ratio.is_none());
        // No log layer at all: the log-law numbers are null, not zero.
        let r = channel.compare(&power_rows[45..55], None, 0);
        assert_eq!(r.log_law.log_law_rows, 0);
        assert!(
            r.log_law.log_law_relative_l2.is_none()
                && r.log_law.friction_velocity_fitted_m_s.is_none()
        );
    }
}
