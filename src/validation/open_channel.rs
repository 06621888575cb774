//! Metrics of a channel with open boundaries, observed after every step: the time series of
//! `series.h5` and the checks of `validation.kind = "inflow_outflow"`.
//!
//! * **Profile at the outflow threshold**: the outflow state (per-row means within Δx of
//!   x_o0) averaged over the steady window, against the reference: developed Poiseuille
//!   flow 6 U_b η(1 − η) with U_b = ṁ_in/(ρ̄ A) (the mass flux into the fluid region carried
//!   at the threshold's mean density through the section A; mass conservation of a weakly
//!   compressible fluid), or the stacked two-layer solution of method.md I.1 per phase, each
//!   phase against its own analytic values.
//! * **Mass balance** of the fluid region [x_b1, x_o0], the part no boundary treatment touches:
//!   mass crossing the buffer threshold against mass crossing the outflow threshold, per
//!   phase, averaged over the last flow-through time T = L/U_in before the end (or the whole
//!   steady window if shorter). The mass the inflow hands to the buffer is in the series too.
//! * **Particle count**: the largest |N(t)/N(t_s) − 1| of the non-wall particles over the
//!   steady window (t_s its start), which for the developed channel must span at least ten
//!   flow-through times; the drift from the initial count, start-up included, is reported too.
//! * **Wall crossings**: fluid-like particles found beyond a wall surface (y outside the
//!   channel) at any step.
//! * **Interface height** (stacked): the first phase's layer thickness at the threshold,
//!   Σ α_1 Δy, against the reference.
//! * **Ablation metrics**: the RMS pressure fluctuation in the inflow zone, the buffer and
//!   the first channel height of fluid (at every step of the steady window, the deviation of
//!   each particle's pressure from the mean of its Eulerian cell of 2Δx at that step: the
//!   particle-scale noise, not the slow drift of the level or the mean gradient), and the largest
//!   |u|/U_in of an outflow particle over the run.
//! * **Turbulent channel** (`profile = "turbulent_channel"`, [`super::turbulent_channel`]):
//!   the steady profile against the power law and the log law, U_c/U_b and the mean pressure
//!   gradient against Dean's correlations, reported as ratios (no profile check, no
//!   flow-through requirement; the mass balance, count and wall checks stay). The gradient is
//!   measured at every step of the steady window: the least-squares slope of the mean
//!   pressure of the fluid particles in x bins of [`GRADIENT_BIN_DX`] spacings over the fluid
//!   region [x_b1, x_o0), averaged over the steps.

use super::co_current::CoCurrent;
use super::turbulent_channel::{self, TurbulenceReference};
use super::turbulent_pipe::{self, TurbulentPipeReference};
use super::ValidationEntry;
use crate::boundaries::open::{section_point, BoundaryTotals, Layout, OpenBoundary, OpenState};
use crate::boundaries::profile::CrossSection;
use crate::particles::{Kind, Particles, KIND_COUNT};

/// Tolerance on the relative L2 error of the developed profile (issue #4).
pub const PROFILE_TOLERANCE: f64 = 0.02;
/// Tolerance on each phase's profile error in the stacked two-phase channel.
pub const STACKED_PROFILE_TOLERANCE: f64 = 0.03;
/// Tolerance on |ṁ_out/ṁ_in − 1| (single phase).
pub const MASS_BALANCE_TOLERANCE: f64 = 0.005;
/// Tolerance on |ṁ_out/ṁ_in − 1| per phase (two phases).
pub const PHASE_MASS_BALANCE_TOLERANCE: f64 = 0.01;
/// Tolerance on the particle-count drift.
pub const COUNT_TOLERANCE: f64 = 0.01;
/// Tolerance on the interface height at the threshold, in spacings.
pub const INTERFACE_TOLERANCE_DX: f64 = 0.5;
/// Flow-through times a run must cover for the particle-count check to count as done.
pub const MIN_FLOW_THROUGHS: f64 = 10.0;
/// Flow-through times the developing pipe must cover (issue 31: the count over five).
pub const MIN_FLOW_THROUGHS_PIPE: f64 = 5.0;
/// Tolerance on the relative L2 error of a pipe's centreline velocity along x against the
/// developing-flow reference.
pub const CENTRELINE_TOLERANCE: f64 = 0.03;
/// Tolerance on the relative difference of the length to 95 % of the developed centreline
/// velocity against the reference's.
pub const ENTRANCE_LENGTH_TOLERANCE: f64 = 0.1;
/// Fraction of the developed centreline velocity 2U whose entrance length is checked.
const ENTRANCE_FRACTION: f64 = 0.95;
/// Radius of the disc about a pipe's axis whose mean velocity is the centreline's, in
/// spacings (the reference is averaged over the same disc).
const CENTRELINE_DISC_DX: f64 = 1.0;
/// Width of the x bins of a pipe's centreline velocity, in spacings.
const CENTRELINE_BIN_DX: f64 = 2.0;
/// Radial intervals of the developing-flow reference's march.
const DEVELOPING_REFERENCE_NODES: usize = 200;
/// Points of the section quadrature of the inflow's bulk velocity (rows across a channel,
/// radii and angles over a circle).
const BULK_SAMPLES: usize = 400;
/// Samples of the cumulative mass record per flow-through time.
const RECORD_PER_FLOW_THROUGH: f64 = 500.0;
/// Edge of the Eulerian cells of the pressure-fluctuation metric, in spacings.
const PRESSURE_CELL_DX: f64 = 2.0;
/// Width of the x bins of the turbulent channel's pressure-gradient fit, in spacings.
pub const GRADIENT_BIN_DX: f64 = 4.0;

/// Expected profile at the threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    /// Developed plane Poiseuille flow carrying the inflow's mass flux.
    Poiseuille,
    /// Stacked layers (method.md I.1).
    Stacked(CoCurrent),
    /// A turbulent channel or pipe (by the boundary's section), reported against its
    /// correlations (method.md J.2, J.3, J.5).
    Turbulent {
        /// Power-law exponent n (None: from Dean's C_f).
        exponent: Option<f64>,
        /// ν of the correlations [m²/s].
        kinematic_viscosity_m2_s: f64,
    },
}

/// The steady window's mean flow that the turbulent references compare (method.md J.2, J.5):
/// U_b from the mass flux into the fluid region at the threshold's mean density, that density
/// (τ_w's), ν of the first phase, the measured mean dp/dx and its steps.
struct TurbulentMeanFlow {
    exponent: Option<f64>,
    kinematic_viscosity_m2_s: f64,
    bulk_velocity_m_s: f64,
    density_kg_m3: f64,
    gradient_pa_m: Option<f64>,
    gradient_steps: usize,
}

/// The developing pipe against its reference (method.md I.5), x from the buffer threshold.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DevelopingPipeReport {
    /// U_b D/ν.
    pub reynolds: f64,
    /// U_b of the steady mass flux [m/s].
    pub bulk_velocity_m_s: f64,
    /// Relative L2 of the radially binned profile at the outflow threshold against 2 U_b
    /// (1 − r²/R²).
    pub profile_error: f64,
    /// Relative L2 of the centreline velocity along x against the reference.
    pub centreline_error: f64,
    /// Length to 95 % of the developed centreline (disc) velocity, measured [m].
    pub entrance_length_measured_m: Option<f64>,
    /// The same from the reference [m].
    pub entrance_length_reference_m: Option<f64>,
    /// The reference's length to 99 % of 2 U_b on the axis [m].
    pub entrance_length_99_reference_m: Option<f64>,
    /// Durst et al.'s 99 % entrance length [m].
    pub entrance_length_99_durst_m: f64,
    /// (x − x_b1, centreline disc mean) measured [m, m/s].
    pub centreline_m_s: Vec<(f64, f64)>,
    /// The reference's, on a fine grid [m, m/s].
    pub reference_centreline_m_s: Vec<(f64, f64)>,
}

impl DevelopingPipeReport {
    /// Its checks.
    pub fn entries(&self) -> Vec<ValidationEntry> {
        let length = match (
            self.entrance_length_measured_m,
            self.entrance_length_reference_m,
        ) {
            (Some(m), Some(r)) => (m / r - 1.0).abs(),
            _ => f64::INFINITY,
        };
        vec![
            ValidationEntry::within(
                "open_pipe_profile".to_string(),
                "relative_l2_radial_profile_at_outflow_threshold",
                self.profile_error,
                PROFILE_TOLERANCE,
            ),
            ValidationEntry::within(
                "open_pipe_centreline".to_string(),
                "relative_l2_centreline_velocity_along_x",
                self.centreline_error,
                CENTRELINE_TOLERANCE,
            ),
            ValidationEntry::within(
                "open_pipe_entrance_length".to_string(),
                "relative_difference_of_length_to_95_percent_of_developed_centreline",
                length,
                ENTRANCE_LENGTH_TOLERANCE,
            ),
        ]
    }
}

/// Cumulative crossings at one time.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct MassRecord {
    time_s: f64,
    mass_in_kg: Vec<f64>,
    mass_out_kg: Vec<f64>,
}

/// Running sums of the outflow profile.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct ProfileSums {
    y: Vec<f64>,
    u: Vec<f64>,
    rho: Vec<f64>,
    alpha0: Vec<f64>,
    samples: Vec<f64>,
    /// Σ r² of the sampled particles per bin in a pipe (r from its axis; empty in a
    /// channel): the bin's own mean of a radial profile (absent from older checkpoints).
    #[serde(default)]
    r2: Vec<f64>,
}

impl ProfileSums {
    /// Mean density over the sampled rows, weighted by their samples [kg/m³].
    fn mean_density_kg_m3(&self) -> f64 {
        self.rho.iter().sum::<f64>() / self.samples.iter().sum::<f64>().max(1.0)
    }

    /// (mean height, mean u_x) of the sampled rows, by increasing height.
    fn rows(&self) -> Vec<(f64, f64)> {
        (0..self.u.len())
            .filter(|&k| self.samples[k] > 0.0)
            .map(|k| (self.y[k] / self.samples[k], self.u[k] / self.samples[k]))
            .collect()
    }

    /// Relative L2 of a pipe's bin means of u against Hagen–Poiseuille 2 U_b (1 − r²/R²)
    /// averaged over each bin's own particles, 2 U_b (1 − <r²>/R²) (needs `r2`).
    fn hagen_poiseuille_error(&self, bulk_m_s: f64, radius_m: f64) -> f64 {
        super::relative_l2_of(
            (0..self.u.len())
                .filter(|&k| self.samples[k] > 0.0)
                .map(|k| {
                    let mean_r2 = self.r2[k] / self.samples[k];
                    (
                        self.u[k] / self.samples[k],
                        2.0 * bulk_m_s * (1.0 - mean_r2 / radius_m.powi(2)),
                    )
                }),
        )
    }

    /// Adds one step's profile `o` and, in a pipe, the Σ r² of its bins' particles.
    fn add(&mut self, o: &crate::boundaries::open::OutflowProfile, r2_m2: &[f64]) {
        let n = o.y_m.len();
        if self.u.len() != n {
            *self = ProfileSums {
                y: vec![0.0; n],
                u: vec![0.0; n],
                rho: vec![0.0; n],
                alpha0: vec![0.0; n],
                samples: vec![0.0; n],
                r2: Vec::new(),
            };
        }
        if r2_m2.len() == n {
            self.r2.resize(n, 0.0);
            for (sum, step) in self.r2.iter_mut().zip(r2_m2) {
                *sum += step;
            }
        }
        for b in 0..n {
            let c = o.samples[b] as f64;
            if c > 0.0 {
                self.y[b] += o.y_mean_m[b] * c;
                self.u[b] += o.u_m_s[b] * c;
                self.rho[b] += o.rho_kg_m3[b] * c;
                self.alpha0[b] += o.alpha[b].first().copied().unwrap_or(0.0) * c;
                self.samples[b] += c;
            }
        }
    }
}

/// Sums over the steady window of a pipe's velocity: the outflow state's rings of Δx at the
/// threshold ([`OpenState::outflow_radial`]), and x bins of [`CENTRELINE_BIN_DX`] spacings
/// from the inflow threshold to the outflow threshold near the axis (r <
/// [`CENTRELINE_DISC_DX`] Δx).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct PipeSums {
    #[serde(default)]
    rings: ProfileSums,
    axial_x: Vec<f64>,
    axial_u: Vec<f64>,
    axial_n: Vec<f64>,
}

impl PipeSums {
    /// Adds particle `i` at (x, r) with axial velocity u, in the pipe of `boundary`.
    fn add(&mut self, b: &OpenBoundary, kind: Kind, x: f64, r: f64, u: f64) {
        let CrossSection::Circle { .. } = b.section else {
            return;
        };
        let l = &b.layout;
        let dx = b.dx_m;
        let bin = |v: f64, width: f64, n: usize| {
            let k = (v / width).floor();
            (k >= 0.0 && k < n as f64).then_some(k as usize)
        };
        let grow = |v: &mut Vec<f64>, n: usize| {
            if v.len() != n {
                *v = vec![0.0; n];
            }
        };
        let width = CENTRELINE_BIN_DX * dx;
        let axial = ((l.x_o0_m - l.x_in1_m) / width).ceil().max(1.0) as usize;
        if matches!(kind, Kind::Buffer | Kind::Fluid) && r < CENTRELINE_DISC_DX * dx {
            if let Some(k) = bin(x - l.x_in1_m, width, axial) {
                for v in [&mut self.axial_x, &mut self.axial_u, &mut self.axial_n] {
                    grow(v, axial);
                }
                self.axial_x[k] += x;
                self.axial_u[k] += u;
                self.axial_n[k] += 1.0;
            }
        }
    }

    /// (mean r, mean u) of the sampled rings.
    fn radial(&self) -> Vec<(f64, f64)> {
        self.rings.rows()
    }

    /// (mean x, mean u) of the sampled centreline bins.
    fn centreline(&self) -> Vec<(f64, f64)> {
        means(&self.axial_x, &self.axial_u, &self.axial_n)
    }
}

/// (Σa/n, Σb/n) of the bins with samples.
fn means(a: &[f64], b: &[f64], n: &[f64]) -> Vec<(f64, f64)> {
    (0..n.len())
        .filter(|&k| n[k] > 0.0)
        .map(|k| (a[k] / n[k], b[k] / n[k]))
        .collect()
}

/// The Fig. 5 metric split by zone [Pa].
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PressureFluctuationByZone {
    /// Inflow zone, [x_in0, x_in1).
    pub inflow: f64,
    /// Buffer, [x_in1, x_b1).
    pub buffer: f64,
    /// First channel height of the fluid region, [x_b1, x_b1 + H).
    pub first_height: f64,
}

/// Per-step sums of the pressure per Eulerian cell, and the accumulated squared deviations
/// from the cell means.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct PressureCells {
    sum: Vec<f64>,
    sum2: Vec<f64>,
    count: Vec<f64>,
    deviation2: f64,
    samples: f64,
    /// `deviation2` and `samples` split by the zone of each cell's centre: inflow, buffer,
    /// first channel height (absent from checkpoints written before the split).
    #[serde(default)]
    deviation2_by_zone: [f64; 3],
    #[serde(default)]
    samples_by_zone: [f64; 3],
}

/// Per-step sums of the pressure per x bin of the fluid region, and the running sum of the
/// fitted slopes (turbulent channel only).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct GradientSums {
    x: Vec<f64>,
    p: Vec<f64>,
    count: Vec<f64>,
    /// The bins' (mean x, mean p) of the current step (kept to reuse its allocation).
    means: Vec<(f64, f64)>,
    slope_sum_pa_m: f64,
    steps: usize,
}

/// A particle found beyond a wall surface: when, which, where and how fast.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct WallCrossing {
    /// Time of the step after which it was seen [s].
    pub time_s: f64,
    /// Stable particle id.
    pub id: i64,
    /// Its kind at that step (`fluid`, `buffer`, `outflow`, ...).
    pub kind: String,
    /// Its phase index.
    pub phase: u8,
    /// Position [m].
    pub pos_m: Vec<f64>,
    /// Velocity [m/s].
    pub vel_m_s: Vec<f64>,
}

/// Everything observed about an open channel.
#[derive(Clone, Debug)]
pub struct OpenMonitor {
    boundary: OpenBoundary,
    reference: Option<(Reference, f64)>,
    section_m2: f64,
    kinematic_viscosity_m2_s: f64,
    bulk_inflow_m_s: f64,
    flow_through_s: f64,
    phases: usize,
    /// What it has accumulated (a checkpoint carries it).
    pub acc: OpenMonitorState,
}

/// What an [`OpenMonitor`] has accumulated: everything but its configuration (a checkpoint
/// carries it, so a restarted run judges the whole run).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct OpenMonitorState {
    count_start: f64,
    count_steady: Option<f64>,
    /// Largest |N/N0 − 1| so far (N0 the initial count).
    pub count_drift_max: f64,
    /// Largest |N/N_s − 1| over the steady window (N_s the count at its start).
    pub count_steady_drift_max: f64,
    /// Largest number of particles inside a wall at one step.
    pub wall_crossings_max: usize,
    /// The farthest any non-wall particle came beyond a wall surface, in spacings (negative:
    /// the nearest any came to one; None before a step was observed).
    #[serde(default)]
    pub beyond_wall_max_dx: Option<f64>,
    /// The first particle found beyond a wall, for the diagnosis.
    pub first_wall_crossing: Option<WallCrossing>,
    /// Largest |u|/U_in of an outflow particle.
    pub outflow_speed_ratio_max: f64,
    record: Vec<MassRecord>,
    steady: ProfileSums,
    interval: ProfileSums,
    interval_mass: Option<MassRecord>,
    pressure: PressureCells,
    gradient: GradientSums,
    /// A pipe's radial profile at the threshold and centreline along x (steady window).
    #[serde(default)]
    pipe: PipeSums,
    /// Last row of the time series (see [`OpenMonitor::columns`]).
    row: Vec<f64>,
}

/// What a step looked like, for the series.
struct ZoneStats {
    mean: f64,
    rms: f64,
}

/// Sums of the pressure over one zone at one step.
#[derive(Clone, Copy, Debug, Default)]
struct ZoneSums {
    sum: f64,
    sum2: f64,
    count: f64,
}

impl ZoneSums {
    fn add(&mut self, p: f64) {
        self.sum += p;
        self.sum2 += p * p;
        self.count += 1.0;
    }

    /// Mean and RMS deviation (NaN for an empty zone).
    fn stats(self) -> ZoneStats {
        if self.count > 0.0 {
            let mean = self.sum / self.count;
            ZoneStats {
                mean,
                rms: (self.sum2 / self.count - mean * mean).max(0.0).sqrt(),
            }
        } else {
            ZoneStats {
                mean: f64::NAN,
                rms: f64::NAN,
            }
        }
    }
}

/// What one pass over the particles found (see [`OpenMonitor::observe`]).
#[derive(Debug, Default)]
struct StepScan {
    /// Non-wall particles inside a wall: beyond its surface (a pipe's by more than
    /// [`crate::geometry::CURVED_SURFACE_SLACK_SPACINGS`] spacings).
    crossings: usize,
    /// The farthest a non-wall particle lies beyond a wall surface (negative: the nearest any
    /// comes to one) [m].
    beyond_wall_max_m: f64,
    /// Largest speed of an outflow particle [m/s].
    outflow_speed_max_m_s: f64,
    /// Pressure sums per zone of [`ZONES`].
    zones: [ZoneSums; 4],
    /// Σ r² of the outflow profile's particles per row, in a pipe (empty in a channel).
    row_r2_m2: Vec<f64>,
}

/// The zones along x, the Eulerian cells of the pressure-fluctuation metric (over the
/// inflow zone, the buffer and the first channel height) and the x bins of the gradient fit
/// (over the fluid region).
struct StepGrids {
    layout: Layout,
    y0_m: f64,
    /// End of the first channel height of fluid, x_b1 + H [m].
    region_end_m: f64,
    /// Cell edge [m].
    cell_m: f64,
    cols: usize,
    rows: usize,
    /// Bin width [m].
    bin_m: f64,
    bins: usize,
}

impl StepGrids {
    fn new(b: &OpenBoundary) -> Self {
        let l = b.layout;
        let cell = PRESSURE_CELL_DX * b.dx_m;
        let region_end = l.x_b1_m + b.height_m();
        let bin = GRADIENT_BIN_DX * b.dx_m;
        Self {
            layout: l,
            y0_m: b.y0_m(),
            region_end_m: region_end,
            cell_m: cell,
            cols: ((region_end - l.x_in0_m) / cell).ceil().max(1.0) as usize,
            rows: (b.height_m() / cell).ceil().max(1.0) as usize,
            bin_m: bin,
            bins: ((l.x_o0_m - l.x_b1_m) / bin).ceil().max(1.0) as usize,
        }
    }

    /// The zone of [`ZONES`] holding `x` (none between the first channel height and the
    /// outflow threshold).
    fn zone(&self, x: f64) -> Option<usize> {
        let l = &self.layout;
        if x < l.x_in1_m {
            Some(0)
        } else if x < l.x_b1_m {
            Some(1)
        } else if x < self.region_end_m {
            Some(2)
        } else if x >= l.x_o0_m {
            Some(3)
        } else {
            None
        }
    }

    /// The pressure cell holding (x, y), clamped to the grid.
    fn cell(&self, x: f64, y: f64) -> usize {
        let cx = (((x - self.layout.x_in0_m) / self.cell_m) as usize).min(self.cols - 1);
        let cy = (((y - self.y0_m).max(0.0) / self.cell_m) as usize).min(self.rows - 1);
        cy * self.cols + cx
    }

    /// The zone (inflow, buffer, first channel height) of pressure cell `k`'s centre.
    fn cell_zone(&self, k: usize) -> usize {
        let l = &self.layout;
        let centre_x = l.x_in0_m + ((k % self.cols) as f64 + 0.5) * self.cell_m;
        if centre_x < l.x_in1_m {
            0
        } else if centre_x < l.x_b1_m {
            1
        } else {
            2
        }
    }

    /// The gradient bin holding `x` (in the fluid region), clamped to the last.
    fn bin(&self, x: f64) -> usize {
        (((x - self.layout.x_b1_m) / self.bin_m) as usize).min(self.bins - 1)
    }
}

/// Empties `columns` and refills them with `len` zeros (keeping their allocations).
fn zero_columns(columns: [&mut Vec<f64>; 3], len: usize) {
    for v in columns {
        v.clear();
        v.resize(len, 0.0);
    }
}

impl PressureCells {
    /// Clears the per-step sums of `cells` cells.
    fn start_step(&mut self, cells: usize) {
        zero_columns([&mut self.sum, &mut self.sum2, &mut self.count], cells);
    }

    fn add(&mut self, cell: usize, p: f64) {
        self.sum[cell] += p;
        self.sum2[cell] += p * p;
        self.count[cell] += 1.0;
    }

    /// Accumulates this step's squared deviations from the cell means, in total and by the
    /// zone of each cell's centre: Σ (p − p̄_cell)² = Σ p² − n p̄² per cell.
    fn end_step(&mut self, grids: &StepGrids) {
        for k in 0..self.count.len() {
            if self.count[k] > 1.0 {
                let mean = self.sum[k] / self.count[k];
                let deviation2 = (self.sum2[k] - self.count[k] * mean * mean).max(0.0);
                self.deviation2 += deviation2;
                self.samples += self.count[k];
                let zone = grids.cell_zone(k);
                self.deviation2_by_zone[zone] += deviation2;
                self.samples_by_zone[zone] += self.count[k];
            }
        }
    }
}

impl GradientSums {
    /// Clears the per-step sums of `bins` bins.
    fn start_step(&mut self, bins: usize) {
        zero_columns([&mut self.x, &mut self.p, &mut self.count], bins);
    }

    fn add(&mut self, bin: usize, x: f64, p: f64) {
        self.x[bin] += x;
        self.p[bin] += p;
        self.count[bin] += 1.0;
    }

    /// Adds the least-squares slope of this step's bin means to the running sum.
    fn end_step(&mut self) {
        self.means.clear();
        self.means.extend(
            (0..self.count.len())
                .filter(|&k| self.count[k] > 0.0)
                .map(|k| (self.x[k] / self.count[k], self.p[k] / self.count[k])),
        );
        if let Some(slope) = turbulent_channel::least_squares_slope(&self.means) {
            self.slope_sum_pa_m += slope;
            self.steps += 1;
        }
    }
}

impl WallCrossing {
    /// Particle `i`, of `kind`, seen beyond a wall after the step ending at `time_s`.
    fn of<const D: usize>(particles: &Particles<D>, i: usize, kind: Kind, time_s: f64) -> Self {
        Self {
            time_s,
            id: particles.id[i],
            kind: kind.name().into(),
            phase: particles.phase[i],
            pos_m: (0..D).map(|a| particles.pos_m[a][i]).collect(),
            vel_m_s: (0..D).map(|a| particles.vel_m_s[a][i]).collect(),
        }
    }
}

impl OpenMonitor {
    /// What the monitor has accumulated so far.
    pub fn state(&self) -> OpenMonitorState {
        self.acc.clone()
    }

    /// Continues from `state` (of a monitor of the same case).
    pub fn restore(&mut self, state: OpenMonitorState) {
        self.acc = state;
    }

    /// A monitor for `boundary` with `reference` judged from `steady_from_s`; `section_m2` is
    /// the channel's cross-section (H in 2D, H × depth in 3D, π R² in a pipe) and ν that of
    /// the first phase (the developing pipe's reference).
    pub fn new<const D: usize>(
        boundary: &OpenBoundary,
        reference: Option<(Reference, f64)>,
        (section_m2, kinematic_viscosity_m2_s): (f64, f64),
        particles: &Particles<D>,
        phases: usize,
    ) -> Self {
        let section = boundary.section;
        let bulk = section.mean(BULK_SAMPLES, |p| boundary.velocity.at(p, &section));
        let length = boundary.layout.x_max_m - boundary.layout.x_in0_m;
        let count = fluid_like(particles) as f64;
        Self {
            boundary: boundary.clone(),
            reference,
            section_m2,
            kinematic_viscosity_m2_s,
            bulk_inflow_m_s: bulk,
            flow_through_s: if bulk > 0.0 {
                length / bulk
            } else {
                f64::INFINITY
            },
            phases,
            acc: OpenMonitorState {
                count_start: count,
                count_steady: None,
                count_drift_max: 0.0,
                count_steady_drift_max: 0.0,
                wall_crossings_max: 0,
                beyond_wall_max_dx: None,
                first_wall_crossing: None,
                outflow_speed_ratio_max: 0.0,
                record: Vec::new(),
                steady: ProfileSums::default(),
                interval: ProfileSums::default(),
                interval_mass: None,
                pressure: PressureCells::default(),
                gradient: GradientSums::default(),
                pipe: PipeSums::default(),
                row: Vec::new(),
            },
        }
    }

    /// Flow-through time L/U_in [s].
    pub fn flow_through_s(&self) -> f64 {
        self.flow_through_s
    }

    /// Bulk inflow velocity U_in of the profile at f(t) = 1 [m/s].
    pub fn bulk_inflow_m_s(&self) -> f64 {
        self.bulk_inflow_m_s
    }

    /// Names and units of the time-series columns (group `open_boundary`).
    pub fn columns(&self, phase_names: &[String]) -> Vec<(String, String)> {
        let mut c: Vec<(String, String)> =
            vec![("time_s".into(), "s".into()), ("dt_s".into(), "s".into())];
        for k in Kind::ALL {
            c.push((format!("count_{}", k.name()), "1".into()));
        }
        for name in phase_names {
            c.push((format!("mass_in_kg_{name}"), "kg".into()));
            c.push((format!("mass_into_fluid_kg_{name}"), "kg".into()));
            c.push((format!("mass_out_kg_{name}"), "kg".into()));
            c.push((format!("mass_outlet_kg_{name}"), "kg".into()));
        }
        for zone in ZONES {
            c.push((format!("p_mean_pa_{zone}"), "Pa".into()));
            c.push((format!("p_std_pa_{zone}"), "Pa".into()));
        }
        c.push(("outflow_speed_ratio_max".into(), "1".into()));
        c.push(("wall_crossings".into(), "1".into()));
        c
    }

    /// The row of the last observed step, matching [`Self::columns`].
    pub fn row(&self) -> &[f64] {
        &self.acc.row
    }

    /// Observes the state after a step: the particle count, one pass over the particles
    /// (wall crossings, outflow speed, zone pressures and, over the steady window, the
    /// pressure cells and gradient bins), the mass record and profile sums, the series row.
    pub fn observe<const D: usize>(
        &mut self,
        particles: &Particles<D>,
        open: &OpenState<D>,
        time_s: f64,
        dt_s: f64,
    ) {
        let counts = particles.count_by_kind();
        let steady = self.reference.is_some_and(|(_, t0)| time_s >= t0);
        self.track_count(&counts, steady);
        let grids = StepGrids::new(&self.boundary);
        let gradient = steady && matches!(self.reference, Some((Reference::Turbulent { .. }, _)));
        if steady {
            self.acc.pressure.start_step(grids.cols * grids.rows);
        }
        if gradient {
            self.acc.gradient.start_step(grids.bins);
        }
        let scan = self.scan(particles, time_s, &grids, steady, gradient);
        if steady {
            self.acc.pressure.end_step(&grids);
        }
        if gradient {
            self.acc.gradient.end_step();
        }
        let ratio = self.track_extremes(&scan);
        self.record_outflow(open, &scan.row_r2_m2, time_s, dt_s, steady);
        self.write_row(time_s, dt_s, &counts, &open.totals, &scan, ratio);
    }

    /// The drift of the non-wall particle count from the initial count and, once `steady`,
    /// from the count at the start of the steady window.
    fn track_count(&mut self, counts: &[usize; KIND_COUNT], steady: bool) {
        let n = (0..KIND_COUNT)
            .filter(|&k| k != Kind::Wall as usize)
            .map(|k| counts[k])
            .sum::<usize>() as f64;
        self.acc.count_drift_max = self
            .acc
            .count_drift_max
            .max((n / self.acc.count_start - 1.0).abs());
        if steady {
            let n_s = *self.acc.count_steady.get_or_insert(n);
            self.acc.count_steady_drift_max =
                self.acc.count_steady_drift_max.max((n / n_s - 1.0).abs());
        }
    }

    /// One pass over the non-wall particles: wall crossings (the first one kept for the
    /// diagnosis), the largest outflow speed, the pressure sums per zone, and (when `steady`,
    /// resp. `gradient`) the pressure cells and gradient bins of this step.
    fn scan<const D: usize>(
        &mut self,
        particles: &Particles<D>,
        time_s: f64,
        grids: &StepGrids,
        steady: bool,
        gradient: bool,
    ) -> StepScan {
        let l = grids.layout;
        let section = self.boundary.section;
        let dx = self.boundary.dx_m;
        let slack = section.wall_surface().crossing_slack_m(dx);
        let mut scan = StepScan {
            beyond_wall_max_m: f64::NEG_INFINITY,
            ..StepScan::default()
        };
        if let CrossSection::Circle { .. } = section {
            scan.row_r2_m2 = vec![0.0; self.boundary.rows()];
        }
        for i in 0..particles.len() {
            let Some(kind) = Kind::from_code(particles.kind[i]) else {
                continue;
            };
            if kind == Kind::Wall {
                continue;
            }
            let x = particles.pos_m[0][i];
            let y = particles.pos_m[1][i];
            let beyond = -section.wall_distance_m(section_point(&particles.pos_m, i));
            scan.beyond_wall_max_m = scan.beyond_wall_max_m.max(beyond);
            if beyond > slack {
                scan.crossings += 1;
                if self.acc.first_wall_crossing.is_none() {
                    self.acc.first_wall_crossing =
                        Some(WallCrossing::of(particles, i, kind, time_s));
                }
            }
            if kind == Kind::Outflow {
                let s2: f64 = (0..D).map(|a| particles.vel_m_s[a][i].powi(2)).sum();
                scan.outflow_speed_max_m_s = scan.outflow_speed_max_m_s.max(s2.sqrt());
            }
            let p = particles.p_pa[i] as f64;
            if let Some(z) = grids.zone(x) {
                scan.zones[z].add(p);
            }
            if gradient && kind == Kind::Fluid && x >= l.x_b1_m && x < l.x_o0_m {
                self.acc.gradient.add(grids.bin(x), x, p);
            }
            if steady && x < grids.region_end_m && x >= l.x_in0_m {
                self.acc.pressure.add(grids.cell(x, y), p);
            }
            if let CrossSection::Circle { radius_m, .. } = section {
                let r = radius_m - section.wall_distance_m(section_point(&particles.pos_m, i));
                // The outflow profile's particles (OpenState::update_outflow_profile).
                if matches!(kind, Kind::Fluid | Kind::Outflow) && (x - l.x_o0_m).abs() < dx {
                    scan.row_r2_m2[self.boundary.profile_row(y)] += r * r;
                }
                if steady {
                    let u = particles.vel_m_s[0][i];
                    self.acc.pipe.add(&self.boundary, kind, x, r, u);
                }
            }
        }
        scan
    }

    /// The largest wall-crossing count and outflow speed ratio |u|/U_in so far; returns this
    /// step's ratio.
    fn track_extremes(&mut self, scan: &StepScan) -> f64 {
        self.acc.wall_crossings_max = self.acc.wall_crossings_max.max(scan.crossings);
        let beyond = scan.beyond_wall_max_m / self.boundary.dx_m;
        if beyond.is_finite() {
            let max = self
                .acc
                .beyond_wall_max_dx
                .map_or(beyond, |m| m.max(beyond));
            self.acc.beyond_wall_max_dx = Some(max);
        }
        let ratio = if self.bulk_inflow_m_s > 0.0 {
            scan.outflow_speed_max_m_s / self.bulk_inflow_m_s
        } else {
            0.0
        };
        self.acc.outflow_speed_ratio_max = self.acc.outflow_speed_ratio_max.max(ratio);
        ratio
    }

    /// The cumulative mass record (when a sample is due), the start of the current interval,
    /// and the outflow profile sums (with `row_r2_m2`, the Σ r² of its rows in a pipe) of the
    /// interval and (when `steady`) the steady window and a pipe's rings.
    fn record_outflow<const D: usize>(
        &mut self,
        open: &OpenState<D>,
        row_r2_m2: &[f64],
        time_s: f64,
        dt_s: f64,
        steady: bool,
    ) {
        let totals = &open.totals;
        let due = self
            .acc
            .record
            .last()
            .is_none_or(|r| time_s - r.time_s >= self.flow_through_s / RECORD_PER_FLOW_THROUGH);
        if due {
            self.acc.record.push(MassRecord {
                time_s,
                mass_in_kg: totals.mass_into_fluid_kg.clone(),
                mass_out_kg: totals.mass_out_kg.clone(),
            });
        }
        self.acc.interval.add(&open.outflow, row_r2_m2);
        if self.acc.interval_mass.is_none() {
            self.acc.interval_mass = Some(MassRecord {
                time_s: time_s - dt_s,
                mass_in_kg: totals.mass_into_fluid_kg.clone(),
                mass_out_kg: totals.mass_out_kg.clone(),
            });
        }
        if steady {
            self.acc.steady.add(&open.outflow, row_r2_m2);
            if !open.outflow_radial.y_m.is_empty() {
                self.acc.pipe.rings.add(&open.outflow_radial, &[]);
            }
        }
    }

    /// The series row of this step, matching [`Self::columns`].
    fn write_row(
        &mut self,
        time_s: f64,
        dt_s: f64,
        counts: &[usize; KIND_COUNT],
        totals: &BoundaryTotals,
        scan: &StepScan,
        outflow_speed_ratio: f64,
    ) {
        let row = &mut self.acc.row;
        row.clear();
        row.push(time_s);
        row.push(dt_s);
        row.extend(counts.iter().map(|&c| c as f64));
        for k in 0..self.phases {
            row.push(totals.mass_in_kg[k]);
            row.push(totals.mass_into_fluid_kg[k]);
            row.push(totals.mass_out_kg[k]);
            row.push(totals.mass_outlet_kg[k]);
        }
        for s in scan.zones.map(|z| z.stats()) {
            row.push(s.mean);
            row.push(s.rms);
        }
        row.push(outflow_speed_ratio);
        row.push(scan.crossings as f64);
    }

    /// The error of the profile averaged since the last call (for `validation_series`), per
    /// compared quantity, and resets the interval.
    pub fn interval_errors(&mut self, time_s: f64, totals: &BoundaryTotals) -> Vec<(String, f64)> {
        let sums = std::mem::take(&mut self.acc.interval);
        let start = self.acc.interval_mass.take();
        let mass_in: f64 = match &start {
            Some(s) => {
                totals.mass_into_fluid_kg.iter().sum::<f64>() - s.mass_in_kg.iter().sum::<f64>()
            }
            None => 0.0,
        };
        let span = start.map_or(0.0, |s| time_s - s.time_s);
        self.profile_errors(&sums, if span > 0.0 { mass_in / span } else { 0.0 }, false)
    }

    /// Relative L2 errors of a summed profile (`open_profile`, or `open_profile_<phase>`).
    /// Each bin's mean velocity is compared with the reference at the mean height of the
    /// particles it sampled or, with `at_bin_centres`, at the bin centre. (Off the lattice
    /// rows the two differ: in the uniform-inflow channel the particles near the walls sit
    /// up to 0.4 Δx from the bin centres, which alone puts 1 % on the centre-based error.)
    fn profile_errors(
        &self,
        sums: &ProfileSums,
        mass_flux_in_kg_s: f64,
        at_bin_centres: bool,
    ) -> Vec<(String, f64)> {
        let Some((reference, _)) = &self.reference else {
            return Vec::new();
        };
        let b = &self.boundary;
        let bins = sums.u.len();
        let dy = b.height_m() / bins.max(1) as f64;
        let centre = |k: usize| b.y0_m() + (k as f64 + 0.5) * dy;
        let mean = |v: &[f64], k: usize| v[k] / sums.samples[k];
        let y = |k: usize| {
            if at_bin_centres {
                centre(k)
            } else {
                mean(&sums.y, k)
            }
        };
        let filled: Vec<usize> = (0..bins).filter(|&k| sums.samples[k] > 0.0).collect();
        match reference {
            Reference::Poiseuille => {
                let u_b = mass_flux_in_kg_s / (sums.mean_density_kg_m3() * self.section_m2);
                let profile: Vec<(f64, f64)> =
                    filled.iter().map(|&k| (y(k), mean(&sums.u, k))).collect();
                let e = match b.section {
                    CrossSection::Channel { y0_m, height_m } => {
                        super::relative_l2(&profile, |yy| {
                            let eta = (yy - y0_m) / height_m;
                            6.0 * u_b * eta * (1.0 - eta)
                        })
                    }
                    // Each row against the mean of 2 U (1 − r²/R²) over its own particles,
                    // 2 U (1 − <r²>/R²): the lattice's rows end short of the circle, and their
                    // means differ from the chord mean (4/3) U (1 − y²/R²) of the continuous
                    // profile by 3 % (relative L2 at R = 10 Δx). At the bin centres, or
                    // without the sums of r² (an older checkpoint), the chord mean.
                    CrossSection::Circle { centre_m, radius_m } => {
                        let chord = |yy: f64| {
                            let s = (yy - centre_m[0]) / radius_m;
                            4.0 / 3.0 * u_b * (1.0 - s * s)
                        };
                        if at_bin_centres || sums.r2.len() != bins {
                            super::relative_l2(&profile, chord)
                        } else {
                            sums.hagen_poiseuille_error(u_b, radius_m)
                        }
                    }
                };
                vec![("open_profile".into(), e)]
            }
            Reference::Stacked(c) => (0..2)
                .map(|phase| {
                    let profile: Vec<(f64, f64)> = filled
                        .iter()
                        .filter(|&&k| c.velocity(centre(k)).1 == phase)
                        .map(|&k| (y(k), mean(&sums.u, k)))
                        .collect();
                    (
                        format!("open_profile_phase{phase}"),
                        super::relative_l2(&profile, |yy| c.velocity(yy).0),
                    )
                })
                .collect(),
            // Reported in the `turbulence_reference` block, not checked.
            Reference::Turbulent { .. } => Vec::new(),
        }
    }

    /// Mass flux into the fluid region averaged over the steady window up to `time_s` [kg/s]
    /// (None before the window has a record).
    fn steady_mass_flux_kg_s(&self, time_s: f64, totals: &BoundaryTotals) -> Option<f64> {
        let (_, steady_from) = self.reference.as_ref()?;
        self.acc
            .record
            .iter()
            .find(|r| r.time_s >= *steady_from)
            .filter(|r| time_s > r.time_s)
            .map(|r| {
                (totals.mass_into_fluid_kg.iter().sum::<f64>() - r.mass_in_kg.iter().sum::<f64>())
                    / (time_s - r.time_s)
            })
    }

    /// The steady profile's errors with each bin's mean compared at the bin centre instead
    /// of the particles' mean height (reported beside the check, for comparison).
    pub fn steady_profile_errors_at_bin_centres(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
    ) -> Vec<(String, f64)> {
        match self.steady_mass_flux_kg_s(time_s, totals) {
            Some(flux) => self.profile_errors(&self.acc.steady, flux, true),
            None => Vec::new(),
        }
    }

    /// The checks of `summary.json` at the end of a run at `time_s`.
    pub fn entries(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
        phase_names: &[String],
    ) -> Vec<ValidationEntry> {
        let mut out = Vec::new();
        let mut entry = |name: String, metric: &str, value: f64, tolerance: f64| {
            out.push(ValidationEntry::within(name, metric, value, tolerance))
        };
        let Some((reference, steady_from)) = &self.reference else {
            return out;
        };
        // Mass balance over the last flow-through (or the steady window if shorter).
        let window_start = (time_s - self.flow_through_s).max(*steady_from);
        let first = self.acc.record.iter().find(|r| r.time_s >= window_start);
        let last = MassRecord {
            time_s,
            mass_in_kg: totals.mass_into_fluid_kg.clone(),
            mass_out_kg: totals.mass_out_kg.clone(),
        };
        let two_phase = matches!(reference, Reference::Stacked(_));
        let turbulent = matches!(reference, Reference::Turbulent { .. });
        let per_phase = two_phase || (turbulent && self.phases >= 2);
        let mut flux_in_total = 0.0;
        if let Some(first) = first.filter(|f| time_s > f.time_s) {
            let span = time_s - first.time_s;
            let phases: Vec<usize> = if per_phase {
                (0..self.phases.min(2)).collect()
            } else {
                vec![]
            };
            let flux = |r: &MassRecord, k: Option<usize>, out: bool| {
                let v = if out { &r.mass_out_kg } else { &r.mass_in_kg };
                match k {
                    Some(k) => v[k],
                    None => v.iter().sum(),
                }
            };
            flux_in_total = (flux(&last, None, false) - flux(first, None, false)) / span;
            let flux_out_total = (flux(&last, None, true) - flux(first, None, true)) / span;
            entry(
                "open_mass_balance".into(),
                "relative_difference_of_mass_flux_out_and_in",
                (flux_out_total / flux_in_total - 1.0).abs(),
                if per_phase {
                    PHASE_MASS_BALANCE_TOLERANCE
                } else {
                    MASS_BALANCE_TOLERANCE
                },
            );
            for k in phases {
                let fin = (flux(&last, Some(k), false) - flux(first, Some(k), false)) / span;
                let fout = (flux(&last, Some(k), true) - flux(first, Some(k), true)) / span;
                entry(
                    format!("open_mass_balance_{}", phase_names[k]),
                    "relative_difference_of_mass_flux_out_and_in",
                    (fout / fin - 1.0).abs(),
                    PHASE_MASS_BALANCE_TOLERANCE,
                );
            }
        }
        // The profile is averaged over the whole steady window: so is the mass flux that sets
        // its reference bulk velocity (the level may drift slowly over the window).
        let steady_flux = self
            .steady_mass_flux_kg_s(time_s, totals)
            .unwrap_or(flux_in_total);
        for (name, e) in self.profile_errors(&self.acc.steady, steady_flux, false) {
            entry(
                name,
                "relative_l2_velocity_profile_at_outflow_threshold",
                e,
                if two_phase {
                    STACKED_PROFILE_TOLERANCE
                } else {
                    PROFILE_TOLERANCE
                },
            );
        }
        if let Reference::Stacked(c) = reference {
            if let crate::validation::co_current::Layout::Stacked { interface_height_m } = c.layout
            {
                let s = &self.acc.steady;
                let dy = self.boundary.height_m() / s.u.len().max(1) as f64;
                let thickness: f64 = (0..s.u.len())
                    .filter(|&k| s.samples[k] > 0.0)
                    .map(|k| s.alpha0[k] / s.samples[k] * dy)
                    .sum();
                entry(
                    "open_interface_height".into(),
                    "deviation_over_dx",
                    (thickness - interface_height_m).abs() / self.boundary.dx_m,
                    INTERFACE_TOLERANCE_DX,
                );
            }
        }
        entry(
            "open_particle_count".into(),
            "max_relative_drift_over_the_steady_window",
            self.acc.count_steady_drift_max,
            COUNT_TOLERANCE,
        );
        entry(
            "open_wall_crossings".into(),
            "max_particles_beyond_a_wall",
            self.acc.wall_crossings_max as f64,
            0.0,
        );
        // The developed channel's count check covers at least ten flow-through times (the
        // developing pipe's five).
        let flow_throughs = time_s / self.flow_through_s;
        if !two_phase && !turbulent {
            let least = match self.boundary.section {
                CrossSection::Channel { .. } => MIN_FLOW_THROUGHS,
                CrossSection::Circle { .. } => MIN_FLOW_THROUGHS_PIPE,
            };
            out.push(ValidationEntry {
                name: "open_flow_throughs".into(),
                metric: "flow_through_times_simulated_at_least".into(),
                value: flow_throughs,
                tolerance: least,
                passed: flow_throughs >= least,
            });
        }
        if let Some(pipe) = self.developing_pipe(steady_flux) {
            out.extend(pipe.entries());
        }
        out
    }

    /// The turbulent channel's comparison with its correlations at the end of a run at
    /// `time_s` (None in a pipe, for another reference, or before the steady window has a
    /// record).
    pub fn turbulence_reference(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
    ) -> Option<TurbulenceReference> {
        let CrossSection::Channel { y0_m, height_m } = self.boundary.section else {
            return None;
        };
        let t = self.turbulent_mean_flow(time_s, totals)?;
        let channel = turbulent_channel::Channel {
            y0_m,
            height_m,
            bulk_velocity_m_s: t.bulk_velocity_m_s,
            density_kg_m3: t.density_kg_m3,
            kinematic_viscosity_m2_s: t.kinematic_viscosity_m2_s,
            exponent: t.exponent,
        };
        Some(channel.compare(&self.acc.steady.rows(), t.gradient_pa_m, t.gradient_steps))
    }

    /// The turbulent pipe's comparison with the smooth-pipe correlations at the end of a run
    /// at `time_s` (None in a channel, for another reference, or before the steady window has
    /// a record): the radial profile at the outflow threshold, the gradient as the channel's.
    pub fn turbulent_pipe_reference(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
    ) -> Option<TurbulentPipeReference> {
        let CrossSection::Circle { radius_m, .. } = self.boundary.section else {
            return None;
        };
        let t = self.turbulent_mean_flow(time_s, totals)?;
        let pipe = turbulent_pipe::Pipe {
            radius_m,
            bulk_velocity_m_s: t.bulk_velocity_m_s,
            density_kg_m3: t.density_kg_m3,
            kinematic_viscosity_m2_s: t.kinematic_viscosity_m2_s,
            exponent: t.exponent,
        };
        Some(pipe.compare(&self.acc.pipe.radial(), t.gradient_pa_m, t.gradient_steps))
    }

    /// What both turbulent references take from the steady window (None for another
    /// reference, or before the window has a record).
    fn turbulent_mean_flow(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
    ) -> Option<TurbulentMeanFlow> {
        let Some((
            Reference::Turbulent {
                exponent,
                kinematic_viscosity_m2_s,
            },
            _,
        )) = self.reference
        else {
            return None;
        };
        let flux = self.steady_mass_flux_kg_s(time_s, totals)?;
        let rho = self.acc.steady.mean_density_kg_m3();
        let g = &self.acc.gradient;
        Some(TurbulentMeanFlow {
            exponent,
            kinematic_viscosity_m2_s,
            bulk_velocity_m_s: flux / (rho * self.section_m2),
            density_kg_m3: rho,
            gradient_pa_m: turbulent_channel::measured_gradient_pa_m(g.slope_sum_pa_m, g.steps),
            gradient_steps: g.steps,
        })
    }

    /// The developing pipe's comparison at the end of a run at `time_s` (None in a channel,
    /// for another reference, or before the steady window has samples).
    pub fn developing_pipe_report(
        &self,
        time_s: f64,
        totals: &BoundaryTotals,
    ) -> Option<DevelopingPipeReport> {
        self.developing_pipe(self.steady_mass_flux_kg_s(time_s, totals)?)
    }

    /// The developing pipe's comparison (a pipe with the Poiseuille reference) for the steady
    /// mass flux `flux_kg_s`.
    fn developing_pipe(&self, flux_kg_s: f64) -> Option<DevelopingPipeReport> {
        let CrossSection::Circle { radius_m, .. } = self.boundary.section else {
            return None;
        };
        let Some((Reference::Poiseuille, _)) = self.reference else {
            return None;
        };
        let pipe = &self.acc.pipe;
        let (radial, centreline) = (pipe.radial(), pipe.centreline());
        if radial.is_empty() || centreline.is_empty() {
            return None;
        }
        let b = &self.boundary;
        let bulk = flux_kg_s / (self.acc.steady.mean_density_kg_m3() * self.section_m2);
        let nu = self.kinematic_viscosity_m2_s;
        let reference = super::developing_pipe::DevelopingPipe {
            radius_m,
            bulk_velocity_m_s: bulk,
            kinematic_viscosity_m2_s: nu,
        };
        let origin = b.layout.x_b1_m;
        // Marched past the threshold far enough to hold the 99 % length too.
        let diameter = 2.0 * radius_m;
        let durst = super::developing_pipe::durst_entrance_length_m(diameter, reference.reynolds());
        let flow = reference.solve(
            (b.layout.x_o0_m - origin).max(2.0 * durst),
            DEVELOPING_REFERENCE_NODES,
        );
        let disc = CENTRELINE_DISC_DX * b.dx_m;
        let developed_disc = 2.0 * bulk * (1.0 - 0.5 * (disc / radius_m).powi(2));
        // From the buffer threshold on: the buffer holds the inflow's uniform profile until
        // its ramp has nearly vanished there.
        let downstream: Vec<(f64, f64)> = centreline
            .iter()
            .filter(|(x, _)| *x >= origin)
            .map(|&(x, u)| (x - origin, u))
            .collect();
        let centreline_error = super::relative_l2(&downstream, |x| flow.disc_mean(x, disc));
        let reaches = |curve: &dyn Fn(f64) -> f64, xs: &[f64]| {
            let target = ENTRANCE_FRACTION * developed_disc;
            xs.windows(2).find_map(|w| {
                let (u0, u1) = (curve(w[0]), curve(w[1]));
                (u0 < target && u1 >= target)
                    .then(|| w[0] + (w[1] - w[0]) * (target - u0) / (u1 - u0))
            })
        };
        let xs: Vec<f64> = downstream.iter().map(|p| p.0).collect();
        let table: Vec<[f64; 2]> = downstream.iter().map(|&(x, u)| [x, u]).collect();
        let measured_at = |x: f64| crate::boundaries::profile::interpolate(&table, x);
        let measured = reaches(&measured_at, &xs);
        let fine: Vec<f64> = (0..=2000)
            .map(|k| (b.layout.x_o0_m - origin) * k as f64 / 2000.0)
            .collect();
        let expected = reaches(&|x| flow.disc_mean(x, disc), &fine);
        let profile_error =
            super::relative_l2(&radial, |r| 2.0 * bulk * (1.0 - (r / radius_m).powi(2)));
        let reynolds = reference.reynolds();
        Some(DevelopingPipeReport {
            reynolds,
            bulk_velocity_m_s: bulk,
            profile_error,
            centreline_error,
            entrance_length_measured_m: measured,
            entrance_length_reference_m: expected,
            entrance_length_99_reference_m: flow.centreline_reaches_m(0.99, bulk),
            entrance_length_99_durst_m: durst,
            centreline_m_s: downstream,
            reference_centreline_m_s: fine.iter().map(|&x| (x, flow.disc_mean(x, disc))).collect(),
        })
    }

    /// The ablation metrics: RMS pressure fluctuation over the inflow, buffer and first
    /// channel height [Pa], and the largest outflow |u|/U_in.
    pub fn ablation(&self) -> (f64, f64) {
        let c = &self.acc.pressure;
        let rms = if c.samples > 0.0 {
            (c.deviation2 / c.samples).sqrt()
        } else {
            f64::NAN
        };
        (rms, self.acc.outflow_speed_ratio_max)
    }

    /// The RMS pressure fluctuation of [`Self::ablation`] per zone [Pa]: inflow, buffer,
    /// first channel height (each cell counted in the zone of its centre; NaN where no
    /// sample was taken).
    pub fn pressure_fluctuation_by_zone(&self) -> PressureFluctuationByZone {
        let c = &self.acc.pressure;
        let rms = |z: usize| {
            if c.samples_by_zone[z] > 0.0 {
                (c.deviation2_by_zone[z] / c.samples_by_zone[z]).sqrt()
            } else {
                f64::NAN
            }
        };
        PressureFluctuationByZone {
            inflow: rms(0),
            buffer: rms(1),
            first_height: rms(2),
        }
    }
}

/// Zones of the pressure statistics in the series.
const ZONES: [&str; 4] = ["inflow", "buffer", "first_height", "outflow"];

fn fluid_like<const D: usize>(p: &Particles<D>) -> usize {
    p.kind.iter().filter(|&&k| k != Kind::Wall as u8).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact Hagen–Poiseuille flow on the lattice points of a circle of R = 10 Δx, summed
    /// per row as the outflow profile sums them.
    fn lattice_rows(bulk: f64, radius: f64) -> ProfileSums {
        let n = 20;
        let mut sums = ProfileSums {
            y: vec![0.0; n],
            u: vec![0.0; n],
            rho: vec![0.0; n],
            alpha0: vec![0.0; n],
            samples: vec![0.0; n],
            r2: vec![0.0; n],
        };
        for j in 0..n {
            let y = -radius + (j as f64 + 0.5) * radius / 10.0;
            for k in 0..n {
                let z = -radius + (k as f64 + 0.5) * radius / 10.0;
                let r2 = y * y + z * z;
                if r2 < radius * radius {
                    sums.y[j] += y;
                    sums.u[j] += 2.0 * bulk * (1.0 - r2 / (radius * radius));
                    sums.samples[j] += 1.0;
                    sums.r2[j] += r2;
                }
            }
        }
        sums
    }

    #[test]
    fn a_pipes_rows_are_judged_by_the_mean_over_their_own_particles() {
        let (bulk, radius) = (0.1, 5e-4);
        let sums = lattice_rows(bulk, radius);
        assert!(sums.hagen_poiseuille_error(bulk, radius) < 1e-12);
        // The continuous chord mean misjudges the same exact rows by about 3 %.
        let chord = super::super::relative_l2(&sums.rows(), |y| {
            4.0 / 3.0 * bulk * (1.0 - (y / radius).powi(2))
        });
        assert!((0.025..0.035).contains(&chord), "{chord}");
        // And a 2 % faster flow shows as 2 %.
        let fast = sums.hagen_poiseuille_error(bulk / 1.02, radius);
        assert!((fast - 0.02).abs() < 1e-9, "{fast}");
    }
}
