//! The validation of a run: the case's analytic references, built from the resolved case,
//! sampled at every output time and judged at the end (entries of `summary.json`, steady
//! windows, charts), and the open-boundary monitor that also feeds `series.h5`.

use super::record::{phase_masses, Observed, RunRecord};
use super::{chart_error, OpenSummary, RunError, ValidationSample};
use crate::boundaries::profile::CrossSection;
use crate::case::schema::{CoCurrentLayout, OpenReferenceSpec, ValidationSpec};
use crate::case::ResolvedCase;
use crate::report;
use crate::solver::Solver;
use crate::validation::co_current::{self, CoCurrent, Layout};
use crate::validation::hydrostatic::Hydrostatic;
use crate::validation::open_channel::{self, OpenMonitor};
use crate::validation::pipe_stokes::LayeredPipe;
use crate::validation::poiseuille::{Poiseuille, Section, STEADY_TOLERANCE, TRANSIENT_TOLERANCE};
use crate::validation::steady::{self, Steadiness, WindowScales};
use crate::validation::stratified_pipe::{self, StratifiedPipe};
use crate::validation::turbulent_channel::TurbulenceReference;
use crate::validation::ValidationEntry;
use std::path::Path;

/// The Poiseuille reference of a case (plates or pipe), if it has one.
pub fn poiseuille_reference(case: &ResolvedCase) -> Option<(Poiseuille, f64)> {
    let (section, frame_velocity_m_s, steady_from_s) = match &case.file.validation {
        Some(ValidationSpec::Poiseuille { steady_from_s }) => (
            Section::Plates {
                gap_m: case.upper_m[1] - case.lower_m[1],
                y0_m: case.lower_m[1],
            },
            case.channel_wall_velocity_m_s(),
            *steady_from_s,
        ),
        Some(ValidationSpec::HagenPoiseuille { steady_from_s }) => {
            let pipe = case.file.pipe.as_ref()?;
            (
                Section::pipe(pipe.radius_m, case.pipe_axis_m()),
                pipe.axial_velocity_m_s,
                *steady_from_s,
            )
        }
        _ => return None,
    };
    let phase = &case.phases[0];
    Some((
        Poiseuille {
            force_m_s2: phase.body_acceleration_m_s2[0],
            nu_m2_s: phase.dynamic_viscosity_pa_s / phase.rest_density_kg_m3,
            section,
            frame_velocity_m_s,
        },
        steady_from_s,
    ))
}

/// The stratified-pipe reference of a case, if it has one, with its steady time and phase
/// names.
pub fn stratified_pipe_reference(
    case: &ResolvedCase,
) -> Option<(StratifiedPipe, f64, [String; 2])> {
    let Some(ValidationSpec::StratifiedPipe {
        steady_from_s,
        interface_height_m,
    }) = &case.file.validation
    else {
        return None;
    };
    let (pipe, p) = (case.file.pipe.as_ref()?, &case.phases);
    let layered = LayeredPipe {
        radius_m: pipe.radius_m,
        interface_height_m: *interface_height_m,
        mu_pa_s: [p[0].dynamic_viscosity_pa_s, p[1].dynamic_viscosity_pa_s],
        force_n_m3: [0, 1].map(|k| p[k].rest_density_kg_m3 * p[k].body_acceleration_m_s2[0]),
    };
    let centre_m = case.pipe_axis_m();
    Some((
        StratifiedPipe::new(layered, centre_m, pipe.axial_velocity_m_s),
        *steady_from_s,
        [p[0].name.clone(), p[1].name.clone()],
    ))
}

/// The co-current reference of a case, if it has one, with its steady time and phase names.
pub fn co_current_reference(case: &ResolvedCase) -> Option<(CoCurrent, f64, [String; 2])> {
    let Some(ValidationSpec::CoCurrent {
        steady_from_s,
        layout,
    }) = &case.file.validation
    else {
        return None;
    };
    let layout = match layout {
        CoCurrentLayout::Stacked { interface_height_m } => Layout::Stacked {
            interface_height_m: *interface_height_m,
        },
        CoCurrentLayout::CoreAnnular { core_half_width_m } => Layout::CoreAnnular {
            core_half_width_m: *core_half_width_m,
        },
    };
    let p = &case.phases;
    Some((
        co_current_of(case, layout, case.channel_wall_velocity_m_s()),
        *steady_from_s,
        [p[0].name.clone(), p[1].name.clone()],
    ))
}

/// The two-layer analytic solution for the channel of `case` with its first two phases.
fn co_current_of(case: &ResolvedCase, layout: Layout, frame_velocity_m_s: f64) -> CoCurrent {
    let p = &case.phases;
    CoCurrent {
        layout,
        y0_m: case.lower_m[1],
        gap_m: case.upper_m[1] - case.lower_m[1],
        force_n_m3: std::array::from_fn(|k| {
            p[k].rest_density_kg_m3 * p[k].body_acceleration_m_s2[0]
        }),
        mu_pa_s: std::array::from_fn(|k| p[k].dynamic_viscosity_pa_s),
        rho_kg_m3: std::array::from_fn(|k| p[k].rest_density_kg_m3),
        frame_velocity_m_s,
    }
}

/// The open-channel monitor of a case with open boundaries.
pub fn open_monitor<const D: usize>(
    case: &ResolvedCase,
    solver: &Solver<D>,
) -> Option<OpenMonitor> {
    let open = case.open.as_ref()?;
    let reference = match &case.file.validation {
        Some(ValidationSpec::InflowOutflow {
            steady_from_s,
            reference,
        }) => Some((
            match reference {
                OpenReferenceSpec::Poiseuille => open_channel::Reference::Poiseuille,
                OpenReferenceSpec::Stacked { interface_height_m } => {
                    open_channel::Reference::Stacked(co_current_of(
                        case,
                        Layout::Stacked {
                            interface_height_m: *interface_height_m,
                        },
                        0.0,
                    ))
                }
                // ν of the first phase (the turbulent cases give every phase the water's).
                OpenReferenceSpec::TurbulentChannel { exponent }
                | OpenReferenceSpec::TurbulentPipe { exponent } => {
                    let first = &case.phases[0];
                    open_channel::Reference::Turbulent {
                        exponent: *exponent,
                        kinematic_viscosity_m2_s: first.dynamic_viscosity_pa_s
                            / first.rest_density_kg_m3,
                    }
                }
            },
            *steady_from_s,
        )),
        _ => None,
    };
    let section = match open.section {
        CrossSection::Circle { radius_m, .. } => std::f64::consts::PI * radius_m * radius_m,
        CrossSection::Channel { .. } => (1..D).map(|a| case.upper_m[a] - case.lower_m[a]).product(),
    };
    let first = &case.phases[0];
    Some(OpenMonitor::new(
        open,
        reference,
        (
            section,
            first.dynamic_viscosity_pa_s / first.rest_density_kg_m3,
        ),
        &solver.particles,
        case.phases.len(),
    ))
}

/// The hydrostatic two-layer reference of a case, if it has one.
pub fn hydrostatic_reference(case: &ResolvedCase) -> Option<Hydrostatic> {
    let Some(ValidationSpec::Hydrostatic { interface_height_m }) = &case.file.validation else {
        return None;
    };
    let p = &case.phases;
    let (heavy, light) = if p[0].rest_density_kg_m3 >= p[1].rest_density_kg_m3 {
        (0u8, 1u8)
    } else {
        (1, 0)
    };
    let g = case.file.physics.gravity_m_s2.as_ref()?;
    Some(Hydrostatic {
        heavy,
        light,
        rho_heavy_kg_m3: p[heavy as usize].rest_density_kg_m3,
        rho_light_kg_m3: p[light as usize].rest_density_kg_m3,
        g_m_s2: -g[1],
        y0_m: case.lower_m[1],
        height_m: case.upper_m[1] - case.lower_m[1],
        interface_height_m: *interface_height_m,
    })
}

/// Largest value of `name` over the samples at or after (`steady`) or before `steady_from_s`.
fn max_error(
    samples: &[ValidationSample],
    name: &str,
    steady_from_s: f64,
    steady: bool,
) -> Option<f64> {
    samples
        .iter()
        .filter(|s| s.name == name && (s.time_s >= steady_from_s) == steady)
        .map(|s| s.relative_l2)
        .reduce(f64::max)
}

/// The references of a case and what they observed.
pub(super) struct Validators {
    poiseuille: Option<(Poiseuille, f64)>,
    co_current: Option<(CoCurrent, f64, [String; 2])>,
    stratified_pipe: Option<(StratifiedPipe, f64, [String; 2])>,
    hydrostatic: Option<Hydrostatic>,
    /// The open-boundary monitor (cases with open boundaries).
    pub(super) open_monitor: Option<OpenMonitor>,
    /// The samples so far (carried in checkpoints).
    pub(super) observed: Observed,
    phase_names: Vec<String>,
}

/// What the validation concludes at the end of a run.
pub(super) struct Judged {
    pub(super) validation: Vec<ValidationEntry>,
    pub(super) steady_state: Vec<Steadiness>,
    pub(super) validation_series: Vec<ValidationSample>,
    pub(super) open_summary: Option<OpenSummary>,
    pub(super) turbulence_reference: Option<TurbulenceReference>,
}

impl Validators {
    /// The references of `case`, with what a restart's checkpoint `record` observed before.
    pub(super) fn new<const D: usize>(
        case: &ResolvedCase,
        solver: &Solver<D>,
        mut record: RunRecord,
    ) -> Self {
        let hydrostatic = hydrostatic_reference(case);
        let mut open_monitor = open_monitor(case, solver);
        if let (Some(m), Some(state)) = (open_monitor.as_mut(), record.open_monitor.take()) {
            m.restore(state);
        }
        let observed = Observed::new(
            record,
            &solver.particles,
            case.phases.len(),
            hydrostatic.as_ref(),
            case.dx_m,
        );
        Self {
            poiseuille: poiseuille_reference(case),
            co_current: co_current_reference(case),
            stratified_pipe: stratified_pipe_reference(case),
            hydrostatic,
            open_monitor,
            observed,
            phase_names: case.phases.iter().map(|p| p.name.clone()).collect(),
        }
    }

    /// The names of the case's phases.
    pub(super) fn phase_names(&self) -> &[String] {
        &self.phase_names
    }

    /// After every step: the open-boundary monitor observes it; returns its row of `series.h5`.
    pub(super) fn after_step<const D: usize>(&mut self, solver: &Solver<D>) -> Option<&[f64]> {
        let (m, open) = (self.open_monitor.as_mut()?, solver.open.as_ref()?);
        m.observe(&solver.particles, open, solver.time_s, solver.dt_s);
        Some(m.row())
    }

    /// At an output time: every reference's error.
    pub(super) fn at_output<const D: usize>(&mut self, solver: &Solver<D>, case: &ResolvedCase) {
        let Self {
            poiseuille: reference,
            co_current,
            stratified_pipe,
            hydrostatic,
            open_monitor,
            observed,
            ..
        } = self;
        let t = solver.time_s;
        let sample = |name: String, relative_l2: f64| ValidationSample {
            name,
            time_s: t,
            relative_l2,
        };
        if let Some((reference, _)) = &reference {
            let profile = reference.profile(&solver.particles, case.dx_m);
            let e = reference.relative_l2(&profile, t);
            observed.samples.push(sample(reference.name().into(), e));
            observed.profiles.push((t, profile));
            observed.mean_velocities.push((
                t,
                steady::phase_mean_velocities(&solver.particles, 1, reference.frame_velocity_m_s),
            ));
        }
        if let Some(reference) = &hydrostatic {
            let fitted = reference.errors(&solver.particles, case.dx_m, None);
            let held = reference.errors(
                &solver.particles,
                case.dx_m,
                observed.hydrostatic_p_top_start_pa,
            );
            for (name, e) in [
                ("hydrostatic_pressure_profile", fitted.pressure_profile),
                (
                    "hydrostatic_light_pressure_profile",
                    fitted.light_pressure_profile,
                ),
                (
                    "hydrostatic_pressure_profile_level_held",
                    held.pressure_profile,
                ),
                (
                    "hydrostatic_light_pressure_profile_level_held",
                    held.light_pressure_profile,
                ),
            ] {
                observed.samples.push(sample(name.into(), e));
            }
        }
        if let Some((reference, _, names)) = &co_current {
            let errors = reference.relative_l2(&reference.profiles(&solver.particles, case.dx_m));
            for (name, e) in names.iter().zip(errors) {
                observed
                    .samples
                    .push(sample(format!("co_current_{name}"), e));
            }
            observed.mean_velocities.push((
                t,
                steady::phase_mean_velocities(&solver.particles, 2, reference.frame_velocity_m_s),
            ));
        }
        if let Some((reference, _, names)) = &stratified_pipe {
            let errors = reference.relative_l2(&reference.profiles(&solver.particles, case.dx_m));
            let length_m = case.upper_m[0] - case.lower_m[0];
            let rates = reference.sph_flow_rates(&solver.particles, length_m);
            let exact = reference.flow_rates();
            for (k, name) in names.iter().enumerate() {
                observed
                    .samples
                    .push(sample(format!("stratified_pipe_{name}"), errors[k]));
                observed.samples.push(sample(
                    format!("stratified_pipe_{name}_flow_rate"),
                    (rates[k] / exact[k] - 1.0).abs(),
                ));
            }
            observed.mean_velocities.push((
                t,
                steady::phase_mean_velocities(&solver.particles, 2, reference.frame_velocity_m_s),
            ));
        }
        if let (Some(m), Some(open)) = (open_monitor.as_mut(), solver.open.as_ref()) {
            for (name, e) in m.interval_errors(solver.time_s, &open.totals) {
                observed.samples.push(sample(name, e));
            }
        }
    }

    /// The checkpoint's record of what the validation observed; `series_rows` are the rows of
    /// `series.h5` a restart keeps.
    pub(super) fn checkpoint_record(
        &self,
        series_rows: Option<&[usize]>,
    ) -> Option<serde_json::Value> {
        RunRecord::to_checkpoint(&self.observed, self.open_monitor.as_ref(), series_rows)
    }

    /// The verdicts at the end of the run, with the charts (a chart that cannot be written
    /// sets `error` unless it holds an earlier one).
    pub(super) fn judge<const D: usize>(
        self,
        solver: &Solver<D>,
        case: &ResolvedCase,
        dir: &Path,
        error: &mut Option<RunError>,
    ) -> Judged {
        let mut validation = Vec::new();
        let steady_state = self.steady_windows(solver, case, &mut validation);
        self.profile_entries(solver, case, dir, error, &mut validation);
        self.hydrostatic_entries(solver, case, dir, error, &mut validation);
        let (open_summary, turbulence_reference) = self.open_entries(solver, case, &mut validation);
        let pipe = open_summary
            .as_ref()
            .and_then(|o| o.developing_pipe.as_ref());
        if let (Some(report), Some(radius)) = (pipe, case.file.pipe.as_ref().map(|p| p.radius_m)) {
            if case.file.output.charts && error.is_none() {
                *error = report::developing_pipe_chart(dir, case, report, 2.0 * radius)
                    .map_err(chart_error(dir))
                    .err();
            }
        }
        Judged {
            validation,
            steady_state,
            validation_series: self.observed.samples,
            open_summary,
            turbulence_reference,
        }
    }

    /// Each phase's steady window, judged for drift and precision ([`steady`]): its entries go
    /// to `validation`.
    fn steady_windows<const D: usize>(
        &self,
        solver: &Solver<D>,
        case: &ResolvedCase,
        validation: &mut Vec<ValidationEntry>,
    ) -> Vec<Steadiness> {
        let Self {
            poiseuille: reference,
            co_current,
            stratified_pipe,
            observed,
            ..
        } = self;
        let mut steady_state = Vec::new();
        // The run's mean step (the last step is clipped to land on an output time).
        let mean_dt_s = solver.time_s / solver.step.max(1) as f64;
        let mut judge_window = |name: String, phase: usize, steady_from: f64, s: WindowScales| {
            let window: Vec<(f64, f64)> = observed
                .mean_velocities
                .iter()
                .filter(|(t, _)| *t >= steady_from)
                .filter_map(|(t, u)| u.get(phase).map(|&u| (*t, u)))
                .collect();
            if window.is_empty() {
                return; // The run ended before its window, as the `_steady_max` entries say.
            }
            let judged = steady::assess(&name, &window, s);
            validation.extend(judged.entries(s.tolerance));
            steady_state.push(judged);
        };
        if let Some((reference, steady_from)) = &reference {
            let profile = reference.profile(&solver.particles, case.dx_m);
            judge_window(
                reference.name().into(),
                0,
                *steady_from,
                WindowScales {
                    tolerance: STEADY_TOLERANCE,
                    velocity_scale_m_s: reference.velocity_scale(&profile),
                    relaxation_time_s: reference.relaxation_time_s(),
                    dt_s: mean_dt_s,
                },
            );
        }
        if let Some((reference, steady_from, names)) = &co_current {
            let scales =
                reference.velocity_scales(&reference.profiles(&solver.particles, case.dx_m));
            let relaxation_time_s = reference.relaxation_time_s();
            for (k, name) in names.iter().enumerate() {
                judge_window(
                    format!("co_current_{name}"),
                    k,
                    *steady_from,
                    WindowScales {
                        tolerance: co_current::STEADY_TOLERANCE,
                        velocity_scale_m_s: scales[k],
                        relaxation_time_s,
                        dt_s: mean_dt_s,
                    },
                );
            }
        }
        if let Some((reference, steady_from, names)) = &stratified_pipe {
            let scales =
                reference.velocity_scales(&reference.profiles(&solver.particles, case.dx_m));
            let densities = [0, 1].map(|k| case.phases[k].rest_density_kg_m3);
            let relaxation_time_s = reference.relaxation_time_s(densities);
            for (k, name) in names.iter().enumerate() {
                judge_window(
                    format!("stratified_pipe_{name}"),
                    k,
                    *steady_from,
                    WindowScales {
                        tolerance: stratified_pipe::STEADY_TOLERANCE,
                        velocity_scale_m_s: scales[k],
                        relaxation_time_s,
                        dt_s: mean_dt_s,
                    },
                );
            }
        }
        steady_state
    }

    /// The Poiseuille and co-current profile entries, and their charts.
    fn profile_entries<const D: usize>(
        &self,
        solver: &Solver<D>,
        case: &ResolvedCase,
        dir: &Path,
        error: &mut Option<RunError>,
        validation: &mut Vec<ValidationEntry>,
    ) {
        let Self {
            poiseuille: reference,
            co_current,
            stratified_pipe,
            observed,
            ..
        } = self;
        let samples = &observed.samples;
        let profiles = &observed.profiles;
        if let Some((reference, steady_from)) = &reference {
            let key = reference.name();
            let transient = max_error(samples, key, *steady_from, false);
            let steady = max_error(samples, key, *steady_from, true);
            for (name, value, tolerance) in [
                (
                    format!("{key}_transient_max"),
                    transient,
                    TRANSIENT_TOLERANCE,
                ),
                (format!("{key}_steady_max"), steady, STEADY_TOLERANCE),
            ] {
                if let Some(value) = value {
                    validation.push(ValidationEntry::within(
                        name,
                        "relative_l2_velocity_profile",
                        value,
                        tolerance,
                    ));
                }
            }
            if case.file.output.charts && !profiles.is_empty() && error.is_none() {
                *error = report::poiseuille_chart(dir, case, reference, profiles)
                    .map_err(chart_error(dir))
                    .err();
            }
        }
        if let Some((reference, steady_from, names)) = &co_current {
            if case.file.output.charts && error.is_none() {
                *error = report::co_current_chart(
                    dir,
                    case,
                    reference,
                    &solver.particles,
                    solver.time_s,
                )
                .map_err(chart_error(dir))
                .err();
            }
            for name in names {
                let key = format!("co_current_{name}");
                if let Some(value) = max_error(samples, &key, *steady_from, true) {
                    validation.push(ValidationEntry::within(
                        format!("{key}_steady_max"),
                        "relative_l2_velocity_profile",
                        value,
                        co_current::STEADY_TOLERANCE,
                    ));
                }
            }
        }
        if let Some((_, steady_from, names)) = &stratified_pipe {
            for name in names {
                for (key, metric) in [
                    (
                        format!("stratified_pipe_{name}"),
                        "relative_l2_section_profile",
                    ),
                    (
                        format!("stratified_pipe_{name}_flow_rate"),
                        "relative_error_flow_rate",
                    ),
                ] {
                    if let Some(value) = max_error(samples, &key, *steady_from, true) {
                        validation.push(ValidationEntry::within(
                            format!("{key}_steady_max"),
                            metric,
                            value,
                            stratified_pipe::STEADY_TOLERANCE,
                        ));
                    }
                }
            }
        }
    }

    /// The hydrostatic tank's entries (a linear list) and its chart.
    fn hydrostatic_entries<const D: usize>(
        &self,
        solver: &Solver<D>,
        case: &ResolvedCase,
        dir: &Path,
        error: &mut Option<RunError>,
        validation: &mut Vec<ValidationEntry>,
    ) {
        let Self {
            hydrostatic,
            observed,
            ..
        } = self;
        if let Some(reference) = &hydrostatic {
            let e = reference.errors(&solver.particles, case.dx_m, None);
            let held = reference.errors(
                &solver.particles,
                case.dx_m,
                observed.hydrostatic_p_top_start_pa,
            );
            let masses_end = phase_masses(&solver.particles, case.phases.len());
            let mut entry = |name: &str, metric: &str, value: f64, tolerance: f64| {
                validation.push(ValidationEntry::within(name, metric, value, tolerance))
            };
            use crate::validation::hydrostatic as hs;
            entry(
                "hydrostatic_pressure_profile",
                "max_binned_pressure_error_over_rho1_g_h1",
                e.pressure_profile,
                hs::PRESSURE_TOLERANCE,
            );
            entry(
                "hydrostatic_light_pressure_profile",
                "max_binned_light_phase_pressure_error_over_rho2_g_(h_minus_h1)",
                e.light_pressure_profile,
                hs::PRESSURE_TOLERANCE,
            );
            entry(
                "hydrostatic_pressure_profile_level_held",
                "max_binned_pressure_error_over_rho1_g_h1_with_p_top_at_its_start_value",
                held.pressure_profile,
                hs::PRESSURE_TOLERANCE,
            );
            entry(
                "hydrostatic_light_pressure_profile_level_held",
                "max_binned_light_phase_pressure_error_over_rho2_g_(h_minus_h1)_with_p_top_at_its_start_value",
                held.light_pressure_profile,
                hs::PRESSURE_TOLERANCE,
            );
            entry(
                "hydrostatic_pressure_particle_max",
                "max_particle_pressure_error_over_rho1_g_h1",
                e.pressure_particle_max,
                hs::PRESSURE_TOLERANCE,
            );
            entry(
                "hydrostatic_interface_flatness",
                "interface_height_spread_over_dx",
                e.interface_flatness_dx,
                hs::FLATNESS_TOLERANCE_DX,
            );
            entry(
                "hydrostatic_mixed_particles",
                "particles_on_the_wrong_side",
                e.mixed_particles as f64,
                0.0,
            );
            for (k, (m0, m1)) in observed.masses_start_kg.iter().zip(&masses_end).enumerate() {
                entry(
                    &format!("mass_{}", case.phases[k].name),
                    "relative_mass_change",
                    ((m1 - m0) / m0.max(f64::MIN_POSITIVE)).abs(),
                    0.0,
                );
            }
            if case.file.output.charts && error.is_none() {
                *error = report::hydrostatic_chart(dir, case, reference, &solver.particles, &e)
                    .map_err(chart_error(dir))
                    .err();
            }
        }
    }

    /// The open-boundary entries, the open part of `summary.json` and the turbulent channel's
    /// reference ratios.
    fn open_entries<const D: usize>(
        &self,
        solver: &Solver<D>,
        case: &ResolvedCase,
        validation: &mut Vec<ValidationEntry>,
    ) -> (Option<OpenSummary>, Option<TurbulenceReference>) {
        let Self {
            open_monitor,
            phase_names,
            ..
        } = self;
        let mut open_summary = None;
        let mut turbulence_reference = None;
        if let (Some(m), Some(open)) = (open_monitor.as_ref(), solver.open.as_ref()) {
            validation.extend(m.entries(solver.time_s, &open.totals, phase_names));
            turbulence_reference = m.turbulence_reference(solver.time_s, &open.totals);
            let (rms, speed) = m.ablation();
            let l = open.boundary.layout;
            let u_in = m.bulk_inflow_m_s();
            let rho0 = case.phases[0].rest_density_kg_m3;
            open_summary = Some(OpenSummary {
                zones_m: [l.x_in0_m, l.x_in1_m, l.x_b1_m, l.x_o0_m, l.x_max_m],
                flow_through_s: m.flow_through_s(),
                totals: open.totals.clone(),
                pressure_fluctuation_rms_pa: rms,
                pressure_fluctuation_rms_over_dynamic: rms / (0.5 * rho0 * u_in * u_in),
                pressure_fluctuation_rms_by_zone_pa: m.pressure_fluctuation_by_zone(),
                outflow_speed_ratio_max: speed,
                particle_count_drift_max: m.acc.count_drift_max,
                particle_count_steady_drift_max: m.acc.count_steady_drift_max,
                wall_crossings_max: m.acc.wall_crossings_max,
                beyond_wall_max_dx: m.acc.beyond_wall_max_dx,
                first_wall_crossing: m.acc.first_wall_crossing.clone(),
                profile_error_at_bin_centres: m
                    .steady_profile_errors_at_bin_centres(solver.time_s, &open.totals)
                    .into_iter()
                    .collect(),
                developing_pipe: m.developing_pipe_report(solver.time_s, &open.totals),
                turbulent_pipe_reference: m.turbulent_pipe_reference(solver.time_s, &open.totals),
            });
        }
        (open_summary, turbulence_reference)
    }
}
