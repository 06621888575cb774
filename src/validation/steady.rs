//! Is a steady window steady? A validation that compares a "steady" state with its steady
//! reference is only as good as the state is steady: still relaxing, the error it reports
//! belongs to a transient; frozen by round-off, it belongs to no physics at all. This module
//! measures both for a layered shear flow between walls (Poiseuille, co-current).
//!
//! * **Drift.** Each phase's mean velocity (relative to the walls) at the output times of the
//!   window, fitted by a straight line: the slope is the drift [m/s²]. A flow relaxing on the
//!   time T of its slowest mode still has `|drift| T` to go (exactly so for one exponential
//!   mode), so the window is steady when `|drift| T / U_k` stays below a tenth of the
//!   tolerance, `U_k` the RMS of phase k's analytic profile (each phase on its own scale).
//!   The time the drift would need to change the error by a tenth of the tolerance,
//!   `0.1 tol U_k / |drift|`, is reported beside it.
//! * **Precision.** A half step adds `½Δt a` to a velocity; in a state of machine epsilon ε an
//!   increment below half an ulp is rounded away. Near equilibrium a mode that is a relative
//!   `e` off accelerates at `e U / T`, so the state stops responding anywhere within
//!   `e < ε T / Δt` of its equilibrium: this band, for the store's
//!   [`StateFloat`], must also stay below a tenth of the tolerance (in `f32` it was 2.6 % for
//!   the 1000:1 core-annular case, T/Δt = 3.5e5; in `f64` it is 1e-10).
//!
//! T is the slowest decay time of `ρ(y) ∂u/∂t = ∂/∂y (μ(y) ∂u/∂y)` with u = 0 on both walls,
//! computed by inverse iteration on a finite-difference grid ([`slowest_relaxation_time_s`]):
//! H²/(π² ν) for one phase; ρ_1 a (b − a)/μ_2 for a core held back by thin films.

use crate::particles::StateFloat;

/// Grid intervals across the gap for [`slowest_relaxation_time_s`] (error O(1/N²), and O(1/N)
/// where a property jumps between grid points).
const RELAXATION_GRID: usize = 4000;
/// Inverse-iteration sweeps (each one cuts the error by λ₁/λ₂ ≤ 1/4 for these flows).
const RELAXATION_SWEEPS: usize = 200;
/// The window is judged against this fraction of the validation's tolerance.
pub const TOLERANCE_FRACTION: f64 = 0.1;
/// Relative spacing of the integrated state's floats (the cast keeps this right for any
/// `StateFloat`).
#[allow(clippy::unnecessary_cast)]
const STATE_EPSILON: f64 = StateFloat::EPSILON as f64;

/// Relaxation time [s] of the slowest mode of `ρ ∂u/∂t = ∂/∂y (μ ∂u/∂y)` across a gap of
/// `gap_m` with no slip on both walls; `medium(y)` gives (ρ [kg/m³], μ [Pa s]) at height `y`
/// above the lower wall.
pub fn slowest_relaxation_time_s(gap_m: f64, medium: impl Fn(f64) -> (f64, f64)) -> f64 {
    let n = RELAXATION_GRID;
    let h = gap_m / n as f64;
    // Interior nodes 1..n-1 (index k - 1); μ at the half points, ρ at the nodes.
    let mu_half: Vec<f64> = (0..n).map(|k| medium((k as f64 + 0.5) * h).1).collect();
    let rho: Vec<f64> = (1..n).map(|k| medium(k as f64 * h).0).collect();
    let m = n - 1;
    // K u = λ M u, K the SPD tridiagonal stiffness (scaled by h²), M = diag(ρ).
    let diag: Vec<f64> = (0..m).map(|k| mu_half[k] + mu_half[k + 1]).collect();
    let off: Vec<f64> = (0..m.saturating_sub(1)).map(|k| -mu_half[k + 1]).collect();
    let mut u: Vec<f64> = (0..m)
        .map(|k| (std::f64::consts::PI * (k + 1) as f64 / n as f64).sin())
        .collect();
    let mut lambda = 0.0;
    for _ in 0..RELAXATION_SWEEPS {
        let rhs: Vec<f64> = u.iter().zip(&rho).map(|(x, r)| x * r).collect();
        u = solve_tridiagonal(&diag, &off, &rhs);
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..m {
            let mut ku = diag[k] * u[k];
            if k > 0 {
                ku += off[k - 1] * u[k - 1];
            }
            if k + 1 < m {
                ku += off[k] * u[k + 1];
            }
            num += u[k] * ku;
            den += u[k] * rho[k] * u[k];
        }
        let norm = den.sqrt();
        u.iter_mut().for_each(|x| *x /= norm);
        lambda = num / den / (h * h);
    }
    1.0 / lambda
}

/// Solves the symmetric tridiagonal system (diagonal `d`, off-diagonal `e`) by the Thomas
/// algorithm (stable here: the matrix is diagonally dominant).
fn solve_tridiagonal(d: &[f64], e: &[f64], b: &[f64]) -> Vec<f64> {
    let m = d.len();
    let mut c = vec![0.0; m];
    let mut x = vec![0.0; m];
    let mut denom = d[0];
    x[0] = b[0] / denom;
    for k in 1..m {
        c[k - 1] = e[k - 1] / denom;
        denom = d[k] - e[k - 1] * c[k - 1];
        x[k] = (b[k] - e[k - 1] * x[k - 1]) / denom;
    }
    for k in (0..m - 1).rev() {
        x[k] -= c[k] * x[k + 1];
    }
    x
}

/// Least-squares slope of `(t, v)` samples (0 for fewer than two distinct times).
pub fn drift(samples: &[(f64, f64)]) -> f64 {
    let n = samples.len() as f64;
    if samples.len() < 2 {
        return 0.0;
    }
    let t_mean = samples.iter().map(|s| s.0).sum::<f64>() / n;
    let v_mean = samples.iter().map(|s| s.1).sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for &(t, v) in samples {
        num += (t - t_mean) * (v - v_mean);
        den += (t - t_mean) * (t - t_mean);
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// What [`assess`] concludes about one phase's window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Neither the drift nor the precision band can move the error by a tenth of its tolerance.
    Steady,
    /// The drift would still change the error by more than that.
    Relaxing,
    /// The state's precision lets it stop anywhere within more than that of its equilibrium.
    Frozen,
    /// Fewer than two output times in the window.
    Unmeasured,
}

/// One phase's steady-window measurement (`summary.json`'s `steady_state` list).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Steadiness {
    /// What is judged (`poiseuille`, `co_current_<phase>`).
    pub name: String,
    /// First and last output time of the window [s].
    pub window_s: [f64; 2],
    /// Output times in the window.
    pub samples: usize,
    /// Mean u_x of the phase relative to the walls at the last output time [m/s].
    pub mean_velocity_m_s: f64,
    /// Slope of the mean velocity over the window [m/s²].
    pub drift_m_s2: f64,
    /// The phase's velocity scale U_k: RMS of its analytic profile [m/s].
    pub velocity_scale_m_s: f64,
    /// Relaxation time T of the flow's slowest mode [s].
    pub relaxation_time_s: f64,
    /// Relative change still to come at the measured drift, |drift| T / U_k (1, the whole
    /// scale, when the window has fewer than two samples: nothing is known).
    pub remaining_change: f64,
    /// Time the drift needs to change the error by a tenth of its tolerance [s] (`None` when
    /// the drift is zero or unmeasured).
    pub time_to_tenth_tolerance_s: Option<f64>,
    /// Relative band within which the state's precision lets it freeze, ε T / Δt.
    pub precision_band: f64,
    /// The verdict.
    pub verdict: Verdict,
}

/// What [`assess`] needs beyond the samples.
#[derive(Clone, Copy, Debug)]
pub struct WindowScales {
    /// The validation's tolerance on the relative error.
    pub tolerance: f64,
    /// U_k [m/s].
    pub velocity_scale_m_s: f64,
    /// T [s].
    pub relaxation_time_s: f64,
    /// The time step [s].
    pub dt_s: f64,
}

/// Judges one phase's window from its `(time, mean velocity)` samples.
pub fn assess(name: &str, samples: &[(f64, f64)], s: WindowScales) -> Steadiness {
    let slope = drift(samples);
    let scale = s.velocity_scale_m_s.abs().max(f64::MIN_POSITIVE);
    let measured = samples.len() >= 2;
    let remaining = if measured {
        slope.abs() * s.relaxation_time_s / scale
    } else {
        1.0
    };
    let limit = TOLERANCE_FRACTION * s.tolerance;
    let band = STATE_EPSILON * s.relaxation_time_s / s.dt_s;
    let verdict = if !measured {
        Verdict::Unmeasured
    } else if band > limit {
        Verdict::Frozen
    } else if remaining > limit {
        Verdict::Relaxing
    } else {
        Verdict::Steady
    };
    Steadiness {
        name: name.to_owned(),
        window_s: [
            samples.first().map_or(f64::NAN, |x| x.0),
            samples.last().map_or(f64::NAN, |x| x.0),
        ],
        samples: samples.len(),
        mean_velocity_m_s: samples.last().map_or(f64::NAN, |x| x.1),
        drift_m_s2: slope,
        velocity_scale_m_s: s.velocity_scale_m_s,
        relaxation_time_s: s.relaxation_time_s,
        remaining_change: remaining,
        time_to_tenth_tolerance_s: (slope != 0.0).then(|| limit * scale / slope.abs()),
        precision_band: band,
        verdict,
    }
}

impl Steadiness {
    /// The two `summary.json` validation entries: the drift and the precision band, each
    /// against a tenth of the tolerance (an unmeasured window fails the drift entry).
    pub fn entries(&self, tolerance: f64) -> [super::ValidationEntry; 2] {
        let limit = TOLERANCE_FRACTION * tolerance;
        let drift = self.remaining_change;
        [
            super::ValidationEntry {
                name: format!("{}_steady_drift", self.name),
                metric: "relative_change_left_at_the_window_drift".into(),
                value: drift,
                tolerance: limit,
                passed: drift <= limit && self.verdict != Verdict::Unmeasured,
            },
            super::ValidationEntry {
                name: format!("{}_precision_band", self.name),
                metric: "relative_band_the_state_precision_can_freeze".into(),
                value: self.precision_band,
                tolerance: limit,
                passed: self.precision_band <= limit,
            },
        ]
    }
}

/// Mean u_x [m/s] relative to the walls (moving at `frame_m_s` along x) of the fluid
/// particles of each of `phases` phases (NaN for a phase with none).
pub fn phase_mean_velocities<const D: usize>(
    particles: &crate::particles::Particles<D>,
    phases: usize,
    frame_m_s: f64,
) -> Vec<f64> {
    let mut sums = vec![(0.0f64, 0usize); phases];
    for i in 0..particles.len() {
        if particles.kind[i] != crate::particles::Kind::Fluid as u8 {
            continue;
        }
        if let Some(s) = sums.get_mut(particles.phase[i] as usize) {
            s.0 += particles.vel_m_s[0][i] - frame_m_s;
            s.1 += 1;
        }
    }
    sums.iter()
        .map(|&(u, n)| if n > 0 { u / n as f64 } else { f64::NAN })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_phase_relaxes_on_the_poiseuille_time() {
        let (h, rho, mu) = (1e-3, 1000.0, 1e-3);
        let t = slowest_relaxation_time_s(h, |_| (rho, mu));
        let exact = h * h * rho / (mu * std::f64::consts::PI.powi(2));
        assert!((t / exact - 1.0).abs() < 1e-5, "{t} against {exact}");
    }

    #[test]
    fn a_core_on_thin_films_relaxes_on_the_film_time() {
        // Core |Y| < a of density ρ1, films a < |Y| < b of viscosity μ2 ≪ μ1.
        let (a, b, rho1, mu1, rho2, mu2) = (3e-4, 5e-4, 1000.0, 1e-3, 1.0, 5e-6);
        let t = slowest_relaxation_time_s(2.0 * b, |y| {
            if (y - b).abs() < a {
                (rho1, mu1)
            } else {
                (rho2, mu2)
            }
        });
        let rigid = rho1 * a * (b - a) / mu2;
        assert!((t / rigid - 1.0).abs() < 0.01, "{t} against {rigid}");
    }

    #[test]
    fn verdicts_follow_the_drift_and_the_precision() {
        let scales = WindowScales {
            tolerance: 0.02,
            velocity_scale_m_s: 1.0,
            relaxation_time_s: 10.0,
            dt_s: 1e-3,
        };
        let still: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 1.0)).collect();
        assert_eq!(assess("x", &still, scales).verdict, Verdict::Steady);
        // 1e-3 per second over T = 10 s: 1 % still to come, half the tolerance.
        let moving: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 1.0 + 1e-3 * k as f64)).collect();
        let m = assess("x", &moving, scales);
        assert_eq!(m.verdict, Verdict::Relaxing);
        assert!((m.remaining_change - 0.01).abs() < 1e-12);
        assert!((m.time_to_tenth_tolerance_s.unwrap() - 2.0).abs() < 1e-9);
        // A time step so small that ε T / Δt is twice a tenth of the tolerance.
        let tiny = WindowScales {
            dt_s: STATE_EPSILON * 10.0 / 4e-3,
            ..scales
        };
        let frozen = assess("x", &still, tiny);
        assert_eq!(frozen.verdict, Verdict::Frozen);
        assert!((frozen.precision_band - 4e-3).abs() < 1e-12);
        let [d, p] = m.entries(0.02);
        assert!(!d.passed && p.passed);
        let [d, p] = frozen.entries(0.02);
        assert!(d.passed && !p.passed);
        // One sample: nothing is known, the drift entry fails.
        let one = assess("x", &still[..1], scales);
        assert_eq!(one.verdict, Verdict::Unmeasured);
        let [d, _] = one.entries(0.02);
        assert!(!d.passed && d.value == 1.0);
    }
}
