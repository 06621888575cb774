//! The case file schema: what a user writes in TOML.
//!
//! Every dimensional key carries its unit (`_m`, `_s`, `_m_s`, `_m_s2`, `_kg_m3`, `_pa`,
//! `_pa_s`); choices are tagged enums (`kind = "..."`, `shape = "..."`); unknown keys are
//! rejected. Optional keys have documented defaults, which [`super::resolve`] fills in, so the
//! `case.toml` written next to the results lists every value the run used.

use serde::{Deserialize, Serialize};

/// A whole case file.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Case name (used in output metadata).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Spatial dimension: 2 or 3.
    pub dimension: u8,
    /// Fluid domain box and periodic axes.
    pub domain: DomainSpec,
    /// Lattice spacing and smoothing length.
    pub particles: ParticleSpec,
    /// Phase table.
    #[serde(rename = "phase")]
    pub phases: Vec<PhaseSpec>,
    /// Initial fill regions (first match wins); none means the first phase fills the domain.
    #[serde(rename = "fill", default)]
    pub fills: Vec<FillSpec>,
    /// Walls on faces of the domain box.
    #[serde(rename = "wall", default)]
    pub walls: Vec<WallSpec>,
    /// A circular pipe along x (3D only; default none): its wall bounds the y–z section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pipe: Option<PipeSpec>,
    /// Inflow, buffer and outflow along x (method.md F; default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_boundary: Option<OpenBoundarySpec>,
    /// Physical model options.
    pub physics: PhysicsSpec,
    /// End time, output interval, time-step factors.
    pub time: TimeSpec,
    /// Performance and precision options.
    #[serde(default)]
    pub numerics: NumericsSpec,
    /// Run-time health checks.
    #[serde(default)]
    pub health: HealthSpec,
    /// Reference solution to compare against, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<ValidationSpec>,
    /// What to write.
    #[serde(default)]
    pub output: OutputSpec,
    /// Shared-memory coupling with a partner process (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling: Option<CouplingSpec>,
    /// Largest run the resolver lets through ([`super::limits`]; default: generous, and the
    /// machine's memory).
    #[serde(default, skip_serializing_if = "LimitsSpec::is_default")]
    pub limits: LimitsSpec,
}

/// Limits on the size of a run, checked before anything is allocated ([`super::limits`]).
/// Unset keys take their defaults, which are not written to the resolved `case.toml` (the
/// memory default belongs to the machine, not to the case).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Most particles (default 1e9; at most 2^32 − 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_particles: Option<f64>,
    /// Most memory [GiB] (default: this machine's physical memory, 20 GiB where unknown).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_memory_gib: Option<f64>,
    /// Most time steps (default 1e9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<f64>,
    /// Most snapshots (default 1e6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_snapshots: Option<f64>,
}

impl LimitsSpec {
    /// No key set.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// The fluid domain: an axis-aligned box, each axis periodic or bounded.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner [m].
    pub lower_m: Vec<f64>,
    /// Upper corner [m].
    pub upper_m: Vec<f64>,
    /// Periodic axes (default: none).
    #[serde(default)]
    pub periodic: Vec<bool>,
}

/// Particle lattice.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Initial particle spacing Δx [m].
    pub spacing_m: f64,
    /// h/Δx (default 1.3: support 2.6Δx, about 21 neighbours in 2D).
    #[serde(default = "default_smoothing_ratio")]
    pub smoothing_length_ratio: f64,
}

fn default_smoothing_ratio() -> f64 {
    1.3
}

/// One phase.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// Unique name.
    pub name: String,
    /// Rest density ρ0 [kg/m^3].
    pub rest_density_kg_m3: f64,
    /// Dynamic viscosity μ [Pa s].
    pub dynamic_viscosity_pa_s: f64,
    /// Artificial sound speed [m/s]; default `physics.sound_speed_factor` × the velocity scale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_speed_m_s: Option<f64>,
    /// Equation of state (default linear).
    #[serde(default)]
    pub equation_of_state: EosSpec,
    /// Driving acceleration of this phase only [m/s²], added to `physics.gravity_m_s2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_acceleration_m_s2: Option<Vec<f64>>,
}

/// Equation of state.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EosSpec {
    /// p = c²(ρ − ρ0) + p_b.
    #[default]
    Linear,
    /// Tait with exponent γ.
    Tait {
        /// γ (7 for water).
        gamma: f64,
    },
}

/// A region of the initial fill.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FillSpec {
    /// Name of the phase that fills the region.
    pub phase: String,
    /// The region (default: the whole domain).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<RegionSpec>,
    /// Initial velocity [m/s] (default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_m_s: Option<Vec<f64>>,
}

/// Region shapes.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum RegionSpec {
    /// Axis-aligned box, `lower ≤ x < upper` (in 2D a band in y is a box across x).
    Box {
        /// Lower corner [m].
        lower_m: Vec<f64>,
        /// Upper corner [m].
        upper_m: Vec<f64>,
    },
    /// 3D only: the points whose distance r from a line along `axis` through `centre_m` (the
    /// two other coordinates, in axis order) has `inner_radius_m ≤ r < radius_m`: a cylinder
    /// (the core of a pipe) or, with an inner radius, a shell (its annulus).
    Cylinder {
        /// `x`, `y` or `z`.
        axis: AxisSpec,
        /// The line's other two coordinates [m].
        centre_m: Vec<f64>,
        /// Outer radius [m].
        radius_m: f64,
        /// Inner radius [m] (default 0).
        #[serde(default)]
        inner_radius_m: f64,
    },
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AxisSpec {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl AxisSpec {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            AxisSpec::X => 0,
            AxisSpec::Y => 1,
            AxisSpec::Z => 2,
        }
    }
}

impl RegionSpec {
    /// Whether the point `x` [m] lies in the region.
    pub fn contains(&self, x: &[f64]) -> bool {
        match self {
            RegionSpec::Box { lower_m, upper_m } => {
                (0..x.len()).all(|a| x[a] >= lower_m[a] && x[a] < upper_m[a])
            }
            RegionSpec::Cylinder {
                axis,
                centre_m,
                radius_m,
                inner_radius_m,
            } => {
                let r2: f64 = (0..x.len())
                    .filter(|&a| a != axis.index())
                    .zip(centre_m)
                    .map(|(a, c)| (x[a] - c).powi(2))
                    .sum();
                r2 >= inner_radius_m * inner_radius_m && r2 < radius_m * radius_m
            }
        }
    }
}

/// A face of the domain box.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Hash)]
pub enum Face {
    /// Lower x face.
    #[serde(rename = "x-")]
    XMinus,
    /// Upper x face.
    #[serde(rename = "x+")]
    XPlus,
    /// Lower y face.
    #[serde(rename = "y-")]
    YMinus,
    /// Upper y face.
    #[serde(rename = "y+")]
    YPlus,
    /// Lower z face.
    #[serde(rename = "z-")]
    ZMinus,
    /// Upper z face.
    #[serde(rename = "z+")]
    ZPlus,
}

impl Face {
    /// Axis normal to the face.
    pub fn axis(self) -> usize {
        match self {
            Face::XMinus | Face::XPlus => 0,
            Face::YMinus | Face::YPlus => 1,
            Face::ZMinus | Face::ZPlus => 2,
        }
    }

    /// True for the upper face of its axis.
    pub fn is_upper(self) -> bool {
        matches!(self, Face::XPlus | Face::YPlus | Face::ZPlus)
    }

    /// The case-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            Face::XMinus => "x-",
            Face::XPlus => "x+",
            Face::YMinus => "y-",
            Face::YPlus => "y+",
            Face::ZMinus => "z-",
            Face::ZPlus => "z+",
        }
    }
}

/// A wall of fixed ghost particles outside one face of the domain.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// The face: "x-", "x+", "y-", "y+", "z-" or "z+".
    pub face: Face,
    /// Prescribed wall velocity [m/s] (default zero; tangential for a moving lid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_m_s: Option<Vec<f64>>,
    /// Number of particle layers (default ceil(2h/Δx), the kernel support).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<u32>,
}

/// A circular pipe along x, centred in the domain's y–z section, whose wall particles fill the
/// layers outside r = R (3D only). The domain's y and z extents are both the diameter 2R, x is
/// periodic (open boundaries across the section are not built yet), and the case has no
/// `[[wall]]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PipeSpec {
    /// R, the radius of the wall surface [m]: at least 4 spacings.
    pub radius_m: f64,
    /// Axial velocity of the wall [m/s] (default 0; the frame of the Hagen–Poiseuille
    /// reference).
    #[serde(default)]
    pub axial_velocity_m_s: f64,
    /// Number of particle layers beyond r = R (default ceil(2h/Δx), the kernel support).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<u32>,
}

/// Physical model options.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// The flow's velocity scale [m/s]: sets default sound speeds and the Mach check.
    pub reference_velocity_m_s: f64,
    /// Default sound speed = factor × velocity scale (default 10, i.e. Mach 0.1).
    #[serde(default = "default_sound_speed_factor")]
    pub sound_speed_factor: f64,
    /// Gravity shared by all phases [m/s²] (default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<Vec<f64>>,
    /// One sound speed for all phases, from the velocity scale alone (default false). Valid
    /// only where the pressure stays nearly uniform (layered flow driven along the layers,
    /// method.md C.4); otherwise each phase's sound speed also covers the largest pressure
    /// variation, `sqrt(Δp_max/ρ0_k)`.
    #[serde(default)]
    pub shared_sound_speed: bool,
    /// Initial pressure: `uniform` (p_b everywhere, the default) or `hydrostatic` (the weight of
    /// the fluid above each particle under `gravity_m_s2`, density from each phase's EoS).
    #[serde(default)]
    pub initial_pressure: InitialPressure,
    /// Background pressure p_b shared by all phases [Pa] (default 0).
    #[serde(default)]
    pub background_pressure_pa: f64,
    /// Density diffusion (default Zheng–Chen with δ = 0.1).
    #[serde(default)]
    pub density_diffusion: DiffusionSpec,
    /// Pressure-gradient form: `sum`, −(1/ρ_i) Σ (p_i + p_j) ∇W V_j (the default), or
    /// `hu_adams`, the density-weighted pair pressure of Hu & Adams 2006 (method.md C.1).
    #[serde(default)]
    pub pressure_gradient: PressureGradientSpec,
    /// Pressure the pressure gradient takes: `absolute` (p, the default) or `gauge` (p − p_b):
    /// with `gauge` the background pressure keeps its role in the EoS, the walls and the
    /// outlets but adds no force through the kernel sum's zero-order error, which pushes a
    /// particle in proportion to p/ρ_i and so 1000 times harder on a 1:1000 light phase.
    /// `tensile_instability_control` then acts on p − p_b < 0, a large share of the particles.
    #[serde(default)]
    pub momentum_pressure: MomentumPressureSpec,
    /// Tensile-instability control (Sun et al. 2018): a particle with p < 0 uses (p_j − p_i)
    /// instead of (p_i + p_j) (default false).
    #[serde(default)]
    pub tensile_instability_control: bool,
    /// Particle shifting (default: adaptive, method.md D).
    #[serde(default)]
    pub shifting: ShiftingSpec,
    /// In the pressure gradient, continue a cross-phase neighbour's pressure through the
    /// owner's phase to the pair midpoint under gravity, p_j − ½(ρ_i − ρ_j) g·r_ij (default
    /// true; no effect without gravity or with one phase).
    #[serde(default = "default_true")]
    pub hydrostatic_interface: bool,
    /// Show a particle of phase k each neighbour j of another phase with j's pressure
    /// continued through phase k from the interface, p_j + (ρ_j − ρ0_k) |g| z_j, z_j the height
    /// of j above the interface (half a spacing beyond j's nearest phase-k neighbour), instead
    /// of the midpoint continuation of `hydrostatic_interface` (default false; with gravity
    /// and several phases only; see [`crate::boundaries::walls`]).
    #[serde(default)]
    pub interface_extrapolation: bool,
    /// Pair viscosity of cross-phase fluid pairs: `harmonic`, 2 μ_i μ_j/(μ_i + μ_j) (the
    /// default), or `distance_weighted`, the series viscosity (d_i + d_j)/(d_i/μ_i + d_j/μ_j)
    /// with d the particles' distances to the interface (half a spacing beyond the nearest
    /// particle of another phase; see [`crate::physics::viscosity`]).
    #[serde(default)]
    pub interface_viscosity: InterfaceViscositySpec,
    /// The state a cross-phase fluid pair shares: `plain` (u_i − u_j and p_i + p_j, the
    /// default) or `riemann`, the star state of the acoustic Riemann problem between the two
    /// phases' impedances ρ0 c (Rezavand, Zhang & Hu 2020; see
    /// [`crate::physics::interface`]): a light phase then sees the heavy one as a moving wall
    /// under its own pressure, which lets it run at a lower sound speed. Needs
    /// `pressure_gradient = "sum"`.
    #[serde(default)]
    pub interface_state: InterfaceStateSpec,
    /// Turbulence closure: `{ model = "none" }` (the default: laminar, no closure pass) or
    /// `{ model = "delta_les", smagorinsky_constant, diffusivity_constant,
    /// filter_length_ratio }` (method.md G).
    #[serde(default)]
    pub turbulence: TurbulenceSpec,
    /// Wall treatment of the viscous term: `{ kind = "none" }` (the default: the paper's
    /// no-slip walls) or `{ kind = "log_law", von_karman_constant, log_law_intercept }`, the
    /// Spalding wall function of method.md J.4 (needs at least one `[[wall]]`).
    #[serde(default)]
    pub wall_function: WallFunctionSpec,
    /// Wall pressure against an approaching particle: `none` (the default: Adami's
    /// extrapolation alone) or `riemann`, which adds the limited acoustic-Riemann pressure of
    /// the particle's approach speed against its mirror image (Zhang, Hu & Adams 2017; see
    /// [`crate::boundaries::walls`]).
    #[serde(default)]
    pub wall_approach_pressure: WallApproachSpec,
}

/// Wall pressure against an approaching particle.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WallApproachSpec {
    /// Adami's extrapolated pressure alone.
    #[default]
    None,
    /// Plus ρ c U min(3U/c, 1), U = 2 max(0, (u_f − u_w)·n_w).
    Riemann,
}

/// Wall function (method.md J.4; see [`crate::physics::wall_function`]).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallFunctionSpec {
    /// No-slip walls (Adami ghost velocity in the viscous term).
    #[default]
    None,
    /// The wall pairs' viscous term replaced by the shear stress of Spalding's law of the wall.
    LogLaw {
        /// von Kármán constant κ (default 0.41; must lie in
        /// [`VON_KARMAN_RANGE`](crate::physics::wall_function::VON_KARMAN_RANGE), exclusive).
        #[serde(default = "default_von_karman_constant")]
        von_karman_constant: f64,
        /// Log-law intercept B (default 5.2; must lie in
        /// [`LOG_LAW_INTERCEPT_RANGE`](crate::physics::wall_function::LOG_LAW_INTERCEPT_RANGE),
        /// exclusive).
        #[serde(default = "default_log_law_intercept")]
        log_law_intercept: f64,
    },
}

fn default_von_karman_constant() -> f64 {
    crate::physics::wall_function::DEFAULT_VON_KARMAN_CONSTANT
}

fn default_log_law_intercept() -> f64 {
    crate::physics::wall_function::DEFAULT_LOG_LAW_INTERCEPT
}

/// Turbulence closure (method.md G, K.16–17).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum TurbulenceSpec {
    /// Laminar.
    #[default]
    None,
    /// δ-LES-SPH (Antuono et al. 2021): ν_t = (C_S l)² ‖D‖ added to the viscosity, ν_δ =
    /// (C_δ l)² ‖D‖ as the density diffusion's floor (only where density diffusion is on).
    DeltaLes {
        /// C_S (default 0.12).
        #[serde(default = "default_smagorinsky")]
        smagorinsky_constant: f64,
        /// C_δ (default 6).
        #[serde(default = "default_les_diffusivity")]
        diffusivity_constant: f64,
        /// Filter length over the smoothing length, l/h (default 2: the kernel radius).
        #[serde(default = "default_filter_length_ratio")]
        filter_length_ratio: f64,
    },
}

fn default_smagorinsky() -> f64 {
    0.12
}

fn default_les_diffusivity() -> f64 {
    6.0
}

fn default_filter_length_ratio() -> f64 {
    2.0
}

/// Particle shifting, the paper's eq. (2): δr_i = −ξ_i (h²/2) Σ_j [1 + R (W_ij/W(Δx))^n] ∇W_ij V_j.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ShiftingSpec {
    /// `none`, `lind` (ξ = 1), `delta_plus` (ξ = 8 U_max Δt/h) or `adaptive` (the default,
    /// ξ_i = 2A max(|u_i|, ε_u U_ref) Δt/h · f_i^m).
    #[serde(default)]
    pub kind: ShiftingKindSpec,
    /// R (default 0.2).
    #[serde(default = "default_shift_r")]
    pub r: f64,
    /// n, an integer 1..=8 (default 2 as the paper prints; the literature uses 4).
    #[serde(default = "default_shift_exponent")]
    pub exponent: u32,
    /// A of the adaptive coefficient (default 2).
    #[serde(default = "default_shift_velocity_factor")]
    pub velocity_factor: f64,
    /// ε_u: the adaptive coefficient's speed floor as a fraction of the reference velocity
    /// (default 0.1).
    #[serde(default = "default_shift_floor")]
    pub velocity_floor_ratio: f64,
    /// m: exponent of the own-phase kernel fraction f_i (default 1; 0 switches it off).
    #[serde(default = "default_shift_interface_exponent")]
    pub interface_exponent: u32,
    /// Remove the interface-normal component at phase interfaces (default true, method.md D.4).
    #[serde(default = "default_true")]
    pub interface_treatment: bool,
    /// β: the largest shift per step as a fraction of Δx (default 0.1).
    #[serde(default = "default_shift_cap")]
    pub max_displacement_ratio: f64,
    /// Taylor-correct the velocity after the shift (default true).
    #[serde(default = "default_true")]
    pub correct_velocity: bool,
    /// Taylor-correct the pressure, and the density through the EoS (default true).
    #[serde(default = "default_true")]
    pub correct_pressure: bool,
    /// Shift every this many steps (default 1, every step as the paper): the steps between
    /// skip the shifting sums. The Δt-proportional coefficients (`delta_plus`, `adaptive`) take
    /// the steps' time k Δt; the cap `max_displacement_ratio` bounds each shift.
    #[serde(default = "default_shift_interval")]
    pub interval_steps: u32,
    /// Relax each fluid particle's density towards the one its neighbours' volumes imply, over
    /// this time [s] (default none: off; method.md D.7). Continuity and shifting do not keep
    /// Σ V_j W_ij at its lattice value; where a flow deforms the lattice (an entrance flow)
    /// the particles' volumes then stop filling the space they hold.
    #[serde(default)]
    pub volume_relaxation_time_s: Option<f64>,
}

impl Default for ShiftingSpec {
    fn default() -> Self {
        Self {
            kind: ShiftingKindSpec::default(),
            r: default_shift_r(),
            exponent: default_shift_exponent(),
            velocity_factor: default_shift_velocity_factor(),
            velocity_floor_ratio: default_shift_floor(),
            interface_exponent: default_shift_interface_exponent(),
            interface_treatment: true,
            max_displacement_ratio: default_shift_cap(),
            correct_velocity: true,
            correct_pressure: true,
            interval_steps: default_shift_interval(),
            volume_relaxation_time_s: None,
        }
    }
}

fn default_shift_interval() -> u32 {
    1
}
fn default_shift_r() -> f64 {
    0.2
}
fn default_shift_exponent() -> u32 {
    2
}
fn default_shift_velocity_factor() -> f64 {
    2.0
}
fn default_shift_floor() -> f64 {
    0.1
}
fn default_shift_interface_exponent() -> u32 {
    1
}
fn default_shift_cap() -> f64 {
    0.1
}

/// Shifting coefficient.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShiftingKindSpec {
    /// No shifting.
    None,
    /// ξ = 1 (Lind et al. 2012).
    Lind,
    /// ξ = 8 U_max Δt/h (Sun et al. 2017).
    DeltaPlus,
    /// ξ_i = 2A max(|u_i|, ε_u U_ref) Δt/h · f_i^m (method.md D.2).
    #[default]
    Adaptive,
}

/// Pair viscosity of cross-phase fluid pairs.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceViscositySpec {
    /// 2 μ_i μ_j / (μ_i + μ_j).
    #[default]
    Harmonic,
    /// (d_i + d_j) / (d_i/μ_i + d_j/μ_j), d the distance to the interface.
    DistanceWeighted,
}

/// The state a cross-phase fluid pair shares.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceStateSpec {
    /// u_i − u_j in the continuity, p_i + p_j in the pressure gradient.
    #[default]
    Plain,
    /// The impedance-weighted acoustic Riemann star state, with the limited dissipation.
    Riemann,
}

/// Pressure-gradient form.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PressureGradientSpec {
    /// −(1/ρ_i) Σ (p_i + p_j) ∇W V_j.
    #[default]
    Sum,
    /// −(1/m_i) Σ (V_i² + V_j²) p̃_ij ∇W, p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j).
    HuAdams,
}

/// Pressure the pressure gradient takes.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MomentumPressureSpec {
    /// The absolute pressure p.
    #[default]
    Absolute,
    /// The gauge pressure p − p_b.
    Gauge,
}

fn default_sound_speed_factor() -> f64 {
    10.0
}

/// Initial pressure field.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InitialPressure {
    /// p = p_b.
    #[default]
    Uniform,
    /// p = p_b + the weight of the fluid column above (along gravity, bounded axes only).
    Hydrostatic,
}

/// Density diffusion options.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DiffusionSpec {
    /// No diffusion.
    None,
    /// Molteni & Colagrossi δ-SPH on the density, across phases too.
    MolteniColagrossi {
        /// δ (default 0.1).
        #[serde(default = "default_delta")]
        delta: f64,
    },
    /// Zheng & Chen: δ-SPH on the EoS density increment (same phase: δ-SPH; across phases:
    /// pressure), the paper's eq. 1.
    ZhengChen {
        /// δ (default 0.1).
        #[serde(default = "default_delta")]
        delta: f64,
        /// Subtract the hydrostatic pressure difference ρ̄_ij g·r_ji of each pair before
        /// diffusing (default true; no effect without gravity).
        #[serde(default = "default_true")]
        hydrostatic_correction: bool,
    },
}

impl Default for DiffusionSpec {
    fn default() -> Self {
        DiffusionSpec::ZhengChen {
            delta: default_delta(),
            hydrostatic_correction: true,
        }
    }
}

fn default_true() -> bool {
    true
}

fn default_delta() -> f64 {
    crate::physics::density_diffusion::DEFAULT_DELTA
}

/// Time control.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Simulated end time [s].
    pub end_s: f64,
    /// Interval between snapshots [s].
    pub output_interval_s: f64,
    /// Acoustic CFL factor: Δt ≤ factor · h / (c + |u|max) (default 0.25).
    #[serde(default = "default_cfl_acoustic")]
    pub cfl_acoustic: f64,
    /// Viscous factor: Δt ≤ factor · h² / ν (default 0.125).
    #[serde(default = "default_cfl_viscous")]
    pub cfl_viscous: f64,
    /// Body-force factor: Δt ≤ factor · sqrt(h / |a|max) (default 0.25).
    #[serde(default = "default_cfl_force")]
    pub cfl_force: f64,
    /// Damped start (dynamic relaxation): until this time [s] every fluid velocity decays as
    /// exp(−Δt/τ) each step, so the particles settle into the discrete equilibrium without
    /// the acoustic transient of a continuum initial state (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_until_s: Option<f64>,
    /// τ of the damped start [s] (required with `damping_until_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_time_constant_s: Option<f64>,
}

fn default_cfl_acoustic() -> f64 {
    0.25
}
fn default_cfl_viscous() -> f64 {
    0.125
}
fn default_cfl_force() -> f64 {
    0.25
}

/// Performance and precision options.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NumericsSpec {
    /// Re-sort the store in Morton order at the first neighbour rebuild after this many steps
    /// (default 20).
    #[serde(default = "default_sort_interval")]
    pub sort_interval_steps: u32,
    /// Verlet skin as a fraction of the kernel support (default 0.05): rows hold pairs closer
    /// than (1 + skin) · 2h and are rebuilt only when a particle may have moved half the skin
    /// since the last build. 0 rebuilds every step. A larger skin rebuilds less often but
    /// makes every row longer: at h/Δx = 1.5 a skin of 0.1 takes the lattice rows from 28 to 36
    /// neighbours (5 lanes of 8 instead of 4), which cost the 2D Poiseuille step 30 %.
    #[serde(default = "default_skin")]
    pub neighbour_skin_ratio: f64,
}

impl Default for NumericsSpec {
    fn default() -> Self {
        Self {
            sort_interval_steps: default_sort_interval(),
            neighbour_skin_ratio: default_skin(),
        }
    }
}

fn default_sort_interval() -> u32 {
    20
}

fn default_skin() -> f64 {
    0.05
}

/// Health checks run after every step.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HealthSpec {
    /// Largest allowed |ρ/ρ0 − 1| of any fluid particle (default 0.2).
    #[serde(default = "default_density_deviation")]
    pub max_density_deviation: f64,
    /// Stop when a fluid-like particle is beyond the face of a wall (default true). Off, the
    /// run goes on and only the open-boundary validation counts the crossings.
    #[serde(default = "default_true")]
    pub stop_on_wall_penetration: bool,
    /// Largest allowed |N/N0 − 1| of the fluid-like particle count of an open-boundary case
    /// (N0 the count at step 0; default 0.1). A healthy run drifts by about 1 %; this catches
    /// an outlet draining the domain or an inlet flooding it.
    #[serde(default = "default_count_drift")]
    pub max_particle_count_drift: f64,
    /// Largest allowed Mach number |u|/c of any fluid-like particle, c its phase's sound
    /// speed (default 1: ten times the design Mach number 0.1 of the sound speeds, room for a
    /// flow carried along by moving walls): a flow beyond it is no longer weakly
    /// compressible, whatever its densities say. A wall faster than this in the phase of the
    /// smallest sound speed is refused.
    #[serde(default = "default_max_mach")]
    pub max_mach_number: f64,
}

impl Default for HealthSpec {
    fn default() -> Self {
        Self {
            max_density_deviation: default_density_deviation(),
            stop_on_wall_penetration: true,
            max_particle_count_drift: default_count_drift(),
            max_mach_number: default_max_mach(),
        }
    }
}

fn default_max_mach() -> f64 {
    1.0
}

fn default_density_deviation() -> f64 {
    0.2
}

fn default_count_drift() -> f64 {
    0.1
}

/// Reference solutions.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ValidationSpec {
    /// Body-force-driven flow between walls on the y faces, flow along x, started from rest
    /// (transient series solution, method.md I.2).
    Poiseuille {
        /// Output times at or after this are judged against the steady-state tolerance [s].
        steady_from_s: f64,
    },
    /// Body-force-driven flow in a `[pipe]` along x, started from rest (the Bessel-series
    /// solution, method.md I.2), compared on the radially binned profile.
    HagenPoiseuille {
        /// Output times at or after this are judged against the steady-state tolerance [s].
        steady_from_s: f64,
    },
    /// Two phases layered in a `[pipe]` along x, the first below a flat interface normal to y,
    /// each driven by its own body force, compared per phase with the section's Stokes
    /// solution on a fine grid (method.md I.2): profiles over the section and flow rates.
    StratifiedPipe {
        /// Output times at or after this are judged against the steady tolerance [s].
        steady_from_s: f64,
        /// Height h of the interface above the pipe's bottom [m] (0 < h < 2R).
        interface_height_m: f64,
    },
    /// Two-phase co-current flow between walls on the y faces, flow along x (the first two
    /// phases; method.md I.1), compared with the steady solution.
    CoCurrent {
        /// Output times at or after this are judged against the steady tolerance [s].
        steady_from_s: f64,
        /// Where the phases sit.
        layout: CoCurrentLayout,
    },
    /// A channel with open boundaries (`[open_boundary]`): the velocity profile at the
    /// outflow threshold against `reference`, the mass balance between inflow and outflow,
    /// the particle count and wall crossings. Judged over the steady window.
    InflowOutflow {
        /// Start of the steady window [s].
        steady_from_s: f64,
        /// The profile expected at the outflow threshold.
        reference: OpenReferenceSpec,
    },
    /// Two layers at rest in a closed box under gravity along −y (method.md I.3): the heavier of
    /// the first two phases below `interface_height_m`, the lighter above. Judged at the end.
    Hydrostatic {
        /// Interface height above the lower wall [m].
        interface_height_m: f64,
    },
}

/// Profile expected at the outflow threshold of an open channel.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "profile", rename_all = "snake_case", deny_unknown_fields)]
pub enum OpenReferenceSpec {
    /// Developed plane Poiseuille flow, 6 U_b η (1 − η), with the bulk velocity U_b that
    /// carries the inflow's mass flux at the threshold's mean density.
    Poiseuille,
    /// Two stacked layers driven by their body forces (method.md I.1): the first two phases,
    /// the first below `interface_height_m` (above the lower wall).
    Stacked {
        /// Interface height above the lower wall [m].
        interface_height_m: f64,
    },
    /// A turbulent channel (method.md J.2, J.3): the time-averaged profile against the power
    /// law and the log law, the mean pressure gradient and U_c/U_b against Dean's
    /// correlations, reported as ratios in `summary.json`'s `turbulence_reference` block
    /// rather than checked (the Poiseuille profile and the flow-through count are not
    /// applied). U_b from the measured mass flux, ν of the first phase.
    TurbulentChannel {
        /// Power-law exponent n, u = U_c (y/δ)^(1/n) (default 1/sqrt(4 C_f) with Dean's C_f;
        /// must lie in [`TURBULENT_EXPONENT_RANGE`]).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        exponent: Option<f64>,
    },
    /// Developed turbulent flow in a smooth round pipe (method.md J.5; a `[pipe]` only): the
    /// time-averaged radial profile at the outflow threshold against the power law and the
    /// log law, the mean pressure gradient and the centre velocity against Prandtl's friction
    /// law, reported as ratios in `summary.json`'s `open_boundary.turbulent_pipe_reference`
    /// block rather than checked (no profile check, no flow-through requirement; the mass
    /// balance, count and wall checks stay). U_b from the measured mass flux, ν of the first
    /// phase.
    TurbulentPipe {
        /// Power-law exponent n, u = U_c ((R − r)/R)^(1/n) (default 1/√f with Prandtl's f;
        /// must lie in [`TURBULENT_EXPONENT_RANGE`]).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        exponent: Option<f64>,
    },
}

/// Accepted power-law exponents n of a turbulent channel reference (n = 7 near Re = 1e5,
/// 9.3 at 4e5; below 2 or above 20 it no longer describes a turbulent mean profile).
pub const TURBULENT_EXPONENT_RANGE: (f64, f64) = (2.0, 20.0);

/// Layout of a co-current reference.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "geometry", rename_all = "snake_case", deny_unknown_fields)]
pub enum CoCurrentLayout {
    /// The first phase below `interface_height_m` (above the lower wall), the second above.
    Stacked {
        /// Interface height above the lower wall [m].
        interface_height_m: f64,
    },
    /// The first phase in the core |y − centre| < `core_half_width_m`, the second in the films.
    CoreAnnular {
        /// Half width of the core [m].
        core_half_width_m: f64,
    },
}

/// Output options.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Write particle snapshots (default true).
    #[serde(default = "yes")]
    pub snapshots: bool,
    /// Write charts of the validation (default true).
    #[serde(default = "yes")]
    pub charts: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            snapshots: true,
            charts: true,
        }
    }
}

fn yes() -> bool {
    true
}

/// Open boundaries along +x (method.md F.1): the domain's x range is cut into
/// `inflow zone | buffer | fluid | outflow zone`, the outlet being the domain's upper x face.
/// Walls on the y (and z) faces run the full length; the x faces carry no wall and x is not
/// periodic.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OpenBoundarySpec {
    /// Layers of inflow particles (default ceil(2h/Δx) + 1, method.md K.10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inflow_layers: Option<u32>,
    /// Buffer length [m] (default 20 Δx, method.md K.11); at least the kernel support 2h.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_length_m: Option<f64>,
    /// Outflow zone length [m] (default the smallest whole number of spacings ≥ 2h + 2Δx,
    /// method.md F.5); at least 2h + 2Δx.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outflow_length_m: Option<f64>,
    /// Initial velocity of the fluid: `fill` (the fill regions' velocities, the default) or
    /// `inflow_profile` (the inflow profile at t = 0 everywhere, a developed start).
    #[serde(default)]
    pub initial_velocity: InitialVelocitySpec,
    /// What enters.
    pub inflow: InflowSpec,
    /// Relaxation in the buffer.
    #[serde(default)]
    pub buffer: BufferSpec,
    /// Treatment of the outflow zone.
    #[serde(default)]
    pub outflow: OutflowSpec,
}

/// Initial velocity of an open-boundary case.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum InitialVelocitySpec {
    /// The fill regions' velocities.
    #[default]
    Fill,
    /// The inflow profile at t = 0 everywhere.
    InflowProfile,
}

/// The prescribed inflow: u(y, t) along +x, p(y, t), and the phase map α(y).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InflowSpec {
    /// Axial velocity profile over the section.
    pub velocity: VelocityProfileSpec,
    /// Time factor multiplying the velocity profile (default constant 1).
    #[serde(default)]
    pub time_function: TimeFunctionSpec,
    /// Inflow pressure (default extrapolated from the fluid, method.md F.2 / K.21).
    #[serde(default)]
    pub pressure: InflowPressureSpec,
    /// What the inlet does to an acoustic wave arriving from the fluid (default
    /// `reflecting`, the prescribed velocity held).
    #[serde(default)]
    pub acoustics: InflowAcousticsSpec,
    /// Phase bands over y (first match wins); none: the first phase everywhere. A recycled
    /// inflow particle takes the phase of the band at its height (method.md K.22).
    #[serde(rename = "phase", default)]
    pub phases: Vec<PhaseBandSpec>,
}

/// An axial velocity profile over the open boundary's section: a channel of height H (walls
/// at y = y0 and y0 + H, η = (y − y0)/H) or a pipe of radius R (ρ = r/R from its axis).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "profile", rename_all = "snake_case", deny_unknown_fields)]
pub enum VelocityProfileSpec {
    /// u = U.
    Uniform {
        /// U [m/s].
        velocity_m_s: f64,
    },
    /// The developed laminar profile with bulk velocity U: plane Poiseuille u = 6 U η (1 − η)
    /// in a channel, Hagen–Poiseuille u = 2 U (1 − ρ²) in a pipe.
    Parabolic {
        /// Bulk (mean) velocity U [m/s].
        mean_velocity_m_s: f64,
    },
    /// u = U_c (1 − |2η − 1|)^(1/n) in a channel (U_c = U (n + 1)/n), U_c (1 − ρ)^(1/n) in a
    /// pipe (U_c = U (n + 1)(2n + 1)/(2n²)), U_c from the bulk velocity U.
    PowerLaw {
        /// Bulk velocity U [m/s].
        mean_velocity_m_s: f64,
        /// n (default 7).
        #[serde(default = "default_power_law_exponent")]
        exponent: f64,
    },
    /// Law of the wall from the nearest wall: u⁺ = y⁺ for y⁺ < 11.06, (1/κ) ln y⁺ + B above
    /// (κ = 0.41, B = 5.2), with u_τ chosen so the bulk velocity over the section is U (ν of
    /// the first inflow phase).
    LogLaw {
        /// Bulk velocity U [m/s].
        mean_velocity_m_s: f64,
    },
    /// A uniform velocity per phase band: each `[[open_boundary.inflow.phase]]` band gives its
    /// `velocity_m_s` (a stratified inflow, phase and velocity per layer).
    Layers,
    /// Piecewise linear through points (y [m], u [m/s]) with increasing y, held constant
    /// beyond the ends: inline `points`, or a CSV `file` (two columns y_m,u_m_s; a header line
    /// is allowed; the path is relative to the case file).
    Table {
        /// Inline points.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        points: Option<Vec<[f64; 2]>>,
        /// CSV file.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        file: Option<String>,
    },
    /// Bilinear over a grid of (y, z) nodes, held constant beyond its edges (3D only). The
    /// nodes lie within the section's bounding box (a pipe's nodes outside its circle only
    /// serve the interpolation next to the wall).
    Grid {
        /// Node heights, strictly increasing [m].
        y_m: Vec<f64>,
        /// Node z, strictly increasing [m].
        z_m: Vec<f64>,
        /// u at the nodes, one row per y node holding one value per z node [m/s].
        u_m_s: Vec<Vec<f64>>,
    },
}

fn default_power_law_exponent() -> f64 {
    7.0
}

/// A factor f(t) multiplying the inflow velocity.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeFunctionSpec {
    /// f = 1.
    #[default]
    Constant,
    /// f = min(t/T, 1) smoothed: ½(1 − cos(π t/T)) for t < T.
    Ramp {
        /// T [s].
        duration_s: f64,
    },
    /// f = 1 + a sin(2π t/T).
    Sinusoid {
        /// a (|a| < 1: the inflow never reverses).
        amplitude_ratio: f64,
        /// T [s].
        period_s: f64,
    },
    /// Piecewise linear through (t [s], f) points with increasing t, held beyond the ends.
    Table {
        /// Points.
        points: Vec<[f64; 2]>,
    },
}

/// Inflow pressure.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InflowPressureSpec {
    /// Mirrored first-order interpolation from the fluid (Tafuni 2018), zeroth order where
    /// the fluid support is too thin.
    #[default]
    Extrapolated,
    /// p = p_b + gauge.
    Uniform {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
    },
}

/// The inlet's acoustic behaviour (see `boundaries::open`).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InflowAcousticsSpec {
    /// The prescribed velocity is held: an arriving wave is reflected whole.
    #[default]
    Reflecting,
    /// The inflow and buffer velocity targets become u(y, t) − (p − p̄)/Z (a characteristic
    /// inlet: the incoming Riemann invariant is held, an arriving wave leaves), Z the
    /// largest ρ0_k c_k over the phases, p̄ the inflow plane's pressure averaged over
    /// `mean_time_s`. Needs the extrapolated inflow pressure.
    Absorbing {
        /// Time constant of the running mean p̄ [s]: longer than the acoustic periods to
        /// absorb, shorter than the run.
        mean_time_s: f64,
    },
}

/// A band of the inflow phase map.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhaseBandSpec {
    /// Phase name.
    pub phase: String,
    /// Lower y of the band [m].
    pub lower_m: f64,
    /// Upper y of the band [m].
    pub upper_m: f64,
    /// The band's uniform axial velocity [m/s] (only with `velocity = { profile = "layers" }`,
    /// which needs it on every band).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_m_s: Option<f64>,
}

/// Buffer relaxation (method.md F.3).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BufferSpec {
    /// α0 of the velocity relaxation u ← u + α (u_target − u) (default 1).
    #[serde(default = "default_velocity_relaxation")]
    pub velocity_relaxation: f64,
    /// Spatial ramp of α: `quadratic`, α = α0 ((x_b1 − x)/L_buf)², zero at the buffer
    /// threshold (the default), or `none`.
    #[serde(default)]
    pub velocity_ramp: VelocityRampSpec,
    /// Relax the transverse velocity components towards zero as well (Zhang et al. 2023
    /// relax the whole vector; default true). `false` relaxes u_x only and leaves the
    /// transverse velocity of a developing flow free.
    #[serde(default = "default_true")]
    pub relax_transverse_velocity: bool,
    /// Density relaxation, the paper's eq. (3) (default `time_constant`).
    #[serde(default)]
    pub density_relaxation: DensityRelaxationSpec,
    /// Spatial ramp of the density relaxation: `quadratic` scales its rate 1 − κ by
    /// ((x_b1 − x)/L_buf)², like the velocity's α (the default), or `none` (the paper's
    /// uniform κ). Where the velocity is no longer imposed, a density held at ρ_ref while the
    /// flow compresses or expands gives particles volumes m/ρ that no longer match their
    /// spacing; the ramp keeps the two consistent at the hand-over.
    #[serde(default)]
    pub density_ramp: VelocityRampSpec,
}

impl Default for BufferSpec {
    fn default() -> Self {
        Self {
            velocity_relaxation: default_velocity_relaxation(),
            velocity_ramp: VelocityRampSpec::default(),
            relax_transverse_velocity: true,
            density_relaxation: DensityRelaxationSpec::default(),
            density_ramp: VelocityRampSpec::default(),
        }
    }
}

fn default_velocity_relaxation() -> f64 {
    1.0
}

/// Spatial ramp of a buffer relaxation.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum VelocityRampSpec {
    /// α = α0 ((x_b1 − x)/L_buf)².
    #[default]
    Quadratic,
    /// α = α0.
    None,
}

/// ρ ← κ ρ + (1 − κ) ρ_ref in the buffer, after every step.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DensityRelaxationSpec {
    /// No density relaxation.
    Off,
    /// κ fixed per step.
    PerStep {
        /// κ in (0, 1].
        kappa: f64,
        /// What the relaxation keeps (default `mass`).
        #[serde(default)]
        keep: RelaxationKeepsSpec,
        /// What ρ relaxes towards (default `local`).
        #[serde(default)]
        target: RelaxationTargetSpec,
    },
    /// κ = exp(−Δt/τ), τ = ratio · h / c_max (method.md K.4; Δt-independent).
    TimeConstant {
        /// τ c_max / h (default 20).
        #[serde(default = "default_relaxation_ratio")]
        ratio: f64,
        /// What the relaxation keeps (default `mass`).
        #[serde(default)]
        keep: RelaxationKeepsSpec,
        /// What ρ relaxes towards (default `local`).
        #[serde(default)]
        target: RelaxationTargetSpec,
    },
}

impl Default for DensityRelaxationSpec {
    fn default() -> Self {
        DensityRelaxationSpec::TimeConstant {
            ratio: default_relaxation_ratio(),
            keep: RelaxationKeepsSpec::default(),
            target: RelaxationTargetSpec::default(),
        }
    }
}

/// What the buffer's density relaxation keeps fixed.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RelaxationKeepsSpec {
    /// The particle mass (the paper's eq. 3; the default).
    #[default]
    Mass,
    /// The particle volume m/ρ: the mass follows the density.
    Volume,
}

/// What the buffer's density relaxes towards.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RelaxationTargetSpec {
    /// The local mean: the density of the kernel-weighted (Shepard) mean pressure of the
    /// particle and its fluid-like neighbours, through its phase's EoS (the default). Damps
    /// the fluctuation, keeps the mean level and gradient the flow sets.
    #[default]
    Local,
    /// The reference density ρ_ref = EoS⁻¹(p_in) of the inflow pressure of the particle's
    /// lattice row (method.md F.3): the prescribed pressure, or the extrapolated one taken at the
    /// inflow plane. A pinned buffer fights the pressure level the velocity inlet and the
    /// frozen outflow set: the channel fills or drains (measured in docs/notebook/open_boundaries.md).
    Reference,
}

fn default_relaxation_ratio() -> f64 {
    20.0
}

/// Outflow zone options (method.md F.4–F.6).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutflowSpec {
    /// Damping of the axial shift in the outflow zone, the paper's eq. (4): `paper`
    /// (χ = L_out/L_fluid, the default), `continuous` (χ = 1) or `off`.
    #[serde(default)]
    pub shifting_damping: ShiftingDampingSpec,
    /// The density outflow particles carry: `{ kind = "frozen" }` (the default, the paper),
    /// `{ kind = "uniform", gauge_pa }` (a pressure outlet), `relaxed` or `extrapolated`.
    #[serde(default)]
    pub pressure: OutflowPressureSpec,
    /// The velocity outflow particles move with: `frozen` (the default, the paper: the one
    /// each had at the threshold) or `extrapolated` (every step, the fluid's, continued to
    /// the threshold by the mirrored first-order extrapolation).
    #[serde(default)]
    pub velocity: OutflowVelocitySpec,
}

/// Outflow velocity (method.md F.4).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum OutflowVelocitySpec {
    /// The velocity each particle had at the outflow threshold.
    #[default]
    Frozen,
    /// The fluid's velocity at the threshold, every step.
    Extrapolated,
}

/// Outflow pressure (method.md F.4).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum OutflowPressureSpec {
    /// Each particle keeps the density it had at the outflow threshold (the paper). With a
    /// velocity inlet nothing then fixes the pressure level, and it drifts.
    #[default]
    Frozen,
    /// A pressure outlet: a particle crossing the outflow threshold takes the density of
    /// p = p_b + gauge (its mass kept), which references the level of the whole channel.
    Uniform {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
        /// Each phase k takes only ρ0_k / ρ0_max of the step: see `density_weighted` of
        /// `relaxed`.
        #[serde(default)]
        density_weighted: bool,
    },
    /// A partially reflecting outlet: a particle crossing the outflow threshold takes the
    /// density of p_own + weight (p_b + gauge − p_own), its mass kept. `weight` in (0, 1]
    /// (1 is `uniform`) is the part of each outgoing acoustic wave reflected and of the step
    /// between the fluid's level and the outlet's taken at once.
    Relaxed {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
        /// Weight w in (0, 1].
        weight: f64,
        /// Each phase k takes only w ρ0_k / ρ0_max of the step. A step Δp accelerates a phase
        /// to about sqrt(2Δp/ρ0_k); so weighted, every phase sees the heaviest one's scale
        /// (measured at 1:100, D/dx = 50: 2.26 U_in against the full step's 2.34, no gain).
        #[serde(default)]
        density_weighted: bool,
    },
    /// Every step, each outflow particle takes the density of p_f + weight (p_b + gauge −
    /// p_f), p_f the fluid's pressure extrapolated to the outflow threshold (mirrored, first
    /// order, as at the inflow). `weight` in [0, 1]: 0 is a zero-gradient outlet, which
    /// leaves the level free; a small weight pulls it towards p_b.
    Extrapolated {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
        /// Weight w in [0, 1].
        weight: f64,
        /// Each phase k takes only w ρ0_k / ρ0_max of the offset.
        #[serde(default)]
        density_weighted: bool,
    },
}

/// Outflow shifting damping.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShiftingDampingSpec {
    /// δr_x ← δr_x χ ((x_max − x)/L_out)², χ = L_out/L_fluid.
    #[default]
    Paper,
    /// The same with χ = 1.
    Continuous,
    /// No damping.
    Off,
}

/// Shared-memory coupling with a partner process over iceoryx2 (`interfaces/README.md`): the
/// partner prescribes the inflow, reads the outflow, or both, window by window.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    /// The `<case>` part of every service name `pipesph/<case>/v1/<channel>` (default: the
    /// case name); 1 to 64 characters from `A-Z a-z 0-9 _ - .`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub service: Option<String>,
    /// What the partner does: `inlet_provider`, `outlet_consumer` or `both`.
    pub role: CouplingRoleSpec,
    /// `lock_step` (the partner leads, the solver waits for each window's inflow; the
    /// default), `parallel` (each side uses the other's previous window) or `free_running`
    /// (the solver never waits and uses the newest inflow).
    #[serde(default)]
    pub sync: CouplingSyncSpec,
    /// Window length [s]: data are exchanged at every window end.
    pub window_s: f64,
    /// How long the solver waits for a partner's handshake [s] (default 120).
    #[serde(default = "default_handshake_timeout_s")]
    pub handshake_timeout_s: f64,
    /// How long the solver waits for one window's data before the partner counts as lost [s]
    /// (default 300).
    #[serde(default = "default_window_timeout_s")]
    pub window_timeout_s: f64,
    /// What happens when the partner is lost: `abort` (final snapshot and summary, exit
    /// non-zero; the default), `hold` (carry on with the last inflow, flagged in the output)
    /// or `wait` (keep waiting, a warning every window timeout).
    #[serde(default)]
    pub on_partner_loss: PartnerLossSpec,
    /// Most points an inflow profile may have (default 1024).
    #[serde(default = "default_coupling_max_points")]
    pub max_points: u32,
    /// Coordinate of the outflow profile the solver publishes: `y_over_d` (the lattice rows
    /// across y, the default) or, in a `[pipe]`, `r_over_r` (rings of Δx about its axis) or
    /// `yz_over_d` (square cells of Δx across its section). The services' `pipesph.coord`
    /// attribute names it.
    #[serde(default)]
    pub outflow_coordinate: OutflowCoordinateSpec,
}

/// Coordinate of a coupled run's outflow profile.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum OutflowCoordinateSpec {
    /// y/D over the lattice rows across y (a pipe's rows are chords of its section).
    #[default]
    YOverD,
    /// r/R over rings about a pipe's axis (axisymmetric).
    ROverR,
    /// (y, z)/D over square cells of Δx across a pipe's section (those whose centre lies
    /// inside it).
    YzOverD,
}

/// What the coupled partner does.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CouplingRoleSpec {
    /// It prescribes the inflow.
    InletProvider,
    /// It reads the outflow.
    OutletConsumer,
    /// Both.
    Both,
}

/// Synchronisation of a coupled run.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CouplingSyncSpec {
    /// Serial explicit, the partner leads.
    #[default]
    LockStep,
    /// Parallel explicit.
    Parallel,
    /// The solver never waits.
    FreeRunning,
}

/// What the solver does when the partner is lost.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PartnerLossSpec {
    /// Stop: final snapshot, summary with the diagnosis, exit non-zero.
    #[default]
    Abort,
    /// Carry on with the last inflow data, flagged in the output.
    Hold,
    /// Keep waiting, with a warning every window timeout.
    Wait,
}

fn default_handshake_timeout_s() -> f64 {
    120.0
}

fn default_window_timeout_s() -> f64 {
    300.0
}

fn default_coupling_max_points() -> u32 {
    1024
}
