//! Laminar flow developing from a uniform inflow in a round pipe: the independent reference of
//! the developing pipe (issue 31; method.md I.5). The boundary-layer (parabolised) equations
//! of the axisymmetric entrance flow (Hornbeck 1964), with x along the axis, r from it, bulk
//! velocity U and ν:
//!
//! ```text
//! u ∂u/∂x + v ∂u/∂r = −(1/ρ) dp/dx + ν (∂²u/∂r² + (1/r) ∂u/∂r),
//! ∂u/∂x + (1/r) ∂(r v)/∂r = 0,      2/R² ∫₀ᴿ u r dr = U,
//! u = U (x = 0, r < R),   u = v = 0 (r = R),   ∂u/∂r = v = 0 (r = 0).
//! ```
//!
//! Discretisation: central differences on a uniform radial grid, the axis by the symmetric
//! limit (1/r) ∂u/∂r → ∂²u/∂r², marched in x implicitly with the convecting velocities of
//! the previous station (Newton-linearised once: the scheme of Bodoia & Osterle 1961 for the
//! plane channel). Each station solves two tridiagonal systems, A u₁ = b and A u₂ = 1, and
//! sets the pressure gradient G of u = u₁ − G u₂ so that the flow rate is exact; v follows
//! from continuity. The step grows geometrically from a tiny first one (the inlet's corner is
//! singular) to a cap. Axial diffusion is left out: at Re = 81 it shortens the lengths to 95 %
//! and 99 % of the developed centreline by a quarter of a diameter against the full steady
//! equations (2.47 against 2.72 D, 4.50 against 4.76 D; docs/validation.md and
//! docs/scripts/developing_pipe_navier_stokes.py), and near the inlet its centreline runs
//! ahead of theirs (1.34 against 1.11 U at 0.25 D).

/// The developing flow in a pipe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DevelopingPipe {
    /// R [m].
    pub radius_m: f64,
    /// Bulk velocity U [m/s].
    pub bulk_velocity_m_s: f64,
    /// ν [m²/s].
    pub kinematic_viscosity_m2_s: f64,
}

/// The marched solution: u(r) at stations along x.
#[derive(Clone, Debug, PartialEq)]
pub struct DevelopingFlow {
    /// R [m].
    pub radius_m: f64,
    /// Station positions from the inlet [m], increasing.
    pub x_m: Vec<f64>,
    /// u at the radial nodes r_j = j R/n (j = 0..=n) of each station [m/s].
    pub u_m_s: Vec<Vec<f64>>,
}

/// First axial step, in R Re_R (the inlet's corner is singular).
const FIRST_STEP: f64 = 1e-7;
/// Growth of the axial step per station.
const STEP_GROWTH: f64 = 1.02;
/// Largest axial step, in R Re_R.
const MAX_STEP: f64 = 2e-4;

impl DevelopingPipe {
    /// Reynolds number on the diameter, U D/ν.
    pub fn reynolds(&self) -> f64 {
        self.bulk_velocity_m_s * 2.0 * self.radius_m / self.kinematic_viscosity_m2_s
    }

    /// Marches from the inlet to `length_m` on `nodes` radial intervals.
    pub fn solve(&self, length_m: f64, nodes: usize) -> DevelopingFlow {
        let n = nodes.max(4);
        let dr = 1.0 / n as f64;
        // In units of R and U, x in R Re_R: the equations lose their parameter,
        // u u_x + v u_r = −G + u_rr + u_r/r (v in U/Re_R).
        let re_r = self.bulk_velocity_m_s * self.radius_m / self.kinematic_viscosity_m2_s;
        let x_end = length_m / (self.radius_m * re_r);
        let mut u = vec![1.0; n + 1];
        u[n] = 0.0;
        let mut v = vec![0.0; n + 1];
        let mut x = 0.0;
        let mut step = FIRST_STEP;
        let mut out = DevelopingFlow {
            radius_m: self.radius_m,
            x_m: vec![0.0],
            u_m_s: vec![u.iter().map(|w| w * self.bulk_velocity_m_s).collect()],
        };
        let flow_rate = |w: &[f64]| trapezoid_flow_rate(w, dr);
        let (mut lower, mut diag, mut upper) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut rhs, ones) = (vec![0.0; n], vec![1.0; n]);
        // The two solutions with the wall node u_n = 0 appended, and the Thomas scratch.
        let (mut w1, mut w2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
        let mut scratch = (vec![0.0; n], vec![0.0; n]);
        while x < x_end {
            let h = step.min(x_end - x);
            // Rows j = 0..n−1 (u_n = 0 at the wall).
            for j in 0..n {
                let r = j as f64 * dr;
                let conv = u[j] / h;
                if j == 0 {
                    // Axis: v = 0, u_rr + u_r/r → 2 u_rr = 4 (u_1 − u_0)/dr².
                    lower[j] = 0.0;
                    diag[j] = conv + 4.0 / (dr * dr);
                    upper[j] = -4.0 / (dr * dr);
                } else {
                    let visc_lo = (1.0 - 0.5 * dr / r) / (dr * dr);
                    let visc_hi = (1.0 + 0.5 * dr / r) / (dr * dr);
                    let adv = v[j] / (2.0 * dr);
                    lower[j] = -adv - visc_lo;
                    diag[j] = conv + 2.0 / (dr * dr);
                    upper[j] = adv - visc_hi;
                }
                rhs[j] = conv * u[j];
            }
            tridiagonal(&lower, &diag, &upper, &rhs, &mut scratch, &mut w1[..n]);
            tridiagonal(&lower, &diag, &upper, &ones, &mut scratch, &mut w2[..n]);
            let g = (flow_rate(&w1) - 0.5) / flow_rate(&w2);
            // The new station, into w1 (the previous one stays in u for ∂u/∂x).
            for (a, b) in w1.iter_mut().zip(&w2) {
                *a -= g * b;
            }
            let next = &w1;
            // r v = −∫₀ʳ r' ∂u/∂x dr' (trapezoid).
            let mut rv = 0.0;
            v[0] = 0.0;
            for j in 1..=n {
                let (r0, r1) = ((j - 1) as f64 * dr, j as f64 * dr);
                let d0 = (next[j - 1] - u[j - 1]) / h;
                let d1 = (next[j] - u[j]) / h;
                rv -= 0.5 * dr * (r0 * d0 + r1 * d1);
                v[j] = rv / r1;
            }
            v[n] = 0.0;
            u.copy_from_slice(next);
            x += h;
            step = (step * STEP_GROWTH).min(MAX_STEP);
            out.x_m.push(x * self.radius_m * re_r);
            out.u_m_s
                .push(u.iter().map(|w| w * self.bulk_velocity_m_s).collect());
        }
        out
    }
}

/// ∫₀¹ u r dr by the trapezoid rule on nodes r_j = j dr (1/2 for u = 1).
fn trapezoid_flow_rate(u: &[f64], dr: f64) -> f64 {
    let n = u.len() - 1;
    (1..=n)
        .map(|j| {
            let (r0, r1) = ((j - 1) as f64 * dr, j as f64 * dr);
            0.5 * dr * (r0 * u[j - 1] + r1 * u[j])
        })
        .sum()
}

/// Solves the tridiagonal system into `x` (Thomas algorithm; diagonally dominant here), with
/// `scratch` two vectors of the system's size.
fn tridiagonal(
    lower: &[f64],
    diag: &[f64],
    upper: &[f64],
    rhs: &[f64],
    (c, d): &mut (Vec<f64>, Vec<f64>),
    x: &mut [f64],
) {
    let n = diag.len();
    c[0] = upper[0] / diag[0];
    d[0] = rhs[0] / diag[0];
    for j in 1..n {
        let m = diag[j] - lower[j] * c[j - 1];
        c[j] = upper[j] / m;
        d[j] = (rhs[j] - lower[j] * d[j - 1]) / m;
    }
    x[n - 1] = d[n - 1];
    for j in (0..n - 1).rev() {
        x[j] = d[j] - c[j] * x[j + 1];
    }
}

impl DevelopingFlow {
    /// The station pair around `x_m` and the weight of the later one (held beyond the ends).
    fn bracket(&self, x_m: f64) -> (usize, usize, f64) {
        let k = self.x_m.partition_point(|&x| x <= x_m);
        if k == 0 {
            return (0, 0, 0.0);
        }
        if k == self.x_m.len() {
            return (k - 1, k - 1, 0.0);
        }
        let (a, b) = (self.x_m[k - 1], self.x_m[k]);
        (k - 1, k, (x_m - a) / (b - a))
    }

    /// u at (x, r) [m/s], linear between stations and radial nodes.
    pub fn velocity(&self, x_m: f64, r_m: f64) -> f64 {
        let (i0, i1, s) = self.bracket(x_m);
        let n = self.u_m_s[0].len() - 1;
        let t = (r_m / self.radius_m).clamp(0.0, 1.0) * n as f64;
        let j = (t.floor() as usize).min(n - 1);
        let f = t - j as f64;
        let at = |u: &[f64]| u[j] * (1.0 - f) + u[j + 1] * f;
        at(&self.u_m_s[i0]) * (1.0 - s) + at(&self.u_m_s[i1]) * s
    }

    /// The area mean of u over the disc r < `r_m` about the axis at `x_m` [m/s].
    pub fn disc_mean(&self, x_m: f64, r_m: f64) -> f64 {
        let samples = 200;
        let (mut sum, mut weight) = (0.0, 0.0);
        for k in 0..samples {
            let r = (k as f64 + 0.5) / samples as f64 * r_m;
            sum += r * self.velocity(x_m, r);
            weight += r;
        }
        sum / weight
    }

    /// The first x [m] at which the centreline velocity reaches `fraction` of the developed
    /// 2U (None within the solved length).
    pub fn centreline_reaches_m(&self, fraction: f64, bulk_m_s: f64) -> Option<f64> {
        let target = fraction * 2.0 * bulk_m_s;
        let k = self.u_m_s.iter().position(|u| u[0] >= target)?;
        if k == 0 {
            return Some(0.0);
        }
        let (u0, u1) = (self.u_m_s[k - 1][0], self.u_m_s[k][0]);
        let (x0, x1) = (self.x_m[k - 1], self.x_m[k]);
        Some(x0 + (x1 - x0) * (target - u0) / (u1 - u0))
    }
}

/// The laminar entrance length to 99 % of the developed centreline velocity, L/D =
/// [0.619^1.6 + (0.0567 Re)^1.6]^(1/1.6) (Durst et al. 2005, fitted to solutions of the full
/// Navier–Stokes equations) [m].
pub fn durst_entrance_length_m(diameter_m: f64, reynolds: f64) -> f64 {
    diameter_m * (0.619f64.powf(1.6) + (0.0567 * reynolds).powf(1.6)).powf(1.0 / 1.6)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pipe(re: f64) -> DevelopingPipe {
        // R = 1 mm, U = 0.1 m/s: ν from Re on the diameter.
        DevelopingPipe {
            radius_m: 1e-3,
            bulk_velocity_m_s: 0.1,
            kinematic_viscosity_m2_s: 0.1 * 2e-3 / re,
        }
    }

    #[test]
    fn far_downstream_the_flow_is_hagen_poiseuille() {
        let p = pipe(100.0);
        let flow = p.solve(0.2 * 2e-3 * 100.0, 200);
        let x = *flow.x_m.last().unwrap();
        let e = (0..=20)
            .map(|k| {
                let r = k as f64 / 20.0 * 1e-3;
                let exact = 0.2 * (1.0 - (r / 1e-3).powi(2));
                (flow.velocity(x, r) - exact).abs() / 0.2
            })
            .fold(0.0, f64::max);
        assert!(e < 1e-3, "largest deviation {e} of 2U");
    }

    #[test]
    fn the_entrance_length_is_the_boundary_layer_value() {
        // Boundary-layer theory: L_99/(D Re) ≈ 0.056 (Hornbeck 1964; Durst et al.'s large-Re
        // asymptote 0.0567).
        let p = pipe(100.0);
        let flow = p.solve(0.1 * 2e-3 * 100.0, 200);
        let l = flow.centreline_reaches_m(0.99, 0.1).unwrap() / (2e-3 * 100.0);
        assert!((l - 0.0567).abs() < 0.003, "L_99/(D Re) = {l}");
        // The centreline rises monotonically.
        assert!(flow.u_m_s.windows(2).all(|w| w[1][0] >= w[0][0] - 1e-12));
    }

    #[test]
    fn the_march_converges_in_the_radial_grid() {
        let p = pipe(100.0);
        let length = 0.05 * 2e-3 * 100.0;
        let coarse = p.solve(length, 50);
        let mid = p.solve(length, 100);
        let fine = p.solve(length, 200);
        let at = |f: &DevelopingFlow| f.velocity(0.01 * 2e-3 * 100.0, 0.0);
        let (e1, e2) = (
            (at(&coarse) - at(&fine)).abs(),
            (at(&mid) - at(&fine)).abs(),
        );
        assert!(e2 < 1e-3 * 0.2 && e2 < 0.5 * e1, "coarse {e1}, mid {e2}");
    }

    #[test]
    fn durst_relation_at_its_limits() {
        // Large Re: 0.0567 Re D; creeping flow: 0.619 D.
        assert!((durst_entrance_length_m(1.0, 1e4) / 567.0 - 1.0).abs() < 1e-3);
        assert!((durst_entrance_length_m(1.0, 0.0) - 0.619).abs() < 1e-12);
    }
}
