//! Wendland C2 smoothing kernel in 2D and 3D (method.md A).
//!
//! With `q = r/h` and support radius `2h`:
//!
//! ```text
//! W(r, h)  = α_d (1 − q/2)^4 (2q + 1)            0 ≤ q ≤ 2, 0 beyond
//! α_2 = 7 / (4π h²),  α_3 = 21 / (16π h³)
//! dW/dr    = (α_d / h) (−5q) (1 − q/2)^3
//! F(r)     = (1/r) dW/dr = −5 α_d / h² · (1 − q/2)^3
//! ∇_i W_ij = F(r_ij) · r_ij
//! ```
//!
//! The gradient factor `F` has no division by `r`, is finite at `r = 0` and is exactly zero at
//! and beyond the support once `1 − q/2` is clamped at zero: padded neighbour lanes (which
//! point at the particle itself, `r_ij = 0`) contribute nothing to any gradient sum, and no
//! branch is needed for the support cut-off. Each function is generic over
//! [`crate::simd::Real`], so the scalar reference and the lane version are one formula;
//! `tests` compare them lane by lane.

use crate::simd::Real;
use std::f64::consts::PI;

/// Wendland C2 kernel for a fixed smoothing length and dimension.
///
/// ```
/// use pipesph::kernels::WendlandC2;
/// let k = WendlandC2::new(1.0, 2);
/// assert_eq!(k.w(2.0f32), 0.0); // compact support 2h
/// assert!(k.grad_factor(0.5f32) < 0.0); // ∇W points from i towards j
/// ```
#[derive(Clone, Copy, Debug)]
pub struct WendlandC2 {
    /// Smoothing length h [m].
    pub h_m: f64,
    /// Spatial dimension (2 or 3).
    pub dimension: usize,
    alpha: f32,
    half_inv_h: f32,
    neg5_alpha_inv_h2: f32,
}

impl WendlandC2 {
    /// Ratio of the support radius to the smoothing length.
    pub const SUPPORT_OVER_H: f64 = 2.0;

    /// Kernel with smoothing length `h_m` in `dimension` (2 or 3) dimensions.
    pub fn new(h_m: f64, dimension: usize) -> Self {
        let alpha = Self::normalisation(h_m, dimension);
        Self {
            h_m,
            dimension,
            alpha: alpha as f32,
            half_inv_h: (0.5 / h_m) as f32,
            neg5_alpha_inv_h2: (-5.0 * alpha / (h_m * h_m)) as f32,
        }
    }

    /// The normalisation α_d [m^-d].
    pub fn normalisation(h_m: f64, dimension: usize) -> f64 {
        match dimension {
            2 => 7.0 / (4.0 * PI * h_m * h_m),
            _ => 21.0 / (16.0 * PI * h_m * h_m * h_m),
        }
    }

    /// Support radius 2h [m].
    pub fn support_m(&self) -> f64 {
        Self::SUPPORT_OVER_H * self.h_m
    }

    /// W(r) [m^-d]; `T` is `f32` (scalar reference) or a SIMD lane.
    #[inline(always)]
    pub fn w<T: Real>(&self, r: T) -> T {
        let t = (T::splat(1.0) - r * T::splat(self.half_inv_h)).maximum(T::splat(0.0));
        let q = T::splat(2.0) * r * T::splat(self.half_inv_h);
        let t2 = t * t;
        T::splat(self.alpha) * t2 * t2 * (T::splat(2.0) * q + T::splat(1.0))
    }

    /// Σ_j W(|r_j|) Δx^D over a square (2D) or cubic (3D) lattice of spacing `dx_m`, the
    /// point itself included: the kernel-sum C of a particle in an undisturbed fluid
    /// (slightly above 1, method.md D.7).
    pub fn lattice_sum(&self, dx_m: f64) -> f64 {
        let reach = (self.support_m() / dx_m).ceil() as i64;
        let range = || -reach..=reach;
        let offsets: Vec<[i64; 3]> = if self.dimension == 2 {
            range()
                .flat_map(|i| range().map(move |j| [i, j, 0]))
                .collect()
        } else {
            range()
                .flat_map(|i| range().flat_map(move |j| range().map(move |k| [i, j, k])))
                .collect()
        };
        let volume = dx_m.powi(self.dimension as i32);
        offsets
            .iter()
            .map(|o| {
                let r = dx_m * o.iter().map(|&c| (c * c) as f64).sum::<f64>().sqrt();
                f64::from(self.w(r as f32)) * volume
            })
            .sum()
    }

    /// dW/dr [m^-(d+1)].
    #[inline(always)]
    pub fn dw_dr<T: Real>(&self, r: T) -> T {
        r * self.grad_factor(r)
    }

    /// F(r) = (1/r) dW/dr [m^-(d+2)], so that ∇_i W_ij = F r_ij.
    #[inline(always)]
    pub fn grad_factor<T: Real>(&self, r: T) -> T {
        let t = (T::splat(1.0) - r * T::splat(self.half_inv_h)).maximum(T::splat(0.0));
        T::splat(self.neg5_alpha_inv_h2) * t * t * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{lane, LANES};

    /// Smallest eigenvalue over wave vectors k ∈ [0, π/Δx]² of the dynamical matrix of a 2D
    /// square lattice (Δx = 1) under the pair potential W, D(k) = Σ_j (1 − cos k·r_j) ∇∇W(r_j),
    /// with ∇∇W = F I + (F'/r) r ⊗ r (F from [`WendlandC2::grad_factor`], F' analytic).
    fn square_lattice_min_stiffness(h_over_dx: f64) -> f64 {
        let k = WendlandC2::new(h_over_dx, 2);
        let alpha = WendlandC2::normalisation(h_over_dx, 2);
        let reach = (2.0 * h_over_dx).ceil() as i32;
        let steps = 64;
        let mut min = f64::INFINITY;
        for (ix, iy) in (0..=steps).flat_map(|a| (0..=steps).map(move |b| (a, b))) {
            let (kx, ky) = (PI * ix as f64 / steps as f64, PI * iy as f64 / steps as f64);
            let mut d = [[0.0f64; 2]; 2];
            for (x, y) in (-reach..=reach).flat_map(|a| (-reach..=reach).map(move |b| (a, b))) {
                let (x, y) = (x as f64, y as f64);
                let r = (x * x + y * y).sqrt();
                if r == 0.0 || r >= 2.0 * h_over_dx {
                    continue;
                }
                let t = 1.0 - r / (2.0 * h_over_dx);
                let f = k.grad_factor(r as f32) as f64;
                let df_dr = 7.5 * alpha / h_over_dx.powi(3) * t * t;
                let weight = 1.0 - (kx * x + ky * y).cos();
                let e = [x, y];
                for a in 0..2 {
                    for b in 0..2 {
                        let identity = if a == b { f } else { 0.0 };
                        d[a][b] += weight * (identity + df_dr / r * e[a] * e[b]);
                    }
                }
            }
            let (tr, det) = (d[0][0] + d[1][1], d[0][0] * d[1][1] - d[0][1] * d[1][0]);
            min = min.min(0.5 * tr - (0.25 * tr * tr - det).max(0.0).sqrt());
        }
        min
    }

    #[test]
    fn lattice_sum_tends_to_one_as_the_kernel_widens() {
        // The kernel integrates to 1; a lattice sum is a quadrature of that integral, whose
        // error falls as h/Δx grows.
        for dim in [2, 3] {
            let err = |ratio: f64| (WendlandC2::new(ratio, dim).lattice_sum(1.0) - 1.0).abs();
            assert!(err(1.5) < 0.02, "{dim}D at 1.5: {}", err(1.5));
            assert!(err(3.0) < err(1.3), "{dim}D: {} vs {}", err(3.0), err(1.3));
        }
        // At h/Δx = 1.5, against the same sum evaluated independently in f64.
        for (dim, want) in [(2, 1.005_142_3), (3, 1.003_141_1)] {
            let got = WendlandC2::new(1.5, dim).lattice_sum(1.0);
            assert!((got - want).abs() < 1e-5, "{dim}D: {got} against {want}");
        }
    }

    #[test]
    fn square_lattice_shear_is_unstable_at_1_5_and_not_at_2() {
        // At uniform p the sum-form pressure force is that of the potential p V W (∇W = F r):
        // the square lattice is stable only where D(k) ≥ 0 for every k. At h/Δx = 1.5 a shear
        // mode (x displacements varying along y, k ≈ 0.44 π/Δx) has negative stiffness, which
        // is what made the hydrostatic tank's bottom rows slide (cases/hydrostatic_two_layer.toml).
        let at_1_5 = square_lattice_min_stiffness(1.5);
        let at_2 = square_lattice_min_stiffness(2.0);
        assert!(at_1_5 < -1e-3, "{at_1_5}");
        assert!(at_2 > -1e-6, "{at_2}");
    }

    /// Shear stress the Morris viscous term carries across a lattice plane of a 2D square
    /// lattice (Δx = 1) in a uniform shear u_x = S y, over the continuum μ S: pairs i below and
    /// j above the plane, per unit length, 2 Σ (−F(r_ij)) (y_j − y_i) (method.md B.2's F).
    fn square_lattice_shear_stress_factor(h_over_dx: f64) -> f64 {
        let k = WendlandC2::new(h_over_dx, 2);
        let reach = (2.0 * h_over_dx).ceil() as i32 + 1;
        let mut sum = 0.0;
        for below in 0..reach {
            for above in 0..reach {
                let dy = (above + below + 1) as f64;
                for x in -reach..=reach {
                    let r = (x as f64).hypot(dy);
                    sum -= k.grad_factor(r as f32) as f64 * dy;
                }
            }
        }
        2.0 * sum
    }

    #[test]
    fn square_lattice_carries_slightly_less_shear_stress_than_the_continuum() {
        // The steady co-current and Poiseuille errors at h/Δx = 1.5: a film of given stress
        // shears 0.26 % too fast (docs/validation.md, co-current). Wide kernels tend to the continuum.
        let wide = square_lattice_shear_stress_factor(6.0);
        assert!((wide - 1.0).abs() < 1e-5, "{wide}");
        let at_1_5 = square_lattice_shear_stress_factor(1.5);
        assert!((at_1_5 - 0.9974).abs() < 1e-4, "{at_1_5}");
        let at_2 = square_lattice_shear_stress_factor(2.0);
        assert!((at_2 - 0.9992).abs() < 1e-4, "{at_2}");
        assert!((square_lattice_shear_stress_factor(1.3) - 0.9739).abs() < 1e-4);
    }

    /// ∫ W dV over a fine midpoint quadrature of the support.
    fn integral(k: &WendlandC2) -> f64 {
        let n = 400;
        let s = k.support_m();
        let d = 2.0 * s / n as f64;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = -s + (i as f64 + 0.5) * d;
                let y = -s + (j as f64 + 0.5) * d;
                if k.dimension == 2 {
                    sum += k.w((x * x + y * y).sqrt() as f32) as f64 * d * d;
                } else {
                    for l in 0..n / 4 {
                        let dz = 4.0 * d;
                        let z = -s + (l as f64 + 0.5) * dz;
                        sum += k.w((x * x + y * y + z * z).sqrt() as f32) as f64 * d * d * dz;
                    }
                }
            }
        }
        sum
    }

    #[test]
    fn integrates_to_one_in_2d_and_3d() {
        let k2 = WendlandC2::new(1.3e-3, 2);
        assert!(
            (integral(&k2) - 1.0).abs() < 1e-4,
            "2D integral {}",
            integral(&k2)
        );
        let k3 = WendlandC2::new(1.3e-3, 3);
        assert!(
            (integral(&k3) - 1.0).abs() < 2e-3,
            "3D integral {}",
            integral(&k3)
        );
    }

    #[test]
    fn compact_support_is_exact() {
        for dim in [2, 3] {
            let k = WendlandC2::new(0.01, dim);
            let s = k.support_m() as f32;
            assert_eq!(k.w(s), 0.0);
            assert_eq!(k.grad_factor(s), 0.0);
            assert_eq!(k.w(s * 1.0001), 0.0);
            assert_eq!(k.grad_factor(s * 1.5), 0.0);
            assert!(k.w(s * 0.9999) > 0.0);
            assert!(k.grad_factor(s * 0.9999) < 0.0);
            assert!(k.grad_factor(0.0f32).is_finite());
            assert_eq!(k.dw_dr(0.0f32), 0.0);
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        for dim in [2, 3] {
            let h = 1.0;
            let k = WendlandC2::new(h, dim);
            for i in 1..40 {
                let r = 0.05 * i as f64;
                let e = 1e-3;
                let fd = (k.w((r + e) as f32) as f64 - k.w((r - e) as f32) as f64) / (2.0 * e);
                let exact = k.dw_dr(r as f32) as f64;
                let scale = k.dw_dr(0.8f32).abs() as f64;
                assert!(
                    (fd - exact).abs() < 2e-3 * scale,
                    "dim {dim} r {r}: fd {fd} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn lanes_match_scalar() {
        for dim in [2, 3] {
            let k = WendlandC2::new(0.013, dim);
            let mut seed = 0x2545_f491_u32;
            for _ in 0..200 {
                let mut r = [0.0f32; LANES];
                for v in r.iter_mut() {
                    seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    *v = (seed >> 8) as f32 / (1u32 << 24) as f32 * 0.03;
                }
                let w = k.w(lane(r)).to_array();
                let f = k.grad_factor(lane(r)).to_array();
                for l in 0..LANES {
                    let ws = k.w(r[l]);
                    let fs = k.grad_factor(r[l]);
                    assert!(
                        (w[l] - ws).abs() <= 1e-6 * ws.abs().max(1.0),
                        "{} {}",
                        w[l],
                        ws
                    );
                    assert!((f[l] - fs).abs() <= 1e-5 * fs.abs().max(1e-3));
                }
            }
        }
    }
}
