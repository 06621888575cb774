//! Resolution of `[open_boundary]`: zone layout, profiles (tables read and checked), and the
//! checks of method.md F (zone lengths against the kernel support, a velocity that enters).

use super::schema::{
    BufferSpec, CaseFile, DensityRelaxationSpec, Face, InflowAcousticsSpec, InflowPressureSpec,
    InflowSpec, OpenBoundarySpec, OutflowPressureSpec, OutflowVelocitySpec, PhaseBandSpec,
    PhaseSpec, RelaxationKeepsSpec, RelaxationTargetSpec, ShiftingDampingSpec, TimeFunctionSpec,
    VelocityProfileSpec, VelocityRampSpec, WallSpec,
};
use super::CaseError;
use crate::boundaries::open::{
    DensityRelaxation, InflowAcoustics, InflowPressure, Layout, OpenBoundary, OutflowPressure,
    OutflowVelocity, PhaseBand, ShiftingDamping,
};
use crate::boundaries::profile::{
    log_law_friction_velocity, CrossSection, GridTable, TimeFunction, VelocityProfile,
};
use std::path::Path;

fn invalid(file: &Path, key: &str, message: impl Into<String>) -> CaseError {
    CaseError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        message: message.into(),
    }
}

/// Geometry the open boundary is resolved against.
pub struct Geometry<'a> {
    /// Domain lower corner [m].
    pub lower_m: &'a [f64],
    /// Domain upper corner [m].
    pub upper_m: &'a [f64],
    /// Periodic axes.
    pub periodic: &'a [bool],
    /// Δx [m].
    pub dx_m: f64,
    /// h [m].
    pub h_m: f64,
    /// Sound speed of the stiffest phase [m/s] (the relaxation time constant).
    pub max_sound_speed_m_s: f64,
    /// The pipe's radius [m], if the section is a pipe's (its axis the centre of the domain's
    /// y–z section).
    pub pipe_radius_m: Option<f64>,
}

impl Geometry<'_> {
    /// The section the boundary spans: the pipe's circle, or the channel between the y faces.
    fn section(&self) -> CrossSection {
        match self.pipe_radius_m {
            Some(radius_m) => CrossSection::Circle {
                centre_m: [1, 2].map(|a| 0.5 * (self.lower_m[a] + self.upper_m[a])),
                radius_m,
            },
            None => CrossSection::Channel {
                y0_m: self.lower_m[1],
                height_m: self.upper_m[1] - self.lower_m[1],
            },
        }
    }
}

/// Default buffer length in particle spacings (method.md K.11).
const DEFAULT_BUFFER_SPACINGS: f64 = 20.0;

/// Relative slack of the length and velocity checks: a length computed from Δx (or a peak
/// velocity equal to the reference) must not fail on its last bit.
const ROUNDING_SLACK: f64 = 1e-9;

/// Resolves the open boundary of `file` (read from `f`), filling in its defaults.
pub fn resolve(
    f: &Path,
    file: &mut CaseFile,
    g: &Geometry<'_>,
) -> Result<Option<OpenBoundary>, CaseError> {
    let Some(spec) = file.open_boundary.as_mut() else {
        return Ok(None);
    };
    check_channel(f, &file.walls, g)?;
    let layout = resolve_layout(f, spec, g)?;
    let section = g.section();
    let bands = resolve_phase_bands(f, &spec.inflow.phases, &file.phases, &section)?;
    let (velocity, time_function) = resolve_inflow_velocity(
        f,
        &spec.inflow,
        &file.phases,
        &bands,
        file.physics.reference_velocity_m_s,
        g,
    )?;
    let (pressure, acoustics) = resolve_inflow_pressure(f, &spec.inflow)?;
    let outflow_pressure = resolve_outflow_pressure(f, &spec.outflow.pressure)?;
    let b = &spec.buffer;
    let density_relaxation = resolve_buffer_relaxation(f, b, g)?;
    Ok(Some(OpenBoundary {
        layout,
        section,
        dx_m: g.dx_m,
        velocity,
        time_function,
        pressure,
        acoustics,
        phase_bands: bands,
        velocity_relaxation: b.velocity_relaxation,
        quadratic_ramp: b.velocity_ramp == VelocityRampSpec::Quadratic,
        relax_transverse: b.relax_transverse_velocity,
        density_ramp: b.density_ramp == VelocityRampSpec::Quadratic,
        density_relaxation,
        outflow_pressure,
        outflow_velocity: match spec.outflow.velocity {
            OutflowVelocitySpec::Frozen => OutflowVelocity::Frozen,
            OutflowVelocitySpec::Extrapolated => OutflowVelocity::Extrapolated,
        },
        shifting_damping: match spec.outflow.shifting_damping {
            ShiftingDampingSpec::Paper => ShiftingDamping::Paper,
            ShiftingDampingSpec::Continuous => ShiftingDamping::Continuous,
            ShiftingDampingSpec::Off => ShiftingDamping::Off,
        },
        coupled: None,
    }))
}

/// The channel an open boundary needs: x not periodic, no wall on the x faces (the inflow and
/// the outlet), and a section: walls on both y faces (the profiles are over y) or a pipe.
fn check_channel(f: &Path, walls: &[WallSpec], g: &Geometry<'_>) -> Result<(), CaseError> {
    if g.periodic[0] {
        return Err(invalid(
            f,
            "domain.periodic",
            "an open boundary runs along x: the x axis must not be periodic",
        ));
    }
    if let Some(w) = walls
        .iter()
        .position(|w| matches!(w.face, Face::XMinus | Face::XPlus))
    {
        return Err(invalid(
            f,
            &format!("wall[{w}].face"),
            "the x faces are the inflow and the outlet of the open boundary: they carry no wall",
        ));
    }
    if g.pipe_radius_m.is_none()
        && !(walls.iter().any(|w| w.face == Face::YMinus)
            && walls.iter().any(|w| w.face == Face::YPlus))
    {
        return Err(invalid(
            f,
            "wall",
            "an open-boundary channel needs walls on the y- and y+ faces (the profiles are over y), or a [pipe]",
        ));
    }
    Ok(())
}

/// The zone lengths (inflow layers, buffer, outflow; defaults written back into `spec`)
/// against the kernel support, and the layout they give along x.
fn resolve_layout(
    f: &Path,
    spec: &mut OpenBoundarySpec,
    g: &Geometry<'_>,
) -> Result<Layout, CaseError> {
    let dx = g.dx_m;
    let support = 2.0 * g.h_m;
    let min_layers = (support / dx - ROUNDING_SLACK).ceil() as u32 + 1;
    let layers = spec.inflow_layers.unwrap_or(min_layers);
    if layers < min_layers {
        return Err(invalid(
            f,
            "open_boundary.inflow_layers",
            format!("{layers} layers do not give the first buffer particles a full kernel support; at least ceil(2h/dx) + 1 = {min_layers} are needed"),
        ));
    }
    spec.inflow_layers = Some(layers);
    let buffer = spec.buffer_length_m.unwrap_or(DEFAULT_BUFFER_SPACINGS * dx);
    if !(buffer.is_finite() && buffer >= support) {
        return Err(invalid(
            f,
            "open_boundary.buffer_length_m",
            format!("{buffer:e} m is shorter than the kernel support 2h = {support:e} m"),
        ));
    }
    spec.buffer_length_m = Some(buffer);
    let min_out = support + 2.0 * dx;
    let outflow = spec
        .outflow_length_m
        .unwrap_or_else(|| (min_out / dx - ROUNDING_SLACK).ceil() * dx);
    if !(outflow.is_finite() && outflow >= min_out * (1.0 - ROUNDING_SLACK)) {
        return Err(invalid(
            f,
            "open_boundary.outflow_length_m",
            format!("{outflow:e} m is shorter than 2h + 2dx = {min_out:e} m (kernel support behind the outflow threshold)"),
        ));
    }
    spec.outflow_length_m = Some(outflow);
    let x_in0 = g.lower_m[0];
    let x_max = g.upper_m[0];
    let layout = Layout {
        x_in0_m: x_in0,
        x_in1_m: x_in0 + layers as f64 * dx,
        x_b1_m: x_in0 + layers as f64 * dx + buffer,
        x_o0_m: x_max - outflow,
        x_max_m: x_max,
    };
    if layout.x_o0_m - layout.x_b1_m < support {
        return Err(invalid(
            f,
            "open_boundary",
            format!(
                "the zones overlap: inflow {:e} m + buffer {buffer:e} m + outflow {outflow:e} m leave a fluid region of {:e} m in a domain {:e} m long; at least the kernel support 2h = {support:e} m is needed",
                layout.inflow_length_m(),
                layout.x_o0_m - layout.x_b1_m,
                x_max - x_in0
            ),
        ));
    }
    Ok(layout)
}

/// The inflow's phase map: each band names a phase and spans finite lower_m < upper_m that
/// overlap the section's heights.
fn resolve_phase_bands(
    f: &Path,
    specs: &[PhaseBandSpec],
    phases: &[PhaseSpec],
    section: &CrossSection,
) -> Result<Vec<PhaseBand>, CaseError> {
    let (y0, height) = section.y_extent_m();
    let phase_index = |name: &str| phases.iter().position(|p| p.name == name);
    let mut bands = Vec::new();
    for (k, b) in specs.iter().enumerate() {
        let key = format!("open_boundary.inflow.phase[{k}]");
        let phase = phase_index(&b.phase).ok_or_else(|| {
            invalid(
                f,
                &format!("{key}.phase"),
                format!("no phase named `{}`", b.phase),
            )
        })?;
        if !(b.lower_m.is_finite() && b.upper_m.is_finite() && b.lower_m < b.upper_m) {
            return Err(invalid(
                f,
                &format!("{key}.upper_m"),
                format!(
                    "a band needs finite lower_m < upper_m, got {} and {}",
                    b.lower_m, b.upper_m
                ),
            ));
        }
        if b.upper_m <= y0 || b.lower_m >= y0 + height {
            return Err(invalid(
                f,
                &format!("{key}.lower_m"),
                format!(
                    "the band [{}, {}) m lies outside the section, whose heights span [{y0}, {}] m",
                    b.lower_m,
                    b.upper_m,
                    y0 + height
                ),
            ));
        }
        bands.push(PhaseBand {
            lower_m: b.lower_m,
            upper_m: b.upper_m,
            phase: phase as u8,
        });
    }
    Ok(bands)
}

/// The inflow velocity u(y, z) f(t) over the section: it must enter everywhere, and its peak
/// must not exceed the reference velocity `u_ref` [m/s] (which sets the sound speeds). A
/// log-law profile takes ν of the first band's phase.
fn resolve_inflow_velocity(
    f: &Path,
    inflow: &InflowSpec,
    phases: &[PhaseSpec],
    bands: &[PhaseBand],
    u_ref: f64,
    g: &Geometry<'_>,
) -> Result<(VelocityProfile, TimeFunction), CaseError> {
    let section = g.section();
    let first_phase = bands.first().map_or(0, |b| b.phase as usize);
    let nu = phases[first_phase].dynamic_viscosity_pa_s / phases[first_phase].rest_density_kg_m3;
    let velocity = velocity_profile(f, inflow, g, nu)?;
    let time_function = time_function(f, &inflow.time_function)?;
    let (u_lo, u_hi) = velocity.range(&section);
    let (f_lo, f_hi) = time_function.range();
    if u_lo < 0.0 || f_lo < 0.0 || u_hi.is_nan() || u_hi <= 0.0 {
        return Err(invalid(
            f,
            "open_boundary.inflow.velocity",
            format!("the inflow velocity must point into the domain (+x) everywhere: the profile spans [{u_lo:e}, {u_hi:e}] m/s and the time factor [{f_lo}, {f_hi}]"),
        ));
    }
    let peak = u_hi * f_hi;
    if peak > u_ref * (1.0 + ROUNDING_SLACK) {
        return Err(invalid(
            f,
            "physics.reference_velocity_m_s",
            format!("{u_ref:e} m/s is below the inflow's peak velocity {peak:e} m/s: the sound speeds and the Mach check would not cover the inflow"),
        ));
    }
    Ok((velocity, time_function))
}

/// The inflow pressure and the inlet's acoustics (an absorbing inlet needs the extrapolated
/// pressure).
fn resolve_inflow_pressure(
    f: &Path,
    inflow: &InflowSpec,
) -> Result<(InflowPressure, InflowAcoustics), CaseError> {
    let pressure = match inflow.pressure {
        InflowPressureSpec::Extrapolated => InflowPressure::Extrapolated,
        InflowPressureSpec::Uniform { gauge_pa } => {
            if !gauge_pa.is_finite() {
                return Err(invalid(
                    f,
                    "open_boundary.inflow.pressure.gauge_pa",
                    "must be finite",
                ));
            }
            InflowPressure::Uniform { gauge_pa }
        }
    };
    let acoustics = match inflow.acoustics {
        InflowAcousticsSpec::Reflecting => InflowAcoustics::Reflecting,
        InflowAcousticsSpec::Absorbing { mean_time_s } => {
            if !(mean_time_s.is_finite() && mean_time_s > 0.0) {
                return Err(invalid(
                    f,
                    "open_boundary.inflow.acoustics.mean_time_s",
                    format!("must be a positive time [s], got {mean_time_s}"),
                ));
            }
            if pressure != InflowPressure::Extrapolated {
                return Err(invalid(
                    f,
                    "open_boundary.inflow.acoustics",
                    "an absorbing inlet reads the pressure the fluid sets at the inlet: it needs open_boundary.inflow.pressure = { kind = \"extrapolated\" } (the default)",
                ));
            }
            InflowAcoustics::Absorbing { mean_time_s }
        }
    };
    Ok((pressure, acoustics))
}

/// The outflow pressure: a finite gauge, and a weight in the range of its kind.
fn resolve_outflow_pressure(
    f: &Path,
    spec: &OutflowPressureSpec,
) -> Result<OutflowPressure, CaseError> {
    let outflow_gauge_pa = match *spec {
        OutflowPressureSpec::Frozen => 0.0,
        OutflowPressureSpec::Uniform { gauge_pa, .. }
        | OutflowPressureSpec::Relaxed { gauge_pa, .. }
        | OutflowPressureSpec::Extrapolated { gauge_pa, .. } => gauge_pa,
    };
    if !outflow_gauge_pa.is_finite() {
        return Err(invalid(
            f,
            "open_boundary.outflow.pressure.gauge_pa",
            "must be finite",
        ));
    }
    let weight_key = "open_boundary.outflow.pressure.weight";
    Ok(match *spec {
        OutflowPressureSpec::Frozen => OutflowPressure::Frozen,
        OutflowPressureSpec::Uniform {
            gauge_pa,
            density_weighted,
        } => OutflowPressure::Uniform {
            gauge_pa,
            weight: 1.0,
            density_weighted,
        },
        OutflowPressureSpec::Relaxed {
            gauge_pa,
            weight,
            density_weighted,
        } => {
            if !(weight.is_finite() && weight > 0.0 && weight <= 1.0) {
                return Err(invalid(
                    f,
                    weight_key,
                    format!("must lie in (0, 1] (1 is kind = \"uniform\"), got {weight}"),
                ));
            }
            OutflowPressure::Uniform {
                gauge_pa,
                weight,
                density_weighted,
            }
        }
        OutflowPressureSpec::Extrapolated {
            gauge_pa,
            weight,
            density_weighted,
        } => {
            if !(weight.is_finite() && (0.0..=1.0).contains(&weight)) {
                return Err(invalid(
                    f,
                    weight_key,
                    format!("must lie in [0, 1] (0: zero gradient, 1: the outlet pressure), got {weight}"),
                ));
            }
            OutflowPressure::Extrapolated {
                gauge_pa,
                weight,
                density_weighted,
            }
        }
    })
}

/// The buffer's relaxation: the velocity relaxation α0 in [0, 1] is checked, and the density
/// relaxation resolved (its time constant from h and the stiffest phase's sound speed).
fn resolve_buffer_relaxation(
    f: &Path,
    b: &BufferSpec,
    g: &Geometry<'_>,
) -> Result<DensityRelaxation, CaseError> {
    if !(b.velocity_relaxation.is_finite() && (0.0..=1.0).contains(&b.velocity_relaxation)) {
        return Err(invalid(
            f,
            "open_boundary.buffer.velocity_relaxation",
            format!("must lie in [0, 1], got {}", b.velocity_relaxation),
        ));
    }
    Ok(match b.density_relaxation {
        DensityRelaxationSpec::Off => DensityRelaxation::Off,
        DensityRelaxationSpec::PerStep {
            kappa,
            keep,
            target,
        } => {
            if !(kappa.is_finite() && kappa > 0.0 && kappa <= 1.0) {
                return Err(invalid(
                    f,
                    "open_boundary.buffer.density_relaxation.kappa",
                    format!("must lie in (0, 1], got {kappa}"),
                ));
            }
            DensityRelaxation::PerStep {
                kappa,
                keep_volume: keep == RelaxationKeepsSpec::Volume,
                local: target == RelaxationTargetSpec::Local,
            }
        }
        DensityRelaxationSpec::TimeConstant {
            ratio,
            keep,
            target,
        } => {
            if !(ratio.is_finite() && ratio > 0.0) {
                return Err(invalid(
                    f,
                    "open_boundary.buffer.density_relaxation.ratio",
                    format!("must be positive, got {ratio}"),
                ));
            }
            DensityRelaxation::TimeConstant {
                tau_s: ratio * g.h_m / g.max_sound_speed_m_s,
                keep_volume: keep == RelaxationKeepsSpec::Volume,
                local: target == RelaxationTargetSpec::Local,
            }
        }
    })
}

/// Checks a table of points: at least one, finite, strictly increasing first coordinate.
fn check_points(f: &Path, key: &str, points: &[[f64; 2]], what: &str) -> Result<(), CaseError> {
    if points.is_empty() {
        return Err(invalid(f, key, "needs at least one point"));
    }
    for (k, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(invalid(
                f,
                key,
                format!("point {k} ({}, {}) is not finite", p[0], p[1]),
            ));
        }
        if k > 0 && p[0] <= points[k - 1][0] {
            return Err(invalid(
                f,
                key,
                format!(
                    "the {what} must increase strictly: point {k} has {} after {}",
                    p[0],
                    points[k - 1][0]
                ),
            ));
        }
    }
    Ok(())
}

/// Largest profile table file [bytes] (16 MiB: about a million points).
pub const MAX_TABLE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a two-column CSV table (`y_m,u_m_s`): blank lines and `#` comments skipped, a first
/// non-numeric line taken as a header.
///
/// Only a regular file of at most [`MAX_TABLE_BYTES`] is read: a device, a pipe or a huge file
/// named by mistake (`/dev/zero`, `/dev/stdin`) would never end or fill the memory.
fn read_table(f: &Path, key: &str, name: &str) -> Result<Vec<[f64; 2]>, CaseError> {
    let path = f.parent().unwrap_or(Path::new(".")).join(name);
    let cannot = |why: String| {
        invalid(
            f,
            key,
            format!("cannot read the profile table {}: {why}", path.display()),
        )
    };
    let meta = std::fs::metadata(&path).map_err(|e| cannot(e.to_string()))?;
    if !meta.is_file() {
        return Err(cannot("not a regular file".into()));
    }
    if meta.len() > MAX_TABLE_BYTES {
        return Err(cannot(format!(
            "{} bytes; a profile table may have at most {MAX_TABLE_BYTES}",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::io::Read::read_to_string(
        &mut std::io::Read::take(
            std::fs::File::open(&path).map_err(|e| cannot(e.to_string()))?,
            MAX_TABLE_BYTES,
        ),
        &mut text,
    )
    .map_err(|e| cannot(e.to_string()))?;
    let mut points = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Option<Vec<f64>> = cols.iter().map(|c| c.parse().ok()).collect();
        match parsed {
            Some(v) if v.len() == 2 => points.push([v[0], v[1]]),
            None if points.is_empty() => {} // header
            _ => {
                return Err(invalid(
                    f,
                    key,
                    format!(
                        "{} line {}: expected two numbers `y_m,u_m_s`, got `{line}`",
                        path.display(),
                        n + 1
                    ),
                ))
            }
        }
    }
    check_points(f, key, &points, &format!("y values of {}", path.display()))?;
    Ok(points)
}

fn velocity_profile(
    f: &Path,
    inflow: &InflowSpec,
    g: &Geometry<'_>,
    nu_m2_s: f64,
) -> Result<VelocityProfile, CaseError> {
    let key = "open_boundary.inflow.velocity";
    let section = g.section();
    let finite = |name: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(invalid(
                f,
                &format!("{key}.{name}"),
                format!("must be finite, got {v}"),
            ))
        }
    };
    let spec = &inflow.velocity;
    if !matches!(spec, VelocityProfileSpec::Layers) {
        if let Some(k) = inflow.phases.iter().position(|b| b.velocity_m_s.is_some()) {
            return Err(invalid(
                f,
                &format!("open_boundary.inflow.phase[{k}].velocity_m_s"),
                "a band's velocity is read only with open_boundary.inflow.velocity = { profile = \"layers\" }",
            ));
        }
    }
    Ok(match spec {
        VelocityProfileSpec::Uniform { velocity_m_s } => VelocityProfile::Uniform {
            velocity_m_s: finite("velocity_m_s", *velocity_m_s)?,
        },
        VelocityProfileSpec::Parabolic { mean_velocity_m_s } => VelocityProfile::Parabolic {
            mean_velocity_m_s: finite("mean_velocity_m_s", *mean_velocity_m_s)?,
        },
        VelocityProfileSpec::PowerLaw {
            mean_velocity_m_s,
            exponent,
        } => {
            if !(exponent.is_finite() && *exponent >= 1.0) {
                return Err(invalid(
                    f,
                    &format!("{key}.exponent"),
                    format!("must be ≥ 1, got {exponent}"),
                ));
            }
            VelocityProfile::PowerLaw {
                mean_velocity_m_s: finite("mean_velocity_m_s", *mean_velocity_m_s)?,
                exponent: *exponent,
            }
        }
        VelocityProfileSpec::LogLaw { mean_velocity_m_s } => {
            let u = finite("mean_velocity_m_s", *mean_velocity_m_s)?;
            if u <= 0.0 {
                return Err(invalid(
                    f,
                    &format!("{key}.mean_velocity_m_s"),
                    format!("the inflow velocity must point into the domain (+x), got {u}"),
                ));
            }
            VelocityProfile::LogLaw {
                friction_velocity_m_s: log_law_friction_velocity(u, &section, nu_m2_s),
                kinematic_viscosity_m2_s: nu_m2_s,
            }
        }
        VelocityProfileSpec::Layers => {
            if inflow.phases.is_empty() {
                return Err(invalid(
                    f,
                    "open_boundary.inflow.phase",
                    "a layered inflow needs [[open_boundary.inflow.phase]] bands, each with its velocity_m_s",
                ));
            }
            let mut layers = Vec::new();
            for (k, b) in inflow.phases.iter().enumerate() {
                let name = format!("open_boundary.inflow.phase[{k}].velocity_m_s");
                let u = b.velocity_m_s.ok_or_else(|| {
                    invalid(f, &name, "a layered inflow needs every band's velocity")
                })?;
                if !u.is_finite() {
                    return Err(invalid(f, &name, format!("must be finite, got {u}")));
                }
                layers.push([b.lower_m, b.upper_m, u]);
            }
            VelocityProfile::Layers { layers }
        }
        VelocityProfileSpec::Table { points, file } => {
            let points = match (points, file) {
                (Some(p), None) => {
                    check_points(f, &format!("{key}.points"), p, "y values")?;
                    p.clone()
                }
                (None, Some(name)) => read_table(f, &format!("{key}.file"), name)?,
                _ => {
                    return Err(invalid(
                        f,
                        key,
                        "a table profile needs exactly one of `points` and `file`",
                    ))
                }
            };
            let (y0, height) = section.y_extent_m();
            let slack = ROUNDING_SLACK * height;
            if let Some(k) = points
                .iter()
                .position(|p| p[0] < y0 - slack || p[0] > y0 + height + slack)
            {
                let which = if file.is_some() { "file" } else { "points" };
                return Err(invalid(
                    f,
                    &format!("{key}.{which}"),
                    format!(
                        "point {k} at y = {} m lies outside the section, whose heights span [{y0}, {}] m",
                        points[k][0],
                        y0 + height
                    ),
                ));
            }
            VelocityProfile::Table { points }
        }
        VelocityProfileSpec::Grid { y_m, z_m, u_m_s } => {
            VelocityProfile::Grid(grid_table(f, g, y_m, z_m, u_m_s)?)
        }
    })
}

/// A (y, z) grid profile: 3D, nodes strictly increasing and within the section's bounding
/// box (the domain's z range for a channel), one finite value per node.
fn grid_table(
    f: &Path,
    g: &Geometry<'_>,
    y_m: &[f64],
    z_m: &[f64],
    u_m_s: &[Vec<f64>],
) -> Result<GridTable, CaseError> {
    let key = "open_boundary.inflow.velocity";
    if g.lower_m.len() != 3 {
        return Err(invalid(
            f,
            &format!("{key}.profile"),
            "a grid over (y, z) needs a 3D case; a 2D section is a table over y",
        ));
    }
    // The section's bounding box is the domain's y–z section (a pipe's is its square).
    let extent = |a: usize| (g.lower_m[a], g.upper_m[a] - g.lower_m[a]);
    let ((y0, height), (z0, depth)) = (extent(1), extent(2));
    for (name, nodes, lo, extent) in [("y_m", y_m, y0, height), ("z_m", z_m, z0, depth)] {
        let key = format!("{key}.{name}");
        if nodes.is_empty() {
            return Err(invalid(f, &key, "needs at least one node"));
        }
        for (k, &v) in nodes.iter().enumerate() {
            let slack = ROUNDING_SLACK * extent;
            if !(v.is_finite() && v >= lo - slack && v <= lo + extent + slack) {
                return Err(invalid(
                    f,
                    &key,
                    format!(
                        "node {k} at {v} m lies outside the section, which spans [{lo}, {}] m along this axis",
                        lo + extent
                    ),
                ));
            }
            if k > 0 && v <= nodes[k - 1] {
                return Err(invalid(
                    f,
                    &key,
                    format!(
                        "the nodes must increase strictly: node {k} is {v} after {}",
                        nodes[k - 1]
                    ),
                ));
            }
        }
    }
    let key = format!("{key}.u_m_s");
    if u_m_s.len() != y_m.len() {
        return Err(invalid(
            f,
            &key,
            format!(
                "{} rows for {} y nodes: one row per y node",
                u_m_s.len(),
                y_m.len()
            ),
        ));
    }
    for (i, row) in u_m_s.iter().enumerate() {
        if row.len() != z_m.len() {
            return Err(invalid(
                f,
                &key,
                format!("row {i} has {} values for {} z nodes", row.len(), z_m.len()),
            ));
        }
        if let Some(j) = row.iter().position(|u| !u.is_finite()) {
            return Err(invalid(
                f,
                &key,
                format!("the value at row {i}, column {j} is not finite"),
            ));
        }
    }
    Ok(GridTable {
        y_m: y_m.to_vec(),
        z_m: z_m.to_vec(),
        u_m_s: u_m_s.to_vec(),
    })
}

fn time_function(f: &Path, spec: &TimeFunctionSpec) -> Result<TimeFunction, CaseError> {
    let key = "open_boundary.inflow.time_function";
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(invalid(
                f,
                &format!("{key}.{name}"),
                format!("must be a positive finite number, got {v}"),
            ))
        }
    };
    Ok(match spec {
        TimeFunctionSpec::Constant => TimeFunction::Constant,
        TimeFunctionSpec::Ramp { duration_s } => TimeFunction::Ramp {
            duration_s: positive("duration_s", *duration_s)?,
        },
        TimeFunctionSpec::Sinusoid {
            amplitude_ratio,
            period_s,
        } => {
            if !(amplitude_ratio.is_finite() && amplitude_ratio.abs() < 1.0) {
                return Err(invalid(
                    f,
                    &format!("{key}.amplitude_ratio"),
                    format!(
                        "must lie in (-1, 1) so the inflow never reverses, got {amplitude_ratio}"
                    ),
                ));
            }
            TimeFunction::Sinusoid {
                amplitude_ratio: *amplitude_ratio,
                period_s: positive("period_s", *period_s)?,
            }
        }
        TimeFunctionSpec::Table { points } => {
            check_points(f, &format!("{key}.points"), points, "times")?;
            TimeFunction::Table {
                points: points.clone(),
            }
        }
    })
}
