//! What the user reads: the `check` report, the header of the resolved `case.toml`, and
//! validation charts.

use crate::case::ResolvedCase;
use crate::io::chart::{Chart, Panel, Scale, Series, Style};
use crate::memory::run_memory_bytes as run_memory;
use crate::particles::{Kind, Particles};
use crate::setup;
use crate::validation::co_current::CoCurrent;
use crate::validation::hydrostatic::{Hydrostatic, HydrostaticErrors};
use crate::validation::open_channel::DevelopingPipeReport;
use crate::validation::poiseuille::{Poiseuille, Section};
use std::fmt::Write as _;
use std::path::Path;

/// Initial particle counts of a case, by kind name, as the setup places them (without
/// building the particle store: `check` and a sweep's dry run allocate none).
pub fn counts(case: &ResolvedCase) -> std::collections::BTreeMap<String, usize> {
    setup::counts(case)
}

/// The `pipesph check` report.
pub fn describe(case: &ResolvedCase) -> String {
    let mut s = String::new();
    let counts = counts(case);
    let total: usize = counts.values().sum();
    let _ = writeln!(
        s,
        "case            {} ({}D) from {}",
        case.file.name,
        case.dimension,
        case.source.display()
    );
    let _ = writeln!(
        s,
        "particles       {total} total: {}",
        counts
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "spacing         dx = {:.4e} m, h = {:.4e} m (h/dx = {}), support 2h = {:.4e} m",
        case.dx_m, case.h_m, case.file.particles.smoothing_length_ratio, case.support_m
    );
    for p in &case.phases {
        let _ = writeln!(
            s,
            "phase {:<9} rho0 = {} kg/m^3, mu = {:.4e} Pa s, c0 = {:.4e} m/s, Mach = {:.4} (velocity scale {:.4e} m/s)",
            p.name, p.rest_density_kg_m3, p.dynamic_viscosity_pa_s, p.sound_speed_m_s, p.mach, p.velocity_scale_m_s
        );
    }
    if let Some(open) = &case.open {
        let l = open.layout;
        let dx = case.dx_m;
        let _ = writeln!(
            s,
            "open boundary   inflow [{:.4e}, {:.4e}) m ({} layers) | buffer to {:.4e} m ({:.1} dx) | fluid to {:.4e} m ({:.1} dx) | outflow to outlet {:.4e} m ({:.1} dx)",
            l.x_in0_m,
            l.x_in1_m,
            (l.inflow_length_m() / dx).round(),
            l.x_b1_m,
            l.buffer_length_m() / dx,
            l.x_o0_m,
            l.fluid_length_m() / dx,
            l.x_max_m,
            l.outflow_length_m() / dx
        );
    }
    let t = &case.time_step;
    let _ = writeln!(
        s,
        "time step       dt = {:.4e} s ({} limit; acoustic {:.4e} s, viscous {:.4e} s, body force {:.4e} s)",
        t.min(),
        t.limiting(),
        t.acoustic_s,
        t.viscous_s,
        t.force_s
    );
    let _ = writeln!(
        s,
        "steps           about {} to t = {} s, {} snapshots",
        case.steps_estimate,
        case.file.time.end_s,
        ((case.file.time.end_s / case.file.time.output_interval_s).ceil() as u64).saturating_add(1)
    );
    let mem = run_memory(
        total as f64,
        case.dimension,
        case.file.particles.smoothing_length_ratio,
        case.file.numerics.neighbour_skin_ratio,
    );
    let _ = writeln!(
        s,
        "memory          about {:.1} MiB",
        mem / (1024.0 * 1024.0)
    );
    let _ = writeln!(s, "limits          {}", case.limits.describe());
    s
}

/// The resolved case as TOML, with the derived quantities as a comment header.
pub fn resolved_case_toml(case: &ResolvedCase) -> String {
    let mut s = String::from(
        "# Resolved by pipesph: every default filled in and every override applied.\n",
    );
    for line in describe(case).lines() {
        let _ = writeln!(s, "# {line}");
    }
    s.push('\n');
    s.push_str(
        &toml::to_string(&case.file)
            .unwrap_or_else(|e| format!("# cannot serialise the case: {e}\n")),
    );
    s
}

/// Chart of SPH velocity profiles against the analytic solution at up to six output times:
/// `DIR/charts/poiseuille_profiles.{png,svg}` (`hagen_poiseuille_profiles` for a pipe, over
/// r/R).
pub fn poiseuille_chart(
    dir: &Path,
    case: &ResolvedCase,
    reference: &Poiseuille,
    profiles: &[(f64, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let picks = pick_times(profiles.len(), 6);
    let mut series = Vec::new();
    let palette: [[u8; 3]; 6] = [
        [0, 114, 178],
        [230, 159, 0],
        [0, 158, 115],
        [204, 121, 167],
        [86, 180, 233],
        [213, 94, 0],
    ];
    let umax = reference.max_velocity();
    let (start, width) = (reference.section.start_m(), reference.section.width_m());
    for (c, &k) in picks.iter().enumerate() {
        let (t, profile) = &profiles[k];
        let color = Some(palette[c % palette.len()]);
        let samples = 101;
        series.push(Series {
            // One legend entry for all analytic lines; the markers carry the times.
            label: if c == 0 {
                "analytic (lines)".into()
            } else {
                String::new()
            },
            points: (0..samples)
                .map(|m| {
                    let y = start + width * m as f64 / (samples - 1) as f64;
                    ((y - start) / width, reference.velocity(y, *t) / umax)
                })
                .collect(),
            style: Style::Line,
            color,
            marker: None,
        });
        series.push(Series {
            label: format!("SPH, t = {t:.3} s"),
            points: profile
                .iter()
                .map(|&(y, u)| ((y - start) / width, u / umax))
                .collect(),
            style: Style::Markers,
            color,
            marker: None,
        });
    }
    let panel = Panel {
        title: match reference.section {
            Section::Plates { .. } => format!(
                "{}: {}D, {} particles across the gap",
                case.file.name,
                case.dimension,
                (width / case.dx_m).round()
            ),
            Section::Pipe { .. } => format!(
                "{}: D/dx = {}",
                case.file.name,
                (2.0 * width / case.dx_m).round()
            ),
        },
        x_label: reference.section.coordinate_label().into(),
        y_label: "u / u_max".into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        x_range: Some((0.0, 1.0)),
        y_range: None,
        series,
        annotations: Vec::new(),
    };
    write_chart(dir, &format!("{}_profiles", reference.name()), panel)
}

/// Chart of each phase's final SPH profile against the steady analytic solution:
/// `DIR/charts/co_current_profile.{png,svg}`. The velocity axis is logarithmic when the two
/// phases' velocities differ by more than a factor of 100 (the paper's log-scale panel).
pub fn co_current_chart<const D: usize>(
    dir: &Path,
    case: &ResolvedCase,
    reference: &CoCurrent,
    particles: &Particles<D>,
    time_s: f64,
) -> Result<(), String> {
    let profiles = reference.profiles(particles, case.dx_m);
    let samples = 201;
    let mut analytic: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    for m in 0..samples {
        let y = reference.y0_m + reference.gap_m * m as f64 / (samples - 1) as f64;
        let (u, phase) = reference.velocity(y);
        analytic[phase].push(((y - reference.y0_m) / reference.gap_m, u));
    }
    let peak = |v: &[(f64, f64)]| v.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let (p0, p1) = (peak(&analytic[0]), peak(&analytic[1]));
    let log = p0.min(p1) > 0.0 && p0.max(p1) / p0.min(p1) > 100.0;
    let palette: [[u8; 3]; 2] = [[0, 114, 178], [213, 94, 0]];
    let mut series = Vec::new();
    for k in 0..2 {
        let name = &case.phases[k].name;
        series.push(Series {
            label: format!("{name}, analytic"),
            points: analytic[k].clone(),
            style: Style::Line,
            color: Some(palette[k]),
            marker: None,
        });
        series.push(Series {
            label: format!("{name}, SPH"),
            points: profiles[k]
                .iter()
                .map(|&(y, u)| ((y - reference.y0_m) / reference.gap_m, u))
                .collect(),
            style: Style::Markers,
            color: Some(palette[k]),
            marker: None,
        });
    }
    let ratio = case.phases[0].rest_density_kg_m3 / case.phases[1].rest_density_kg_m3;
    let panel = Panel {
        title: format!("{}: rho1/rho2 = {ratio}, t = {time_s:.3} s", case.file.name),
        x_label: "y / H".into(),
        y_label: "u [m/s]".into(),
        x_scale: Scale::Linear,
        y_scale: if log { Scale::Log10 } else { Scale::Linear },
        x_range: Some((0.0, 1.0)),
        y_range: None,
        series,
        annotations: Vec::new(),
    };
    write_chart(dir, "co_current_profile", panel)
}

/// Writes a one-panel chart as `DIR/charts/<stem>.{png,svg}`.
/// Chart of the final gauge pressure of every fluid particle against method.md I.3:
/// `DIR/charts/hydrostatic_pressure.{png,svg}`, height against (p − p_top)/(ρ_1 g H_1).
pub fn hydrostatic_chart<const D: usize>(
    dir: &Path,
    case: &ResolvedCase,
    reference: &Hydrostatic,
    particles: &Particles<D>,
    errors: &HydrostaticErrors,
) -> Result<(), String> {
    let scale = reference.scale_pa();
    let samples = 201;
    let analytic = (0..samples)
        .map(|m| {
            let y = reference.y0_m + reference.height_m * m as f64 / (samples - 1) as f64;
            (
                reference.gauge_pa(y) / scale,
                (y - reference.y0_m) / reference.height_m,
            )
        })
        .collect();
    let mut series = vec![Series {
        label: "analytic".into(),
        points: analytic,
        style: Style::Line,
        color: Some([0, 0, 0]),
        marker: None,
    }];
    let colours: [[u8; 3]; 2] = [[0, 114, 178], [213, 94, 0]];
    for (k, phase) in [reference.heavy, reference.light].into_iter().enumerate() {
        series.push(Series {
            label: format!("SPH, {}", case.phases[phase as usize].name),
            points: (0..particles.len())
                .filter(|&i| particles.kind[i] == Kind::Fluid as u8 && particles.phase[i] == phase)
                .map(|i| {
                    (
                        (particles.p_pa[i] as f64 - errors.p_top_pa) / scale,
                        (particles.pos_m[1][i] - reference.y0_m) / reference.height_m,
                    )
                })
                .collect(),
            style: Style::Markers,
            color: Some(colours[k]),
            marker: None,
        });
    }
    let panel = Panel {
        title: format!(
            "{}: binned error {:.2} %, worst particle {:.2} %",
            case.file.name,
            100.0 * errors.pressure_profile,
            100.0 * errors.pressure_particle_max
        ),
        x_label: "(p - p_top) / (rho_1 g H_1)".into(),
        y_label: "y / H".into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        x_range: None,
        y_range: Some((0.0, 1.0)),
        series,
        annotations: Vec::new(),
    };
    write_chart(dir, "hydrostatic_pressure", panel)
}

/// Chart of a developing pipe's centreline velocity along x against its reference:
/// `DIR/charts/developing_pipe_centreline.{png,svg}`, u/U_b over x/D from the buffer threshold.
pub fn developing_pipe_chart(
    dir: &Path,
    case: &ResolvedCase,
    report: &DevelopingPipeReport,
    diameter_m: f64,
) -> Result<(), String> {
    let scaled = |points: &[(f64, f64)]| {
        points
            .iter()
            .map(|&(x, u)| (x / diameter_m, u / report.bulk_velocity_m_s))
            .collect()
    };
    let series = vec![
        Series {
            label: "boundary-layer reference (disc r < dx)".into(),
            points: scaled(&report.reference_centreline_m_s),
            style: Style::Line,
            color: Some([0, 0, 0]),
            marker: None,
        },
        Series {
            label: "SPH, steady window".into(),
            points: scaled(&report.centreline_m_s),
            style: Style::Markers,
            color: Some([0, 114, 178]),
            marker: None,
        },
    ];
    let panel = Panel {
        title: format!(
            "{}: Re = {:.0}, centreline error {:.2} %, profile at the threshold {:.2} %",
            case.file.name,
            report.reynolds,
            100.0 * report.centreline_error,
            100.0 * report.profile_error
        ),
        x_label: "x / D from the buffer threshold".into(),
        y_label: "u_centreline / U_b".into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        x_range: None,
        y_range: None,
        series,
        annotations: Vec::new(),
    };
    write_chart(dir, "developing_pipe_centreline", panel)
}

fn write_chart(dir: &Path, stem: &str, panel: Panel) -> Result<(), String> {
    let charts = dir.join("charts");
    std::fs::create_dir_all(&charts).map_err(|e| format!("{}: {e}", charts.display()))?;
    Chart::single(panel)
        .write_png_and_svg(&charts.join(stem))
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Up to `n` indices spread over `len` samples, always including the last.
fn pick_times(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    // Early times change fastest: space the picks geometrically.
    let mut out: Vec<usize> = (0..n)
        .map(|k| {
            let f = (k as f64 / (n - 1) as f64).powi(2);
            ((len - 1) as f64 * f).round() as usize
        })
        .collect();
    out.dedup();
    out
}
