//! Resolution: from what the user wrote to every derived quantity, checked.
//!
//! * h = ratio · Δx, support 2h; wall layers default to ceil(2h/Δx).
//! * Sound speed per phase: given, or `sound_speed_factor · U` with the velocity scale
//!   `U = max(U_ref, sqrt(|g_k · e_a| H_a))` over the bounded axes a (not an open boundary's x;
//!   hydrostatic pressure, method.md C.4); the Mach number `U / c_k` must not exceed 0.1.
//! * Time-step limits (method.md C.5): acoustic `C_a h/(c_max + U)`, viscous `C_v h²/ν_max`, body
//!   force `C_f sqrt(h/|g|max)`; the run recomputes the first and last from the state each step.
//! * Domain: each bounded axis at least one kernel support long; each periodic axis at least
//!   two supports (minimum image) and an integer number of spacings (the lattice must tile the
//!   period without a seam).

use super::schema::{
    AxisSpec, CaseFile, CoCurrentLayout, DiffusionSpec, EosSpec, Face, OpenReferenceSpec,
    RegionSpec, ValidationSpec,
};
use super::CaseError;
use crate::kernels::WendlandC2;
use std::path::{Path, PathBuf};

/// Largest Mach number of a weakly-compressible phase.
pub const MAX_MACH: f64 = 0.1;
/// Most wall layers: the kernel support needs at most ceil(2 · 2.5) = 5.
pub const MAX_WALL_LAYERS: usize = 64;
/// Relative tolerance for "an integer number of spacings".
const LATTICE_FIT_TOLERANCE: f64 = 1e-6;

/// A phase with its derived constants.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedPhase {
    /// Name.
    pub name: String,
    /// ρ0 [kg/m^3].
    pub rest_density_kg_m3: f64,
    /// μ [Pa s].
    pub dynamic_viscosity_pa_s: f64,
    /// c [m/s].
    pub sound_speed_m_s: f64,
    /// Velocity scale used for the Mach number [m/s].
    pub velocity_scale_m_s: f64,
    /// Mach number U/c.
    pub mach: f64,
    /// Equation of state.
    pub eos: EosSpec,
    /// Total body acceleration of the phase (gravity + own driving) [m/s²].
    pub body_acceleration_m_s2: Vec<f64>,
}

/// The time-step limits at the start of a run [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepLimits {
    /// Acoustic CFL limit.
    pub acoustic_s: f64,
    /// Viscous limit.
    pub viscous_s: f64,
    /// Body-force limit (infinite without body force).
    pub force_s: f64,
}

impl TimeStepLimits {
    /// The smallest limit.
    pub fn min(&self) -> f64 {
        self.acoustic_s.min(self.viscous_s).min(self.force_s)
    }

    /// Name of the limiting criterion.
    pub fn limiting(&self) -> &'static str {
        let m = self.min();
        if m == self.acoustic_s {
            "acoustic"
        } else if m == self.viscous_s {
            "viscous"
        } else {
            "body force"
        }
    }
}

/// A case with every derived quantity computed and checked.
#[derive(Clone, Debug)]
pub struct ResolvedCase {
    /// The case as run: defaults filled in, overrides applied.
    pub file: CaseFile,
    /// Where it was read from.
    pub source: PathBuf,
    /// 2 or 3.
    pub dimension: usize,
    /// Δx [m].
    pub dx_m: f64,
    /// h [m].
    pub h_m: f64,
    /// Kernel support 2h [m].
    pub support_m: f64,
    /// Domain lower corner [m].
    pub lower_m: Vec<f64>,
    /// Domain upper corner [m].
    pub upper_m: Vec<f64>,
    /// Periodic axes.
    pub periodic: Vec<bool>,
    /// Phases.
    pub phases: Vec<ResolvedPhase>,
    /// Wall layers per face, in `file.walls` order.
    pub wall_layers: Vec<usize>,
    /// Initial time-step limits.
    pub time_step: TimeStepLimits,
    /// Estimated number of steps to the end time.
    pub steps_estimate: u64,
    /// Estimated number of particles: lattice sites of the box grown by the wall layers.
    pub particles_estimate: f64,
    /// Estimated memory of the run [bytes].
    pub memory_estimate_bytes: f64,
    /// The size limits the case was checked against.
    pub limits: super::limits::Limits,
    /// Open boundaries, if the case has them.
    pub open: Option<crate::boundaries::open::OpenBoundary>,
    /// Coupling with a partner process, if the case has it.
    pub coupling: Option<crate::coupling::CouplingConfig>,
}

impl ResolvedCase {
    /// The (y, z) of a `[pipe]`'s axis: the centre of the domain's y–z section [m].
    pub fn pipe_axis_m(&self) -> [f64; 2] {
        pipe_axis_m(&self.lower_m, &self.upper_m)
    }

    /// The x velocity of the wall on the y− face [m/s] (0 without one): the frame of a channel
    /// reference, whose walls [`resolve`] has checked move together.
    pub fn channel_wall_velocity_m_s(&self) -> f64 {
        self.file
            .walls
            .iter()
            .find(|w| w.face == Face::YMinus)
            .and_then(|w| w.velocity_m_s.as_ref())
            .map_or(0.0, |v| v[0])
    }
}

/// The channel walls' common velocity, or an error naming them when the y− and y+ walls of a
/// channel reference move differently: the reference solutions hold in the walls' frame.
fn check_walls_move_together(f: &Path, file: &CaseFile) -> Result<(), CaseError> {
    let velocity = |face: Face| {
        file.walls
            .iter()
            .position(|w| w.face == face)
            .map(|k| (k, file.walls[k].velocity_m_s.clone().unwrap_or_default()))
    };
    if let (Some((lo, v_lo)), Some((hi, v_hi))) = (velocity(Face::YMinus), velocity(Face::YPlus)) {
        if v_lo != v_hi {
            return Err(invalid(
                f,
                format!("wall[{hi}].velocity_m_s"),
                format!(
                    "the reference holds in the walls' frame: the y+ wall must move with the y- \
                     wall (wall[{lo}].velocity_m_s = {v_lo:?}), got {v_hi:?}"
                ),
            ));
        }
    }
    Ok(())
}

fn invalid(file: &Path, key: impl Into<String>, message: impl Into<String>) -> CaseError {
    CaseError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        message: message.into(),
    }
}

/// Ranges of the δ-LES constants (method.md G): positive, and well inside what the closure's
/// derivation allows (C_S ≈ 0.1–0.2, C_δ of order 1–10, l of order h).
fn check_turbulence(f: &Path, t: &crate::case::schema::TurbulenceSpec) -> Result<(), CaseError> {
    use crate::case::schema::TurbulenceSpec;
    let TurbulenceSpec::DeltaLes {
        smagorinsky_constant,
        diffusivity_constant,
        filter_length_ratio,
    } = *t
    else {
        return Ok(());
    };
    let ranges: [(&str, f64, f64); 3] = [
        (
            "physics.turbulence.smagorinsky_constant",
            smagorinsky_constant,
            1.0,
        ),
        (
            "physics.turbulence.diffusivity_constant",
            diffusivity_constant,
            100.0,
        ),
        (
            "physics.turbulence.filter_length_ratio",
            filter_length_ratio,
            4.0,
        ),
    ];
    for (key, v, hi) in ranges {
        if !(v.is_finite() && v > 0.0 && v <= hi) {
            return Err(invalid(f, key, format!("must lie in (0, {hi}], got {v}")));
        }
    }
    Ok(())
}

/// The wall function needs walls, and constants inside the ranges of
/// [`crate::physics::wall_function`] (exclusive).
fn check_wall_function(
    f: &Path,
    spec: &crate::case::schema::WallFunctionSpec,
    walls: usize,
) -> Result<(), CaseError> {
    use crate::case::schema::WallFunctionSpec;
    use crate::physics::wall_function::{LOG_LAW_INTERCEPT_RANGE, VON_KARMAN_RANGE};
    let WallFunctionSpec::LogLaw {
        von_karman_constant,
        log_law_intercept,
    } = *spec
    else {
        return Ok(());
    };
    if walls == 0 {
        return Err(invalid(
            f,
            "physics.wall_function",
            "a wall function needs at least one [[wall]] or a [pipe]; the case has none (use kind = \"none\")",
        ));
    }
    for (key, v, (lo, hi)) in [
        (
            "physics.wall_function.von_karman_constant",
            von_karman_constant,
            VON_KARMAN_RANGE,
        ),
        (
            "physics.wall_function.log_law_intercept",
            log_law_intercept,
            LOG_LAW_INTERCEPT_RANGE,
        ),
    ] {
        if !(v.is_finite() && v > lo && v < hi) {
            return Err(invalid(
                f,
                key,
                format!("must lie in ({lo}, {hi}), got {v}"),
            ));
        }
    }
    Ok(())
}

/// `riemann` replaces the `sum` form's pair pressure (method.md C.6), so it needs that form.
fn check_interface_state(
    f: &Path,
    physics: &crate::case::schema::PhysicsSpec,
) -> Result<(), CaseError> {
    use crate::case::schema::{InterfaceStateSpec, PressureGradientSpec};
    if physics.interface_state == InterfaceStateSpec::Riemann
        && physics.pressure_gradient != PressureGradientSpec::Sum
    {
        return Err(invalid(
            f,
            "physics.interface_state",
            "\"riemann\" replaces the pair pressure of the \"sum\" pressure gradient; \
             set physics.pressure_gradient = \"sum\" or interface_state = \"plain\"",
        ));
    }
    Ok(())
}

/// The longest shifting interval a case may ask for [steps]: twice the longest measured (8,
/// docs/performance.md "Shifting every k steps"); beyond it nothing is known.
const MAX_SHIFT_INTERVAL_STEPS: u32 = 16;

/// Ranges of the shifting constants (method.md D): each must keep the shift a small, bounded
/// regularisation.
fn check_shifting(f: &Path, s: &crate::case::schema::ShiftingSpec) -> Result<(), CaseError> {
    let ranges: [(&str, f64, f64, f64); 4] = [
        ("physics.shifting.r", s.r, 0.0, 10.0),
        (
            "physics.shifting.velocity_factor",
            s.velocity_factor,
            0.0,
            100.0,
        ),
        (
            "physics.shifting.velocity_floor_ratio",
            s.velocity_floor_ratio,
            0.0,
            10.0,
        ),
        (
            "physics.shifting.max_displacement_ratio",
            s.max_displacement_ratio,
            0.0,
            0.5,
        ),
    ];
    for (key, v, lo, hi) in ranges {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(invalid(
                f,
                key,
                format!("must lie in [{lo}, {hi}], got {v}"),
            ));
        }
    }
    if s.max_displacement_ratio == 0.0 {
        return Err(invalid(
            f,
            "physics.shifting.max_displacement_ratio",
            "must be positive (use kind = \"none\" to switch shifting off)",
        ));
    }
    if !(1..=8).contains(&s.exponent) {
        return Err(invalid(
            f,
            "physics.shifting.exponent",
            format!("must be an integer in 1..=8, got {}", s.exponent),
        ));
    }
    if s.interface_exponent > 4 {
        return Err(invalid(
            f,
            "physics.shifting.interface_exponent",
            format!("must be an integer in 0..=4, got {}", s.interface_exponent),
        ));
    }
    if !(1..=MAX_SHIFT_INTERVAL_STEPS).contains(&s.interval_steps) {
        return Err(invalid(
            f,
            "physics.shifting.interval_steps",
            format!(
                "must be an integer in 1..={MAX_SHIFT_INTERVAL_STEPS}, got {}",
                s.interval_steps
            ),
        ));
    }
    if let Some(t) = s.volume_relaxation_time_s {
        check_positive(f, "physics.shifting.volume_relaxation_time_s", t)?;
        if s.kind == crate::case::schema::ShiftingKindSpec::None {
            return Err(invalid(
                f,
                "physics.shifting.volume_relaxation_time_s",
                "acts on the shifting steps and needs shifting on (kind is \"none\")",
            ));
        }
    }
    Ok(())
}

fn check_positive(file: &Path, key: &str, v: f64) -> Result<(), CaseError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            file,
            key,
            format!("must be a positive finite number, got {v}"),
        ))
    }
}

fn check_vector(file: &Path, key: &str, v: &[f64], d: usize) -> Result<(), CaseError> {
    if v.len() != d {
        return Err(invalid(
            file,
            key,
            format!(
                "needs {d} entries (one per axis of a {d}D case), got {}",
                v.len()
            ),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(invalid(
            file,
            key,
            format!("entries must be finite, got {x}"),
        ));
    }
    Ok(())
}

/// The case name is the default output folder's last component (`runs/<name>`): one plain
/// folder name, never a path that leads elsewhere (`..`, `/x`, `a/b`) or into `runs/` itself.
fn check_name(f: &Path, name: &str) -> Result<(), CaseError> {
    let problem = if name.trim().is_empty() {
        Some("must not be empty".to_string())
    } else if name == "." || name == ".." {
        Some(format!("`{name}` is not a folder name"))
    } else if let Some(c) = name
        .chars()
        .find(|c| matches!(c, '/' | '\\' | ':') || c.is_control())
    {
        Some(format!(
            "must be a plain folder name (it names the output folder runs/<name>), not a path: it holds {c:?}"
        ))
    } else if name.starts_with('.') {
        Some("must not start with `.` (a hidden folder)".to_string())
    } else {
        None
    };
    match problem {
        Some(message) => Err(invalid(f, "name", message)),
        None => Ok(()),
    }
}

/// No wall moves faster than `health.max_mach_number` times the smallest sound speed: the
/// fluid it drags along would stop the run at its first steps (or, without the check, run on
/// as a flow that is no longer weakly compressible).
fn check_wall_speeds(f: &Path, file: &CaseFile, phases: &[ResolvedPhase]) -> Result<(), CaseError> {
    let Some(slowest) = phases
        .iter()
        .min_by(|a, b| a.sound_speed_m_s.total_cmp(&b.sound_speed_m_s))
    else {
        return Ok(());
    };
    let limit = file.health.max_mach_number;
    let mut moving: Vec<(String, f64)> = file
        .walls
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let v = w.velocity_m_s.as_deref().unwrap_or(&[]);
            (
                format!("wall[{k}].velocity_m_s"),
                v.iter().map(|x| x * x).sum::<f64>().sqrt(),
            )
        })
        .collect();
    if let Some(pipe) = &file.pipe {
        moving.push((
            "pipe.axial_velocity_m_s".into(),
            pipe.axial_velocity_m_s.abs(),
        ));
    }
    for (key, speed) in moving {
        let mach = speed / slowest.sound_speed_m_s;
        if mach > limit {
            return Err(invalid(
                f,
                key,
                format!(
                    "the wall's speed {speed:e} m/s is Mach {mach:.3} in phase `{}` (sound speed {:e} m/s), beyond health.max_mach_number = {limit}: raise physics.reference_velocity_m_s, and with it the sound speeds",
                    slowest.name, slowest.sound_speed_m_s
                ),
            ));
        }
    }
    Ok(())
}

/// Resolves and checks a case read from `source`: the sections below in order, so the first
/// problem found is the one reported.
pub fn resolve(mut file: CaseFile, source: &Path) -> Result<ResolvedCase, CaseError> {
    let f = source;
    let d = file.dimension as usize;
    if d != 2 && d != 3 {
        return Err(invalid(f, "dimension", format!("must be 2 or 3, got {d}")));
    }
    check_name(f, &file.name)?;
    let limits = super::limits::resolve(f, &file.limits)?;
    let lattice = resolve_lattice(f, &mut file, d)?;
    let (u_ref, gravity) = check_physics(f, &file, d)?;
    let phases = resolve_phases(f, &mut file, &lattice, u_ref, gravity)?;
    check_fills(f, &file, &phases, d)?;
    let (wall_layers, faces) = resolve_walls(f, &mut file, &lattice)?;
    let pipe_layers = resolve_pipe(f, &mut file, &lattice)?;
    check_wall_function(
        f,
        &file.physics.wall_function,
        file.walls.len() + usize::from(pipe_layers > 0),
    )?;
    check_interface_state(f, &file.physics)?;

    // Particle count of the lattice box grown by the wall layers (an upper bound).
    let Lattice {
        dx,
        ratio,
        h,
        support,
        ..
    } = lattice;
    let particles: f64 = (0..d)
        .map(|a| {
            let grow: usize = file
                .walls
                .iter()
                .zip(&wall_layers)
                .filter(|(w, _)| w.face.axis() == a)
                .map(|(_, l)| *l)
                .sum::<usize>()
                + if a > 0 { 2 * pipe_layers } else { 0 };
            ((lattice.upper[a] - lattice.lower[a]) / dx).round() + grow as f64
        })
        .product();
    let memory =
        crate::memory::run_memory_bytes(particles, d, ratio, file.numerics.neighbour_skin_ratio);
    super::limits::check_size(f, &limits, particles, memory)?;
    check_fill_regions(f, &file, &lattice.lower, &lattice.upper, dx)?;
    check_fills_reach_the_pipe(f, &file, &lattice.lower, &lattice.upper)?;

    let open = resolve_open_boundary(f, &mut file, &lattice, &phases)?;
    check_time_numerics_health(f, &file)?;
    check_wall_speeds(f, &file, &phases)?;
    check_references(f, &file, &lattice, &faces, &phases)?;
    let t = &file.time;
    let time_step = time_step_limits(t, h, &phases);
    let steps = (t.end_s / time_step.min()).ceil();
    let snapshots = t.end_s / t.output_interval_s;
    super::limits::check_time(f, &limits, steps, time_step.min(), snapshots)?;
    let steps_estimate = steps as u64;

    let coupling = super::coupling::resolve(f, &file, open.as_ref(), &phases, time_step.min())?;
    Ok(ResolvedCase {
        coupling,
        source: source.to_path_buf(),
        dimension: d,
        dx_m: dx,
        h_m: h,
        support_m: support,
        lower_m: lattice.lower,
        upper_m: lattice.upper,
        periodic: lattice.periodic,
        phases,
        wall_layers,
        time_step,
        steps_estimate,
        particles_estimate: particles,
        memory_estimate_bytes: memory,
        limits,
        open,
        file,
    })
}

/// The lattice and the domain box every later check uses.
struct Lattice {
    d: usize,
    dx: f64,
    ratio: f64,
    h: f64,
    support: f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    periodic: Vec<bool>,
}

/// The domain box and the lattice: extents, periodic axes, spacing and smoothing length.
fn resolve_lattice(f: &Path, file: &mut CaseFile, d: usize) -> Result<Lattice, CaseError> {
    check_vector(f, "domain.lower_m", &file.domain.lower_m, d)?;
    check_vector(f, "domain.upper_m", &file.domain.upper_m, d)?;
    if file.domain.periodic.is_empty() {
        file.domain.periodic = vec![false; d];
    }
    if file.domain.periodic.len() != d {
        return Err(invalid(
            f,
            "domain.periodic",
            format!("needs {d} entries, got {}", file.domain.periodic.len()),
        ));
    }
    let dx = file.particles.spacing_m;
    check_positive(f, "particles.spacing_m", dx)?;
    let ratio = file.particles.smoothing_length_ratio;
    if !(ratio.is_finite() && (1.0..=2.5).contains(&ratio)) {
        return Err(invalid(
            f,
            "particles.smoothing_length_ratio",
            format!("h/dx must lie in [1.0, 2.5], got {ratio}"),
        ));
    }
    let h = ratio * dx;
    let support = WendlandC2::SUPPORT_OVER_H * h;
    let lower = file.domain.lower_m.clone();
    let upper = file.domain.upper_m.clone();
    let periodic = file.domain.periodic.clone();
    for a in 0..d {
        let extent = upper[a] - lower[a];
        let axis = ["x", "y", "z"][a];
        if extent.is_nan() || extent <= 0.0 {
            return Err(invalid(
                f,
                "domain.upper_m",
                format!(
                    "upper {axis} ({}) must exceed lower {axis} ({})",
                    upper[a], lower[a]
                ),
            ));
        }
        if !extent.is_finite() {
            return Err(invalid(
                f,
                "domain.upper_m",
                format!(
                    "the {axis} extent from {:e} m to {:e} m overflows to infinity",
                    lower[a], upper[a]
                ),
            ));
        }
        if periodic[a] {
            if extent < 2.0 * support {
                return Err(invalid(
                    f,
                    "domain.upper_m",
                    format!(
                        "the periodic {axis} extent {extent:e} m is smaller than twice the kernel support 2h = {support:e} m"
                    ),
                ));
            }
            let cells = extent / dx;
            if (cells - cells.round()).abs() > LATTICE_FIT_TOLERANCE * cells.max(1.0) {
                return Err(invalid(
                    f,
                    "domain.periodic",
                    format!(
                        "the periodic {axis} extent {extent:e} m is not a whole number of spacings ({cells:.6} × {dx:e} m): the lattice would not tile the period"
                    ),
                ));
            }
        } else if extent < support {
            return Err(invalid(
                f,
                "domain.upper_m",
                format!("the {axis} extent {extent:e} m is smaller than the kernel support 2h = {support:e} m"),
            ));
        }
    }

    Ok(Lattice {
        d,
        dx,
        ratio,
        h,
        support,
        lower,
        upper,
        periodic,
    })
}

/// The physics keys that hold for every phase; returns u_ref and the gravity vector.
fn check_physics(f: &Path, file: &CaseFile, d: usize) -> Result<(f64, Vec<f64>), CaseError> {
    let u_ref = file.physics.reference_velocity_m_s;
    check_positive(f, "physics.reference_velocity_m_s", u_ref)?;
    check_positive(
        f,
        "physics.sound_speed_factor",
        file.physics.sound_speed_factor,
    )?;
    let gravity = file
        .physics
        .gravity_m_s2
        .clone()
        .unwrap_or_else(|| vec![0.0; d]);
    check_vector(f, "physics.gravity_m_s2", &gravity, d)?;
    if !file.physics.background_pressure_pa.is_finite() {
        return Err(invalid(
            f,
            "physics.background_pressure_pa",
            "must be finite",
        ));
    }
    if let DiffusionSpec::MolteniColagrossi { delta } | DiffusionSpec::ZhengChen { delta, .. } =
        file.physics.density_diffusion
    {
        if !(delta.is_finite() && (0.0..=1.0).contains(&delta)) {
            return Err(invalid(
                f,
                "physics.density_diffusion.delta",
                format!("must lie in [0, 1], got {delta}"),
            ));
        }
    }
    check_shifting(f, &file.physics.shifting)?;
    check_turbulence(f, &file.physics.turbulence)?;
    if file.phases.is_empty() {
        return Err(invalid(
            f,
            "phase",
            "at least one [[phase]] table is required",
        ));
    }
    if file.phases.len() > crate::physics::MAX_PHASES {
        return Err(invalid(
            f,
            "phase",
            format!(
                "at most {} phases, got {}",
                crate::physics::MAX_PHASES,
                file.phases.len()
            ),
        ));
    }
    Ok((u_ref, gravity))
}

/// Each phase's constants, velocity scale and sound speed (the sound speed and the gravity are
/// written back into the file: the resolved case records them).
fn resolve_phases(
    f: &Path,
    file: &mut CaseFile,
    lattice: &Lattice,
    u_ref: f64,
    gravity: Vec<f64>,
) -> Result<Vec<ResolvedPhase>, CaseError> {
    let Lattice {
        d,
        ref lower,
        ref upper,
        ref periodic,
        ..
    } = *lattice;
    // Velocity scale of each phase (method.md C.4): the flow's, the hydrostatic sqrt(|g| H) along
    // bounded axes, and — unless one sound speed is shared — the largest pressure variation
    // anywhere, Δp_max = max_k ρ0_k max(U², |g_k| H), seen by phase k as sqrt(Δp_max/ρ0_k).
    let open_axis = file.open_boundary.is_some();
    let hydro_of = |spec: &super::schema::PhaseSpec| {
        let own = spec
            .body_acceleration_m_s2
            .clone()
            .unwrap_or_else(|| vec![0.0; d]);
        (0..d)
            // Periodic axes and the open-boundary axis (x) hold no hydrostatic column.
            .filter(|&a| !(periodic[a] || (a == 0 && open_axis)))
            .map(|a| {
                let g = gravity.get(a).copied().unwrap_or(0.0) + own.get(a).copied().unwrap_or(0.0);
                (g.abs() * (upper[a] - lower[a])).sqrt()
            })
            .fold(0.0, f64::max)
    };
    let dp_max = file
        .phases
        .iter()
        .filter(|p| p.rest_density_kg_m3.is_finite() && p.rest_density_kg_m3 > 0.0)
        .map(|p| p.rest_density_kg_m3 * u_ref.max(hydro_of(p)).powi(2))
        .fold(0.0, f64::max);
    let shared = file.physics.shared_sound_speed;
    let shared_scale = file
        .phases
        .iter()
        .map(|p| u_ref.max(hydro_of(p)))
        .fold(0.0, f64::max);
    let mut phases = Vec::new();
    for (k, spec) in file.phases.iter_mut().enumerate() {
        let key = |name: &str| format!("phase[{k}].{name}");
        if spec.name.trim().is_empty() {
            return Err(invalid(f, key("name"), "must not be empty"));
        }
        if phases.iter().any(|p: &ResolvedPhase| p.name == spec.name) {
            return Err(invalid(
                f,
                key("name"),
                format!("phase `{}` is defined twice", spec.name),
            ));
        }
        check_positive(f, &key("rest_density_kg_m3"), spec.rest_density_kg_m3)?;
        // No artificial viscosity: an inviscid phase would have no dissipation at all.
        let mu = spec.dynamic_viscosity_pa_s;
        check_positive(f, &key("dynamic_viscosity_pa_s"), mu)?;
        if let EosSpec::Tait { gamma } = spec.equation_of_state {
            if !(gamma.is_finite() && gamma >= 1.0) {
                return Err(invalid(
                    f,
                    key("equation_of_state.gamma"),
                    format!("must be ≥ 1, got {gamma}"),
                ));
            }
        }
        let own = spec
            .body_acceleration_m_s2
            .clone()
            .unwrap_or_else(|| vec![0.0; d]);
        check_vector(f, &key("body_acceleration_m_s2"), &own, d)?;
        let g: Vec<f64> = (0..d).map(|a| gravity[a] + own[a]).collect();
        let scale = if shared {
            shared_scale
        } else {
            u_ref
                .max(hydro_of(spec))
                .max((dp_max / spec.rest_density_kg_m3).sqrt())
        };
        let c = match spec.sound_speed_m_s {
            Some(c) => {
                check_positive(f, &key("sound_speed_m_s"), c)?;
                c
            }
            None => file.physics.sound_speed_factor * scale,
        };
        let mach = scale / c;
        if mach > MAX_MACH * (1.0 + 1e-9) {
            return Err(invalid(
                f,
                if spec.sound_speed_m_s.is_some() { key("sound_speed_m_s") } else { "physics.sound_speed_factor".into() },
                format!(
                    "phase `{}`: Mach number {mach:.3} = {scale:e} m/s / {c:e} m/s exceeds {MAX_MACH}; raise the sound speed to at least {:e} m/s",
                    spec.name,
                    scale / MAX_MACH
                ),
            ));
        }
        spec.sound_speed_m_s = Some(c);
        phases.push(ResolvedPhase {
            name: spec.name.clone(),
            rest_density_kg_m3: spec.rest_density_kg_m3,
            dynamic_viscosity_pa_s: mu,
            sound_speed_m_s: c,
            velocity_scale_m_s: scale,
            mach,
            eos: spec.equation_of_state.clone(),
            body_acceleration_m_s2: g,
        });
    }
    file.physics.gravity_m_s2 = Some(gravity);

    Ok(phases)
}

/// Each fill names a phase and a region of the case's dimension.
fn check_fills(
    f: &Path,
    file: &CaseFile,
    phases: &[ResolvedPhase],
    d: usize,
) -> Result<(), CaseError> {
    for (k, fill) in file.fills.iter().enumerate() {
        if !phases.iter().any(|p| p.name == fill.phase) {
            return Err(invalid(
                f,
                format!("fill[{k}].phase"),
                format!("no phase named `{}`", fill.phase),
            ));
        }
        match &fill.region {
            None => {}
            Some(RegionSpec::Box { lower_m, upper_m }) => {
                check_vector(f, &format!("fill[{k}].region.lower_m"), lower_m, d)?;
                check_vector(f, &format!("fill[{k}].region.upper_m"), upper_m, d)?;
            }
            Some(RegionSpec::Cylinder {
                centre_m,
                radius_m,
                inner_radius_m,
                ..
            }) => {
                if d != 3 {
                    return Err(invalid(
                        f,
                        format!("fill[{k}].region.shape"),
                        "a cylinder needs a 3D case (in 2D a band is a box)",
                    ));
                }
                check_vector(f, &format!("fill[{k}].region.centre_m"), centre_m, 2)?;
                check_positive(f, &format!("fill[{k}].region.radius_m"), *radius_m)?;
                if !(inner_radius_m.is_finite()
                    && *inner_radius_m >= 0.0
                    && inner_radius_m < radius_m)
                {
                    return Err(invalid(
                        f,
                        format!("fill[{k}].region.inner_radius_m"),
                        format!("must lie in [0, radius_m = {radius_m}), got {inner_radius_m}"),
                    ));
                }
            }
        }
        if let Some(v) = &fill.velocity_m_s {
            check_vector(f, &format!("fill[{k}].velocity_m_s"), v, d)?;
        }
    }
    Ok(())
}

/// Each wall: a face that exists and is not periodic, at most one wall per face, a tangential
/// velocity, enough layers for the kernel support. Returns the layers and faces.
fn resolve_walls(
    f: &Path,
    file: &mut CaseFile,
    lattice: &Lattice,
) -> Result<(Vec<usize>, Vec<Face>), CaseError> {
    let Lattice {
        d,
        dx,
        support,
        ref periodic,
        ..
    } = *lattice;
    let default_layers = (support / dx - 1e-9).ceil() as usize;
    let mut wall_layers = Vec::new();
    let mut faces: Vec<Face> = Vec::new();
    for (k, wall) in file.walls.iter_mut().enumerate() {
        let axis = wall.face.axis();
        if axis >= d {
            return Err(invalid(
                f,
                format!("wall[{k}].face"),
                format!("face {} does not exist in {d}D", wall.face.name()),
            ));
        }
        if periodic[axis] {
            return Err(invalid(
                f,
                format!("wall[{k}].face"),
                format!("face {} lies on a periodic axis", wall.face.name()),
            ));
        }
        if faces.contains(&wall.face) {
            return Err(invalid(
                f,
                format!("wall[{k}].face"),
                format!("face {} has two walls", wall.face.name()),
            ));
        }
        faces.push(wall.face);
        let v = wall.velocity_m_s.clone().unwrap_or_else(|| vec![0.0; d]);
        check_vector(f, &format!("wall[{k}].velocity_m_s"), &v, d)?;
        if v[axis] != 0.0 {
            return Err(invalid(
                f,
                format!("wall[{k}].velocity_m_s"),
                "a fixed wall may move only tangentially (normal component must be 0)",
            ));
        }
        wall.velocity_m_s = Some(v);
        let layers = wall.layers.map_or(default_layers, |l| l as usize);
        if layers < default_layers {
            return Err(invalid(
                f,
                format!("wall[{k}].layers"),
                format!("{layers} layers do not cover the kernel support; at least {default_layers} are needed"),
            ));
        }
        if layers > MAX_WALL_LAYERS {
            return Err(invalid(
                f,
                format!("wall[{k}].layers"),
                format!("{layers} layers: at most {MAX_WALL_LAYERS} (the kernel support needs {default_layers}; more only cost particles)"),
            ));
        }
        wall.layers = Some(layers as u32);
        wall_layers.push(layers);
    }
    Ok((wall_layers, faces))
}

/// With a pipe, every fill region must reach inside it: the fluid fills only r < R, so a region
/// in the corners of the domain's section between the pipe and its bounding square would fill
/// nothing. Boxes and cylinders along x are tested exactly (the distance from the axis to the
/// box's y–z rectangle or the cylinder's section, against R); a cylinder along y or z crosses
/// the pipe's axis plane whenever it lies in the domain.
fn check_fills_reach_the_pipe(
    f: &Path,
    file: &CaseFile,
    lower: &[f64],
    upper: &[f64],
) -> Result<(), CaseError> {
    let Some(pipe) = &file.pipe else {
        return Ok(());
    };
    let centre = pipe_axis_m(lower, upper);
    for (k, fill) in file.fills.iter().enumerate() {
        let gap_m = match &fill.region {
            Some(RegionSpec::Box { lower_m, upper_m }) => {
                // The rectangle's point nearest the axis (max/min: no panic on a box the fill
                // checks reported already).
                let near = [1, 2].map(|a| {
                    let c = centre[a - 1];
                    c.max(lower_m[a]).min(upper_m[a]) - c
                });
                near[0].hypot(near[1])
            }
            Some(RegionSpec::Cylinder {
                axis: AxisSpec::X,
                centre_m,
                radius_m,
                ..
            }) => ((centre_m[0] - centre[0]).hypot(centre_m[1] - centre[1]) - radius_m).max(0.0),
            _ => 0.0,
        };
        if gap_m >= pipe.radius_m {
            return Err(invalid(
                f,
                format!("fill[{k}].region"),
                format!("lies outside the pipe (its nearest point is {gap_m} m from the axis, R = {} m): it would fill nothing", pipe.radius_m),
            ));
        }
    }
    Ok(())
}

/// The centre of the y–z section of the box `lower`–`upper`, where a pipe's axis runs [m].
fn pipe_axis_m(lower: &[f64], upper: &[f64]) -> [f64; 2] {
    [1, 2].map(|a| 0.5 * (lower[a] + upper[a]))
}

/// Smallest pipe radius in lattice spacings: below it the staircased section has too few
/// particles across for a profile (issue 31).
pub const MIN_PIPE_RADIUS_SPACINGS: f64 = 4.0;

/// The pipe, if any: 3D, a radius of at least [`MIN_PIPE_RADIUS_SPACINGS`] spacings, the
/// domain's y–z section its bounding square, not periodic there, no wall on a y or z face
/// (nor on an x face), x periodic unless an open boundary runs along it, enough layers. Returns its layers (0
/// without a pipe).
fn resolve_pipe(f: &Path, file: &mut CaseFile, lattice: &Lattice) -> Result<usize, CaseError> {
    let Lattice {
        d,
        dx,
        support,
        ref lower,
        ref upper,
        ref periodic,
        ..
    } = *lattice;
    let Some(pipe) = file.pipe.as_mut() else {
        return Ok(0);
    };
    if d != 3 {
        return Err(invalid(
            f,
            "pipe",
            format!("a pipe exists only in 3D; this case has dimension = {d}"),
        ));
    }
    let r = pipe.radius_m;
    if !(r.is_finite() && r > 0.0) {
        return Err(invalid(
            f,
            "pipe.radius_m",
            format!("must be a positive length, got {r}"),
        ));
    }
    let spacings = r / dx;
    if spacings < MIN_PIPE_RADIUS_SPACINGS - 1e-9 {
        return Err(invalid(
            f,
            "pipe.radius_m",
            format!(
                "R = {r} m is {spacings:.3} spacings of particles.spacing_m = {dx}; at least {MIN_PIPE_RADIUS_SPACINGS} are needed"
            ),
        ));
    }
    for (a, axis) in [(1, "y"), (2, "z")] {
        let extent = upper[a] - lower[a];
        if ((extent - 2.0 * r) / (2.0 * r)).abs() > 1e-9 {
            return Err(invalid(
                f,
                "pipe.radius_m",
                format!("the domain's {axis} extent ({extent} m) must be the pipe's diameter 2R = {} m: the domain's y–z section is the pipe's bounding square", 2.0 * r),
            ));
        }
        if periodic[a] {
            return Err(invalid(
                f,
                "domain.periodic",
                format!("the {axis} axis crosses the pipe's wall and cannot be periodic"),
            ));
        }
    }
    if !pipe.axial_velocity_m_s.is_finite() {
        return Err(invalid(f, "pipe.axial_velocity_m_s", "must be finite"));
    }
    if !file.walls.is_empty() {
        return Err(invalid(
            f,
            "wall[0].face",
            "a case with a [pipe] has no [[wall]]: the pipe bounds y and z, and x is periodic",
        ));
    }
    if periodic[0] == file.open_boundary.is_some() {
        return Err(invalid(
            f,
            "domain.periodic",
            if periodic[0] {
                "a pipe with an [open_boundary] runs along x: the x axis must not be periodic"
            } else {
                "a pipe's x axis is periodic, or carries an [open_boundary] (inflow at x−, outlet at x+)"
            },
        ));
    }
    let default_layers = (support / dx - 1e-9).ceil() as usize;
    let layers = pipe.layers.map_or(default_layers, |l| l as usize);
    if layers < default_layers || layers > MAX_WALL_LAYERS {
        return Err(invalid(
            f,
            "pipe.layers",
            format!("{layers} layers: between {default_layers} (the kernel support) and {MAX_WALL_LAYERS}"),
        ));
    }
    pipe.layers = Some(layers as u32);
    Ok(layers)
}

/// The open boundaries ([`super::open`]) and the inflow-outflow reference's keys.
fn resolve_open_boundary(
    f: &Path,
    file: &mut CaseFile,
    lattice: &Lattice,
    phases: &[ResolvedPhase],
) -> Result<Option<crate::boundaries::open::OpenBoundary>, CaseError> {
    let Lattice {
        dx,
        h,
        ref lower,
        ref upper,
        ref periodic,
        ..
    } = *lattice;
    let c_max_open = phases.iter().map(|p| p.sound_speed_m_s).fold(0.0, f64::max);
    let open = super::open::resolve(
        f,
        file,
        &super::open::Geometry {
            lower_m: lower,
            upper_m: upper,
            periodic,
            dx_m: dx,
            h_m: h,
            max_sound_speed_m_s: c_max_open,
            pipe_radius_m: file.pipe.as_ref().map(|p| p.radius_m),
        },
    )?;
    if let Some(ValidationSpec::InflowOutflow {
        steady_from_s,
        reference,
    }) = &file.validation
    {
        if !(steady_from_s.is_finite() && *steady_from_s >= 0.0) {
            return Err(invalid(f, "validation.steady_from_s", "must be ≥ 0"));
        }
        if open.is_none() {
            return Err(invalid(
                f,
                "validation.kind",
                "the inflow_outflow reference needs an [open_boundary]",
            ));
        }
        let pipe_reference = matches!(
            reference,
            OpenReferenceSpec::Poiseuille | OpenReferenceSpec::TurbulentPipe { .. }
        );
        if file.pipe.is_some() && !pipe_reference {
            return Err(invalid(
                f,
                "validation.reference",
                "in a pipe the inflow_outflow reference is `poiseuille` (the developing pipe against Hagen–Poiseuille) or `turbulent_pipe`; the stacked and turbulent-channel references are for channels",
            ));
        }
        if file.pipe.is_none() && matches!(reference, OpenReferenceSpec::TurbulentPipe { .. }) {
            return Err(invalid(
                f,
                "validation.reference",
                "the `turbulent_pipe` reference needs a [pipe]; a channel's is `turbulent_channel`",
            ));
        }
        if let OpenReferenceSpec::TurbulentChannel { exponent: Some(n) }
        | OpenReferenceSpec::TurbulentPipe { exponent: Some(n) } = reference
        {
            let (lo, hi) = super::schema::TURBULENT_EXPONENT_RANGE;
            if !(n.is_finite() && (lo..=hi).contains(n)) {
                return Err(invalid(
                    f,
                    "validation.reference.exponent",
                    format!("the power-law exponent must lie in [{lo}, {hi}], got {n}"),
                ));
            }
        }
        if let OpenReferenceSpec::Stacked { interface_height_m } = reference {
            let gap = upper[1] - lower[1];
            if phases.len() < 2
                || !(interface_height_m.is_finite()
                    && *interface_height_m > 0.0
                    && *interface_height_m < gap)
            {
                return Err(invalid(
                    f,
                    "validation.reference.interface_height_m",
                    format!("a stacked reference needs two phases and an interface strictly between 0 and {gap:e} m, got {interface_height_m}"),
                ));
            }
        }
    }

    Ok(open)
}

/// The time, numerics and health keys.
fn check_time_numerics_health(f: &Path, file: &CaseFile) -> Result<(), CaseError> {
    let t = &file.time;
    check_positive(f, "time.end_s", t.end_s)?;
    check_positive(f, "time.output_interval_s", t.output_interval_s)?;
    for (key, v) in [
        ("time.cfl_acoustic", t.cfl_acoustic),
        ("time.cfl_viscous", t.cfl_viscous),
        ("time.cfl_force", t.cfl_force),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 1.0) {
            return Err(invalid(f, key, format!("must lie in (0, 1], got {v}")));
        }
    }
    match (t.damping_until_s, t.damping_time_constant_s) {
        (None, None) => {}
        (Some(until), Some(tau)) => {
            if !(until.is_finite() && until > 0.0 && until < t.end_s) {
                return Err(invalid(
                    f,
                    "time.damping_until_s",
                    format!("must lie in (0, time.end_s = {}), got {until}", t.end_s),
                ));
            }
            check_positive(f, "time.damping_time_constant_s", tau)?;
        }
        (Some(_), None) => {
            return Err(invalid(
                f,
                "time.damping_time_constant_s",
                "is required with time.damping_until_s",
            ))
        }
        (None, Some(_)) => {
            return Err(invalid(
                f,
                "time.damping_until_s",
                "is required with time.damping_time_constant_s",
            ))
        }
    }
    if file.numerics.sort_interval_steps == 0 {
        return Err(invalid(
            f,
            "numerics.sort_interval_steps",
            "must be at least 1",
        ));
    }
    let skin = file.numerics.neighbour_skin_ratio;
    if !(skin.is_finite() && (0.0..=1.0).contains(&skin)) {
        return Err(invalid(
            f,
            "numerics.neighbour_skin_ratio",
            format!("must lie in [0, 1], got {skin}"),
        ));
    }
    let dev = file.health.max_density_deviation;
    if !(dev.is_finite() && dev > 0.0 && dev < 1.0) {
        return Err(invalid(
            f,
            "health.max_density_deviation",
            format!("must lie in (0, 1), got {dev}"),
        ));
    }
    let drift = file.health.max_particle_count_drift;
    if !(drift.is_finite() && drift > 0.0 && drift < 1.0) {
        return Err(invalid(
            f,
            "health.max_particle_count_drift",
            format!("must lie in (0, 1), got {drift}"),
        ));
    }
    let mach = file.health.max_mach_number;
    if !(mach.is_finite() && mach > 0.0) {
        return Err(invalid(
            f,
            "health.max_mach_number",
            format!("must be positive and finite, got {mach}"),
        ));
    }
    Ok(())
}

/// The Poiseuille, co-current and hydrostatic references' requirements on the case.
fn check_references(
    f: &Path,
    file: &CaseFile,
    lattice: &Lattice,
    faces: &[Face],
    phases: &[ResolvedPhase],
) -> Result<(), CaseError> {
    let Lattice {
        ref lower,
        ref upper,
        ref periodic,
        ..
    } = *lattice;
    let channel = faces.contains(&Face::YMinus) && faces.contains(&Face::YPlus) && periodic[0];
    match &file.validation {
        None
        | Some(ValidationSpec::Hydrostatic { .. })
        | Some(ValidationSpec::InflowOutflow { .. }) => {}
        Some(ValidationSpec::Poiseuille { steady_from_s }) => {
            if !(steady_from_s.is_finite() && *steady_from_s >= 0.0) {
                return Err(invalid(f, "validation.steady_from_s", "must be ≥ 0"));
            }
            if !channel {
                return Err(invalid(
                    f,
                    "validation.kind",
                    "the Poiseuille reference needs walls on the y- and y+ faces and a periodic x axis",
                ));
            }
            check_walls_move_together(f, file)?;
        }
        Some(ValidationSpec::HagenPoiseuille { steady_from_s }) => {
            if !(steady_from_s.is_finite() && *steady_from_s >= 0.0) {
                return Err(invalid(f, "validation.steady_from_s", "must be ≥ 0"));
            }
            if file.pipe.is_none() {
                return Err(invalid(
                    f,
                    "validation.kind",
                    "the Hagen-Poiseuille reference needs a [pipe] (with its periodic x axis)",
                ));
            }
        }
        Some(ValidationSpec::StratifiedPipe {
            steady_from_s,
            interface_height_m,
        }) => {
            if !(steady_from_s.is_finite() && *steady_from_s >= 0.0) {
                return Err(invalid(f, "validation.steady_from_s", "must be ≥ 0"));
            }
            let (Some(pipe), 2..) = (&file.pipe, phases.len()) else {
                return Err(invalid(
                    f,
                    "validation.kind",
                    "the stratified-pipe reference needs a [pipe] and two phases (the first below the interface)",
                ));
            };
            let h = *interface_height_m;
            if !(h > 0.0 && h < 2.0 * pipe.radius_m) {
                return Err(invalid(
                    f,
                    "validation.interface_height_m",
                    format!(
                        "must lie inside the pipe, in (0, 2R) = (0, {}) m, got {h}",
                        2.0 * pipe.radius_m
                    ),
                ));
            }
        }
        Some(ValidationSpec::CoCurrent {
            steady_from_s,
            layout,
        }) => {
            if !(steady_from_s.is_finite() && *steady_from_s >= 0.0) {
                return Err(invalid(f, "validation.steady_from_s", "must be ≥ 0"));
            }
            if !channel || phases.len() < 2 {
                return Err(invalid(
                    f,
                    "validation.kind",
                    "the co-current reference needs two phases, walls on the y- and y+ faces and a periodic x axis",
                ));
            }
            check_walls_move_together(f, file)?;
            let gap = upper[1] - lower[1];
            let (key, v, limit) = match layout {
                CoCurrentLayout::Stacked { interface_height_m } => (
                    "validation.layout.interface_height_m",
                    *interface_height_m,
                    gap,
                ),
                CoCurrentLayout::CoreAnnular { core_half_width_m } => (
                    "validation.layout.core_half_width_m",
                    *core_half_width_m,
                    0.5 * gap,
                ),
            };
            if !(v.is_finite() && v > 0.0 && v < limit) {
                return Err(invalid(
                    f,
                    key,
                    format!("must lie strictly between 0 and {limit:e} m, got {v}"),
                ));
            }
        }
    }

    if let Some(ValidationSpec::Hydrostatic { interface_height_m }) = &file.validation {
        let closed = faces.contains(&Face::YMinus) && faces.contains(&Face::YPlus);
        let g = file.physics.gravity_m_s2.clone().unwrap_or_default();
        let downwards = g.get(1).is_some_and(|&gy| gy < 0.0)
            && g.iter().enumerate().all(|(a, &v)| a == 1 || v == 0.0);
        if !closed || phases.len() < 2 || !downwards {
            return Err(invalid(
                f,
                "validation.kind",
                "the hydrostatic reference needs two phases, walls on the y- and y+ faces and gravity along -y only",
            ));
        }
        let gap = upper[1] - lower[1];
        let v = *interface_height_m;
        if !(v.is_finite() && v > 0.0 && v < gap) {
            return Err(invalid(
                f,
                "validation.interface_height_m",
                format!("must lie strictly between 0 and {gap:e} m, got {v}"),
            ));
        }
    }

    Ok(())
}

/// The time-step limits of the resolved phases (method.md C.5).
fn time_step_limits(
    t: &super::schema::TimeSpec,
    h: f64,
    phases: &[ResolvedPhase],
) -> TimeStepLimits {
    let c_max = phases.iter().map(|p| p.sound_speed_m_s).fold(0.0, f64::max);
    let u_max = phases
        .iter()
        .map(|p| p.velocity_scale_m_s)
        .fold(0.0, f64::max);
    let nu_max = phases
        .iter()
        .map(|p| p.dynamic_viscosity_pa_s / p.rest_density_kg_m3)
        .fold(0.0, f64::max);
    let g_max = phases
        .iter()
        .map(|p| {
            p.body_acceleration_m_s2
                .iter()
                .map(|x| x * x)
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    TimeStepLimits {
        acoustic_s: t.cfl_acoustic * h / (c_max + u_max),
        viscous_s: if nu_max > 0.0 {
            t.cfl_viscous * h * h / nu_max
        } else {
            f64::INFINITY
        },
        force_s: if g_max > 0.0 {
            t.cfl_force * (h / g_max).sqrt()
        } else {
            f64::INFINITY
        },
    }
}

/// Fill regions may not overlap, and when there are any they must cover every lattice point
/// of the domain (a gap would silently leave the domain partly empty).
///
/// The lattice is not walked point by point: along an axis on which every region is a box
/// (or a cylinder along that axis), which regions hold a point changes only at the boxes'
/// edges, so the axis is cut into runs of lattice indices between edges and one point per run
/// stands for the run. Only the axes across a cylinder are walked index by index. The first
/// point in lattice order (x fastest) that no region or two regions hold is reported.
fn check_fill_regions(
    f: &Path,
    file: &CaseFile,
    lower: &[f64],
    upper: &[f64],
    dx: f64,
) -> Result<(), CaseError> {
    if file.fills.is_empty() {
        return Ok(());
    }
    let d = lower.len();
    let coordinate = |a: usize, c: usize| lower[a] + (c as f64 + 0.5) * dx;
    // First index of 0..=n whose coordinate satisfies `pred` (monotone: false, then true).
    let first = |a: usize, n: usize, pred: &dyn Fn(f64) -> bool| {
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(coordinate(a, mid)) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    };
    // Per axis: the first index of each run (each run ends where the next starts, the last
    // at n), or `None` for an axis walked index by index.
    let mut runs: Vec<(usize, Option<Vec<usize>>)> = Vec::with_capacity(d);
    for a in 0..d {
        let n = ((upper[a] - lower[a]) / dx).round() as usize;
        let walked = file.fills.iter().any(|fill| {
            matches!(&fill.region, Some(RegionSpec::Cylinder { axis, .. }) if axis.index() != a)
        });
        if walked {
            runs.push((n, None));
            continue;
        }
        let mut starts = vec![0];
        for fill in &file.fills {
            if let Some(RegionSpec::Box { lower_m, upper_m }) = &fill.region {
                starts.push(first(a, n, &|x| x >= lower_m[a]));
                starts.push(first(a, n, &|x| x >= upper_m[a]));
            }
        }
        starts.retain(|&c| c < n);
        starts.sort_unstable();
        starts.dedup();
        runs.push((starts.len(), Some(starts)));
    }
    if runs.iter().any(|(count, _)| *count == 0) {
        return Ok(());
    }
    let mut run = [0usize; 3];
    let mut x = [0.0f64; 3];
    loop {
        for a in 0..d {
            let c = runs[a].1.as_ref().map_or(run[a], |starts| starts[run[a]]);
            x[a] = coordinate(a, c);
        }
        let point = &x[..d];
        let mut covering = file
            .fills
            .iter()
            .enumerate()
            .filter(|(_, fill)| fill.region.as_ref().is_none_or(|r| r.contains(point)))
            .map(|(i, _)| i);
        match (covering.next(), covering.next()) {
            (None, _) => {
                return Err(invalid(
                    f,
                    "fill",
                    format!(
                        "the fill regions leave a gap: no region covers the lattice point {point:?} m; cover the whole domain"
                    ),
                ))
            }
            (Some(_), None) => {}
            (Some(j), Some(k)) => {
                return Err(invalid(
                    f,
                    format!("fill[{k}].region"),
                    format!(
                        "overlaps fill[{j}] at the lattice point {point:?} m: each point of the domain belongs to one phase"
                    ),
                ))
            }
        }
        // Next run, x fastest.
        let mut a = 0;
        loop {
            if a == d {
                return Ok(());
            }
            run[a] += 1;
            if run[a] < runs[a].0 {
                break;
            }
            run[a] = 0;
            a += 1;
        }
    }
}
