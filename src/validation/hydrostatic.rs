//! Two layers at rest under gravity (method.md I.3): a closed box of height H, the heavy phase
//! (ρ_1) below the interface at H_1, the light phase (ρ_2) above, gravity −g ŷ.
//!
//! ```text
//! H_1 ≤ y ≤ H :  p(y) = p_top + ρ_2 g (H − y)
//! 0 ≤ y ≤ H_1 :  p(y) = p_top + ρ_2 g (H − H_1) + ρ_1 g (H_1 − y)
//! ```
//!
//! The pressure is gauge relative to the top wall: in a closed weakly-compressible box p_top
//! is not prescribed (a volume change of 10⁻⁵ in a light phase of equal stiffness ρ c² shifts
//! its pressure by 1 % of ρ_1 g H_1), so p_top is fitted at each snapshot as the mean over the
//! light particles of `p − ρ_2 g (H − y)`. The same errors with p_top held at its value at
//! t = 0 are reported beside (a drifting level is a real change of the state, which the fit
//! hides). Metrics, against ρ_1 g H_1 unless said:
//!
//! * `pressure_profile`: the largest error of the x-averaged pressure in bins of height Δx;
//! * `light_pressure_profile`: the same over the light phase's particles alone, against its
//!   own scale ρ_2 g (H − H_1) (the light phase's weight is 10⁻³ of the water's at 1:1000:
//!   against ρ_1 g H_1 its error would be invisible);
//! * `pressure_particle_max`: the largest error of any one particle;
//! * `interface_flatness`: the spread over x-columns of the interface height (midway between
//!   a column's top heavy and bottom light particle), in Δx;
//! * `mixed_particles`: heavy particles more than Δx/2 above the mean interface plus light
//!   particles more than Δx/2 below it.

use crate::particles::{Kind, Particles};

/// Largest pressure error, as a fraction of ρ_1 g H_1 (the issue's 1 %).
pub const PRESSURE_TOLERANCE: f64 = 0.01;
/// Largest interface height spread over x, in Δx (flat within Δx/2).
pub const FLATNESS_TOLERANCE_DX: f64 = 0.5;

/// The reference state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hydrostatic {
    /// Heavy phase index.
    pub heavy: u8,
    /// Light phase index.
    pub light: u8,
    /// ρ_1 [kg/m^3].
    pub rho_heavy_kg_m3: f64,
    /// ρ_2 [kg/m^3].
    pub rho_light_kg_m3: f64,
    /// g [m/s²] (magnitude, along −y).
    pub g_m_s2: f64,
    /// Lower wall y [m].
    pub y0_m: f64,
    /// Box height H [m].
    pub height_m: f64,
    /// Interface height H_1 above the lower wall [m].
    pub interface_height_m: f64,
}

/// Measured departures from the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticErrors {
    /// Largest binned pressure error / (ρ_1 g H_1).
    pub pressure_profile: f64,
    /// Largest binned pressure error of the light phase / (ρ_2 g (H − H_1)).
    pub light_pressure_profile: f64,
    /// Largest particle pressure error / (ρ_1 g H_1).
    pub pressure_particle_max: f64,
    /// Interface height spread over x-columns / Δx.
    pub interface_flatness_dx: f64,
    /// Particles on the wrong side of the interface.
    pub mixed_particles: usize,
    /// Measured p_top [Pa].
    pub p_top_pa: f64,
}

impl Hydrostatic {
    /// Gauge pressure p − p_top at height `y` [Pa].
    pub fn gauge_pa(&self, y: f64) -> f64 {
        let (h, h1) = (self.height_m, self.interface_height_m);
        let z = y - self.y0_m;
        if z >= h1 {
            self.rho_light_kg_m3 * self.g_m_s2 * (h - z)
        } else {
            self.rho_light_kg_m3 * self.g_m_s2 * (h - h1)
                + self.rho_heavy_kg_m3 * self.g_m_s2 * (h1 - z)
        }
    }

    /// Pressure scale ρ_1 g H_1 [Pa].
    pub fn scale_pa(&self) -> f64 {
        self.rho_heavy_kg_m3 * self.g_m_s2 * self.interface_height_m
    }

    /// The light phase's own pressure scale ρ_2 g (H − H_1) [Pa].
    pub fn light_scale_pa(&self) -> f64 {
        self.rho_light_kg_m3 * self.g_m_s2 * (self.height_m - self.interface_height_m)
    }

    /// Errors of the current state (lattice spacing `dx_m`) against the reference with the
    /// level p_top = `level_pa`, or fitted to the light particles when `None`.
    pub fn errors<const D: usize>(
        &self,
        p: &Particles<D>,
        dx_m: f64,
        level_pa: Option<f64>,
    ) -> HydrostaticErrors {
        let fluid = |i: usize| p.kind[i] == Kind::Fluid as u8;
        let (mut top_sum, mut top_n) = (0.0, 0usize);
        for i in (0..p.len()).filter(|&i| fluid(i) && p.phase[i] == self.light) {
            top_sum += p.p_pa[i] as f64 - self.gauge_pa(p.pos_m[1][i]);
            top_n += 1;
        }
        let p_top = level_pa.unwrap_or(if top_n > 0 {
            top_sum / top_n as f64
        } else {
            0.0
        });
        let bins = (self.height_m / dx_m).round().max(1.0) as usize;
        let mut acc = vec![(0.0f64, 0usize); bins];
        let mut light_acc = vec![(0.0f64, 0usize); bins];
        let mut particle_max = 0.0f64;
        // Columns in x: top heavy y and bottom light y.
        let x0 = (0..p.len())
            .filter(|&i| fluid(i))
            .map(|i| p.pos_m[0][i])
            .fold(f64::INFINITY, f64::min);
        let mut columns: Vec<(f64, f64)> = Vec::new();
        for i in (0..p.len()).filter(|&i| fluid(i)) {
            let y = p.pos_m[1][i];
            let e = p.p_pa[i] as f64 - p_top - self.gauge_pa(y);
            particle_max = particle_max.max(e.abs());
            let b = ((y - self.y0_m) / dx_m)
                .floor()
                .clamp(0.0, (bins - 1) as f64) as usize;
            acc[b].0 += e;
            acc[b].1 += 1;
            if p.phase[i] == self.light {
                light_acc[b].0 += e;
                light_acc[b].1 += 1;
            }
            let c = ((p.pos_m[0][i] - x0) / dx_m).round() as usize;
            if columns.len() <= c {
                columns.resize(c + 1, (f64::NEG_INFINITY, f64::INFINITY));
            }
            if p.phase[i] == self.heavy {
                columns[c].0 = columns[c].0.max(y);
            } else if p.phase[i] == self.light {
                columns[c].1 = columns[c].1.min(y);
            }
        }
        let largest_mean = |acc: &[(f64, usize)]| {
            acc.iter()
                .filter(|a| a.1 > 0)
                .map(|a| (a.0 / a.1 as f64).abs())
                .fold(0.0, f64::max)
        };
        let profile = largest_mean(&acc);
        let heights: Vec<f64> = columns
            .iter()
            .filter(|c| c.0.is_finite() && c.1.is_finite())
            .map(|c| 0.5 * (c.0 + c.1))
            .collect();
        let (lo, hi) = heights
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            });
        let mean = heights.iter().sum::<f64>() / heights.len().max(1) as f64;
        let mixed = (0..p.len())
            .filter(|&i| fluid(i))
            .filter(|&i| {
                let y = p.pos_m[1][i];
                (p.phase[i] == self.heavy && y > mean + 0.5 * dx_m)
                    || (p.phase[i] == self.light && y < mean - 0.5 * dx_m)
            })
            .count();
        let scale = self.scale_pa();
        HydrostaticErrors {
            pressure_profile: profile / scale,
            light_pressure_profile: largest_mean(&light_acc) / self.light_scale_pa(),
            pressure_particle_max: particle_max / scale,
            interface_flatness_dx: if heights.is_empty() {
                f64::INFINITY
            } else {
                (hi - lo) / dx_m
            },
            mixed_particles: mixed,
            p_top_pa: p_top,
        }
    }
}
