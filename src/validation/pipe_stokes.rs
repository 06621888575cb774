//! Steady laminar flow of two stratified fluids in a round pipe: the independent reference of
//! the stratified pipe (issue 31; method.md I.2). On the pipe's cross-section, with the axial
//! velocity u(y, z) and each phase k driven by the axial force density G_k [N/m³],
//!
//! ```text
//! μ_k ∇²u = −G_k  in phase k,    u = 0 on r = R,
//! u and μ ∂u/∂n continuous across the flat interface y = y_i.
//! ```
//!
//! Discretisation: finite volumes on an n × n grid of square cells over the pipe's bounding
//! square, the unknowns at the centres of the cells that lie inside r < R. A face between two
//! cells carries the flux μ_f (u_P − u_Q) with μ_f the harmonic mean of the two cells'
//! viscosities: exact for piecewise-linear u, so the interface conditions hold to second order
//! when the interface lies on cell faces (the solver puts it there). A link from an inside
//! centre P to an outside one crosses the wall at the fraction θ of the spacing; its flux is
//! μ_P u_P / θ (the wall value 0 at the crossing, not at the outside centre), which keeps the
//! matrix symmetric and positive definite. Solved by conjugate gradients with the diagonal as
//! preconditioner, to a relative residual of 1e-12.

/// Two fluids layered across a round pipe, the interface flat and normal to y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayeredPipe {
    /// R [m].
    pub radius_m: f64,
    /// Height of the interface above the pipe's bottom, h (0 < h < 2R) [m].
    pub interface_height_m: f64,
    /// Dynamic viscosities below and above the interface [Pa s].
    pub mu_pa_s: [f64; 2],
    /// Axial force densities below and above (−dp/dx + ρ_k f_k) [N/m³].
    pub force_n_m3: [f64; 2],
}

/// The solved section: u at the cell centres (0 outside the pipe), y across the layers and z
/// along them, both from the pipe's axis.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionFlow {
    /// Cells per side.
    pub cells: usize,
    /// R [m].
    pub radius_m: f64,
    /// Cell width 2R/cells [m].
    pub cell_m: f64,
    /// u [m/s], row-major: index j·cells + i for the cell at (y_j, z_i).
    pub u_m_s: Vec<f64>,
    /// Phase per cell (0 below the interface, 1 above), `None` outside the pipe.
    pub phase: Vec<Option<u8>>,
}

impl LayeredPipe {
    /// Solves on about `cells` cells per side, rounded so that the interface lies on a cell
    /// face.
    pub fn solve(&self, cells: usize) -> SectionFlow {
        let r = self.radius_m;
        let diameter = 2.0 * r;
        // Cells below the interface, whole: the interface on a face.
        let below = (self.interface_height_m / diameter * cells as f64)
            .round()
            .max(1.0);
        let cell = self.interface_height_m / below;
        let n = (diameter / cell).round() as usize;
        let centre = |k: usize| -r + (k as f64 + 0.5) * cell;
        let y_interface = -r + self.interface_height_m;
        let index = |j: usize, i: usize| j * n + i;
        let mut phase = vec![None; n * n];
        for j in 0..n {
            for i in 0..n {
                if centre(j).hypot(centre(i)) < r {
                    phase[index(j, i)] = Some(u8::from(centre(j) > y_interface));
                }
            }
        }
        let mu = |k: Option<u8>| k.map(|k| self.mu_pa_s[k as usize]);
        // The operator as (diagonal, neighbour links with their weights).
        let mut diagonal = vec![0.0; n * n];
        let mut links: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n * n];
        let mut rhs = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                let p = index(j, i);
                let Some(mu_p) = mu(phase[p]) else { continue };
                rhs[p] = self.force_n_m3[phase[p].unwrap_or(0) as usize] * cell * cell;
                for (dj, di) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (jq, iq) = (j as i64 + dj, i as i64 + di);
                    let inside = (0..n as i64).contains(&jq) && (0..n as i64).contains(&iq);
                    let q = inside.then(|| index(jq as usize, iq as usize));
                    match q.and_then(|q| mu(phase[q]).map(|m| (q, m))) {
                        Some((q, mu_q)) => {
                            let mu_f = 2.0 * mu_p * mu_q / (mu_p + mu_q);
                            diagonal[p] += mu_f;
                            links[p].push((q, mu_f));
                        }
                        None => {
                            let theta = wall_fraction(
                                [centre(j), centre(i)],
                                [dj as f64 * cell, di as f64 * cell],
                                r,
                            );
                            diagonal[p] += mu_p / theta;
                        }
                    }
                }
            }
        }
        let u = conjugate_gradient(&diagonal, &links, &rhs);
        SectionFlow {
            cells: n,
            radius_m: r,
            cell_m: cell,
            u_m_s: u,
            phase,
        }
    }
}

/// θ ∈ (0, 1]: where the link from `p` (inside the circle of radius `r`) along `step` crosses it.
fn wall_fraction(p: [f64; 2], step: [f64; 2], r: f64) -> f64 {
    // |p + θ s|² = r²: a θ² + 2 b θ + c = 0 with c < 0, the positive root.
    let a = step[0] * step[0] + step[1] * step[1];
    let b = p[0] * step[0] + p[1] * step[1];
    let c = p[0] * p[0] + p[1] * p[1] - r * r;
    ((-b + (b * b - a * c).sqrt()) / a).clamp(1e-6, 1.0)
}

/// Solves (diag − links) u = rhs by conjugate gradients, Jacobi-preconditioned; rows with a
/// zero diagonal (cells outside the pipe) stay 0.
fn conjugate_gradient(diagonal: &[f64], links: &[Vec<(usize, f64)>], rhs: &[f64]) -> Vec<f64> {
    let apply = |x: &[f64], out: &mut [f64]| {
        for p in 0..x.len() {
            out[p] = diagonal[p] * x[p] - links[p].iter().map(|&(q, w)| w * x[q]).sum::<f64>();
        }
    };
    let precondition = |r: &[f64]| -> Vec<f64> {
        r.iter()
            .zip(diagonal)
            .map(|(r, d)| if *d > 0.0 { r / d } else { 0.0 })
            .collect()
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let n = rhs.len();
    let mut x = vec![0.0; n];
    let mut r = rhs.to_vec();
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let target = 1e-12 * dot(rhs, rhs).sqrt();
    let mut ap = vec![0.0; n];
    for _ in 0..20 * n.max(1) {
        if dot(&r, &r).sqrt() <= target {
            break;
        }
        apply(&p, &mut ap);
        let alpha = rz / dot(&p, &ap);
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        z = precondition(&r);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for k in 0..n {
            p[k] = z[k] + beta * p[k];
        }
    }
    x
}

impl SectionFlow {
    /// u at (y, z) from the axis [m/s]: bilinear between cell centres, with the wall's 0 for
    /// the centres outside the pipe; 0 beyond the wall.
    pub fn velocity(&self, y_m: f64, z_m: f64) -> f64 {
        if y_m.hypot(z_m) >= self.radius_m {
            return 0.0;
        }
        let n = self.cells;
        let at = |v: f64| {
            let s = ((v + self.radius_m) / self.cell_m - 0.5).clamp(0.0, (n - 1) as f64);
            let k = (s.floor() as usize).min(n.saturating_sub(2));
            (k, s - k as f64)
        };
        let ((j, fy), (i, fz)) = (at(y_m), at(z_m));
        let u = |j: usize, i: usize| self.u_m_s[j * n + i];
        (1.0 - fy) * ((1.0 - fz) * u(j, i) + fz * u(j, i + 1))
            + fy * ((1.0 - fz) * u(j + 1, i) + fz * u(j + 1, i + 1))
    }

    /// The volume flow rate of phase `k` through the section, Σ u A over its cells [m³/s].
    pub fn flow_rate_m3_s(&self, k: u8) -> f64 {
        let area = self.cell_m * self.cell_m;
        self.u_m_s
            .iter()
            .zip(&self.phase)
            .filter(|(_, p)| **p == Some(k))
            .map(|(u, _)| u * area)
            .sum()
    }

    /// The largest u of phase `k` [m/s].
    pub fn max_velocity_m_s(&self, k: u8) -> f64 {
        self.u_m_s
            .iter()
            .zip(&self.phase)
            .filter(|(_, p)| **p == Some(k))
            .map(|(u, _)| *u)
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 5e-4;

    fn one_fluid(interface_height_m: f64) -> LayeredPipe {
        LayeredPipe {
            radius_m: R,
            interface_height_m,
            mu_pa_s: [1e-3, 1e-3],
            force_n_m3: [0.2, 0.2],
        }
    }

    /// Largest |u − u_HP| over the cells, relative to u_HP's peak G R²/(4μ).
    fn hagen_poiseuille_error(flow: &SectionFlow) -> f64 {
        let peak = 0.2 * R * R / 4e-3;
        let n = flow.cells;
        let mut worst = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                if flow.phase[j * n + i].is_none() {
                    continue;
                }
                let (y, z) = [j, i].map(|k| -R + (k as f64 + 0.5) * flow.cell_m).into();
                let exact = 0.2 / 4e-3 * (R * R - y * y - z * z);
                worst = worst.max((flow.u_m_s[j * n + i] - exact).abs() / peak);
            }
        }
        worst
    }

    #[test]
    fn equal_fluids_give_hagen_poiseuille_to_second_order() {
        let coarse = hagen_poiseuille_error(&one_fluid(R).solve(40));
        let fine = hagen_poiseuille_error(&one_fluid(R).solve(80));
        let finer = hagen_poiseuille_error(&one_fluid(R).solve(160));
        assert!(finer < 2e-4, "{coarse} {fine} {finer}");
        assert!(
            coarse / fine > 2.5 && fine / finer > 2.5,
            "{coarse} {fine} {finer}"
        );
        // The flow rate π G R⁴/(8μ), wherever the (virtual) interface is put.
        for h in [0.6 * R, R] {
            let q = one_fluid(h).solve(160);
            let total = q.flow_rate_m3_s(0) + q.flow_rate_m3_s(1);
            let exact = std::f64::consts::PI * 0.2 * R.powi(4) / 8e-3;
            assert!(
                (total / exact - 1.0).abs() < 5e-3,
                "h = {h}: {total} vs {exact}"
            );
        }
    }

    #[test]
    fn two_layers_converge_and_keep_the_interface_conditions() {
        let case = LayeredPipe {
            radius_m: R,
            interface_height_m: 0.6 * R,
            mu_pa_s: [1e-3, 1e-6],
            force_n_m3: [9.8, 9.8e-3],
        };
        let rates = [50, 100, 200, 400].map(|n| {
            let s = case.solve(n);
            [s.flow_rate_m3_s(0), s.flow_rate_m3_s(1)]
        });
        for k in 0..2 {
            let d1 = (rates[1][k] - rates[0][k]).abs();
            let d2 = (rates[2][k] - rates[1][k]).abs();
            let d3 = (rates[3][k] - rates[2][k]).abs();
            assert!(d2 < 0.6 * d1 && d3 < 0.6 * d2, "phase {k}: {d1} {d2} {d3}");
            assert!(
                d3 < 2e-3 * rates[3][k].abs(),
                "phase {k}: {d3} of {}",
                rates[3][k]
            );
        }
        // Continuity of u and of the stress across the interface, on the finest grid, down the
        // vertical diameter: each side's quadratic through its three nearest centres
        // (0.5, 1.5, 2.5 cells from the face) extrapolated to the face.
        let s = case.solve(400);
        let n = s.cells;
        let b = (case.interface_height_m / s.cell_m).round() as usize;
        let i = n / 2;
        let u = |j: usize| s.u_m_s[j * n + i];
        let (below, above) = ([u(b - 1), u(b - 2), u(b - 3)], [u(b), u(b + 1), u(b + 2)]);
        let value = |v: [f64; 3]| (15.0 * v[0] - 10.0 * v[1] + 3.0 * v[2]) / 8.0;
        let slope = |v: [f64; 3]| (2.0 * v[0] - 3.0 * v[1] + v[2]) / s.cell_m;
        let (stress_below, stress_above) = (1e-3 * slope(below), -1e-6 * slope(above));
        assert!(
            (stress_below / stress_above - 1.0).abs() < 0.02,
            "stress {stress_below} below, {stress_above} above"
        );
        let jump = (value(below) - value(above)).abs() / s.max_velocity_m_s(1);
        assert!(jump < 1e-3, "u jumps by {jump} of the light phase's peak");
    }
}
