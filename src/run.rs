//! Running a case: output directory, time loop with snapshots at output times, progress,
//! validation, `summary.json`.
//!
//! Output layout (a contract; see README "Output"):
//!
//! ```text
//! DIR/case.toml                              resolved case (derived quantities in the header)
//! DIR/particles/particles_NNNNNN.h5part      one H5Part-compatible snapshot per output time
//! DIR/particles.xmf                          XDMF temporal collection, rewritten after each snapshot
//! DIR/summary.json                           status, counts, throughput, validation
//! DIR/series.h5                              open boundaries: per-step time series (flushed at
//!                                            every output time and every 1000 steps)
//! DIR/charts/*.png, *.svg                    validation charts
//! DIR/checkpoints/checkpoint_<step>.ckpt      the complete state at the last two output times
//!                                            (`--restart`; see `io::checkpoint`)
//! ```

use crate::case::schema::{CoCurrentLayout, OpenReferenceSpec, ValidationSpec};
use crate::case::ResolvedCase;
use crate::diagnostics::{CountLimit, HealthLimits, Unphysical};
use crate::integrate::TimeStepFactors;
use crate::io::series::{SeriesColumn, SeriesWriter};
use crate::io::snapshot::{self, SnapshotError, SnapshotMeta, SnapshotView};
use crate::io::write_atomic;
use crate::io::xdmf::{self, XdmfEntry};
use crate::particles::{Kind, Particles, KIND_COUNT};
use crate::report;
use crate::setup;
use crate::solver::{Damping, Solver, SolverOptions, StageTimes};
use crate::validation::co_current::{self, CoCurrent, Layout};
use crate::validation::hydrostatic::Hydrostatic;
use crate::validation::open_channel::{self, OpenMonitor};
use crate::validation::poiseuille::{Poiseuille, STEADY_TOLERANCE, TRANSIENT_TOLERANCE};
use crate::validation::steady::{self, Steadiness, WindowScales};
use crate::validation::turbulent_channel::TurbulenceReference;
use crate::validation::ValidationEntry;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// SIGINT and SIGTERM: the signal number once one arrived (0: none). The time loop polls it
/// after every step and ends the run cleanly: final snapshot and checkpoint, `summary.json`
/// with status `interrupted`.
static INTERRUPT: std::sync::LazyLock<std::sync::Arc<std::sync::atomic::AtomicUsize>> =
    std::sync::LazyLock::new(Default::default);

/// Makes SIGINT and SIGTERM end runs cleanly instead of killing the process (the command line
/// calls it once; a library user may not want it).
pub fn end_runs_on_signals() -> std::io::Result<()> {
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(signal, INTERRUPT.clone(), signal as usize)?;
    }
    Ok(())
}

/// The signal that asked the runs to end, if one did.
fn interrupt_signal() -> Option<i32> {
    match INTERRUPT.load(std::sync::atomic::Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    }
}

/// Rows of `series.h5` buffered at most between two flushes (besides every output time).
const SERIES_FLUSH_ROWS: usize = 1000;

/// Solver version written into every output file.
pub const SOLVER_VERSION: &str = env!("CARGO_PKG_VERSION");

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A bar on a terminal, periodic log lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// Options of one run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// Progress display.
    pub progress: Progress,
    /// Replay the coupling from this record instead of talking to a partner (`--replay`).
    pub replay: Option<std::sync::Arc<crate::coupling::record::Record>>,
    /// Continue from this checkpoint (`--restart`).
    pub restart: Option<std::sync::Arc<crate::io::checkpoint::Checkpoint>>,
}

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// An output file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A snapshot could not be written.
    #[error(transparent)]
    Snapshot(#[from] SnapshotError),
    /// The time series could not be written.
    #[error(transparent)]
    Series(#[from] crate::io::series::SeriesError),
    /// The thread pool could not be built.
    #[error("cannot start {threads} worker threads: {message}")]
    Threads {
        /// Requested threads.
        threads: usize,
        /// Why not.
        message: String,
    },
    /// The state went unphysical; a final snapshot and the summary were written.
    #[error("the run diverged at {0}; final snapshot and summary.json written")]
    Diverged(Box<Unphysical>),
    /// The coupling stopped the run (no partner, partner lost or aborted); a final snapshot
    /// and the summary were written.
    #[error("coupling stopped the run: {0}; final snapshot and summary.json written")]
    Coupling(#[from] crate::coupling::CouplingError),
    /// A checkpoint could not be written or restored.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] crate::io::checkpoint::CheckpointError),
    /// SIGINT or SIGTERM ended the run; a final snapshot, checkpoint and the summary were
    /// written.
    #[error("interrupted by signal {signal} at t = {time_s} s; final snapshot, checkpoint and summary.json written")]
    Interrupted {
        /// The signal number.
        signal: i32,
        /// Simulated time [s].
        time_s: f64,
    },
}

/// The content of `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    /// `completed`, `diverged`, `coupling_failed` or `failed`.
    pub status: String,
    /// Case name.
    pub case: String,
    /// 2 or 3.
    pub dimension: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached [s].
    pub simulated_time_s: f64,
    /// Wall time of the run [s].
    pub wall_time_s: f64,
    /// Particles of each kind.
    pub particles: BTreeMap<String, usize>,
    /// Worker threads.
    pub threads: usize,
    /// Particles × steps / wall time of the time loop.
    pub particle_steps_per_second: f64,
    /// Wall time per stage [s].
    pub stage_times_s: StageTimes,
    /// Reference comparisons.
    pub validation: Vec<ValidationEntry>,
    /// Each phase's steady window: its drift and precision band against a tenth of the
    /// tolerance (Poiseuille and co-current cases; [`crate::validation::steady`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steady_state: Vec<Steadiness>,
    /// Error of the reference comparison at each output time.
    pub validation_series: Vec<ValidationSample>,
    /// What failed, for a diverged run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<Unphysical>,
    /// Why a `failed` run stopped (an output file could not be written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The coupling's counters and timings, for a coupled run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coupling: Option<crate::coupling::CouplingStats>,
    /// Open-boundary crossings and ablation metrics, for a case with open boundaries.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_boundary: Option<OpenSummary>,
    /// The turbulent channel's mean flow against its correlations, reported as ratios
    /// (`reference = { profile = "turbulent_channel" }`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turbulence_reference: Option<TurbulenceReference>,
}

/// The open-boundary part of `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct OpenSummary {
    /// Zone boundaries along x [m]: x_in0, x_in1 (inflow threshold), x_b1 (buffer
    /// threshold), x_o0 (outflow threshold), x_max (outlet).
    pub zones_m: [f64; 5],
    /// Flow-through time L/U_in [s].
    pub flow_through_s: f64,
    /// Cumulative crossings.
    pub totals: crate::boundaries::open::BoundaryTotals,
    /// RMS pressure fluctuation over the inflow, buffer and first channel height: each
    /// particle's deviation from its Eulerian cell's (2Δx) mean at the same step, over the
    /// steady window [Pa] (NaN without a steady window).
    pub pressure_fluctuation_rms_pa: f64,
    /// The same over ½ ρ0 U_in² of the first phase.
    pub pressure_fluctuation_rms_over_dynamic: f64,
    /// The same per zone [Pa] (the paper's Fig. 5 compares the inflow region).
    pub pressure_fluctuation_rms_by_zone_pa:
        crate::validation::open_channel::PressureFluctuationByZone,
    /// Largest |u|/U_in of an outflow particle over the run.
    pub outflow_speed_ratio_max: f64,
    /// Largest relative drift of the non-wall particle count from the initial count.
    pub particle_count_drift_max: f64,
    /// Largest relative drift of the count over the steady window.
    pub particle_count_steady_drift_max: f64,
    /// Largest number of particles beyond a wall surface at one step.
    pub wall_crossings_max: usize,
    /// The first particle seen beyond a wall (null when none was).
    pub first_wall_crossing: Option<crate::validation::open_channel::WallCrossing>,
    /// The steady profile's relative L2 errors with each bin's mean compared at the bin
    /// centre (the check compares it at the particles' mean height).
    pub profile_error_at_bin_centres: std::collections::BTreeMap<String, f64>,
}

/// Error against the reference at one output time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ValidationSample {
    /// What is compared (`poiseuille`, or `co_current_<phase>`).
    pub name: String,
    /// Output time [s].
    pub time_s: f64,
    /// Relative L2 error of the velocity profile.
    pub relative_l2: f64,
}

/// Runs a resolved case, dispatching once on its dimension.
pub fn run(case: &ResolvedCase, options: &RunOptions) -> Result<Summary, RunError> {
    let threads = options
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RunError::Threads {
            threads,
            message: e.to_string(),
        })?;
    pool.install(|| match case.dimension {
        2 => run_dim::<2>(case, options, threads),
        _ => run_dim::<3>(case, options, threads),
    })
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn chart_error(dir: &Path) -> impl FnOnce(String) -> RunError + '_ {
    move |e| RunError::Io {
        path: dir.join("charts"),
        source: std::io::Error::other(e),
    }
}

/// The solver options of a resolved case.
pub fn solver_options<const D: usize>(
    case: &ResolvedCase,
    s: &setup::Setup<D>,
) -> SolverOptions<D> {
    let t = &case.file.time;
    SolverOptions {
        time_step: TimeStepFactors {
            acoustic: t.cfl_acoustic,
            viscous: t.cfl_viscous,
            force: t.cfl_force,
        },
        damping: t.damping_until_s.zip(t.damping_time_constant_s).map(
            |(until_s, time_constant_s)| Damping {
                until_s,
                time_constant_s,
            },
        ),
        sort_interval_steps: case.file.numerics.sort_interval_steps as u64,
        skin_m: case.file.numerics.neighbour_skin_ratio * case.support_m,
        health: health_limits(case, s),
    }
}

/// The health checks of a resolved case (see [`crate::diagnostics`]).
fn health_limits<const D: usize>(case: &ResolvedCase, s: &setup::Setup<D>) -> HealthLimits<D> {
    let health = &case.file.health;
    let mut walls = [[None; 2]; D];
    if health.stop_on_wall_penetration {
        for wall in &case.file.walls {
            let a = wall.face.axis();
            walls[a][usize::from(wall.face.is_upper())] = Some(if wall.face.is_upper() {
                case.upper_m[a]
            } else {
                case.lower_m[a]
            });
        }
    }
    let count = s.open.as_ref().map(|_| CountLimit {
        reference: s
            .particles
            .kind
            .iter()
            .filter(|&&k| k != Kind::Wall as u8)
            .count(),
        max_drift: health.max_particle_count_drift,
    });
    HealthLimits {
        max_density_deviation: health.max_density_deviation,
        lower_m: s.bounds_lower_m,
        upper_m: s.bounds_upper_m,
        walls,
        count,
    }
}

/// The Poiseuille reference of a case, if it has one.
pub fn poiseuille_reference(case: &ResolvedCase) -> Option<(Poiseuille, f64)> {
    let Some(ValidationSpec::Poiseuille { steady_from_s }) = &case.file.validation else {
        return None;
    };
    let phase = &case.phases[0];
    Some((
        Poiseuille {
            force_m_s2: phase.body_acceleration_m_s2[0],
            nu_m2_s: phase.dynamic_viscosity_pa_s / phase.rest_density_kg_m3,
            gap_m: case.upper_m[1] - case.lower_m[1],
            y0_m: case.lower_m[1],
            frame_velocity_m_s: case.channel_wall_velocity_m_s(),
        },
        *steady_from_s,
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
    let p = &case.phases;
    Some((
        CoCurrent {
            layout: match layout {
                CoCurrentLayout::Stacked { interface_height_m } => Layout::Stacked {
                    interface_height_m: *interface_height_m,
                },
                CoCurrentLayout::CoreAnnular { core_half_width_m } => Layout::CoreAnnular {
                    core_half_width_m: *core_half_width_m,
                },
            },
            y0_m: case.lower_m[1],
            gap_m: case.upper_m[1] - case.lower_m[1],
            force_n_m3: std::array::from_fn(|k| {
                p[k].rest_density_kg_m3 * p[k].body_acceleration_m_s2[0]
            }),
            mu_pa_s: std::array::from_fn(|k| p[k].dynamic_viscosity_pa_s),
            rho_kg_m3: std::array::from_fn(|k| p[k].rest_density_kg_m3),
            frame_velocity_m_s: case.channel_wall_velocity_m_s(),
        },
        *steady_from_s,
        [p[0].name.clone(), p[1].name.clone()],
    ))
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
                    let p = &case.phases;
                    open_channel::Reference::Stacked(CoCurrent {
                        layout: Layout::Stacked {
                            interface_height_m: *interface_height_m,
                        },
                        y0_m: case.lower_m[1],
                        gap_m: case.upper_m[1] - case.lower_m[1],
                        force_n_m3: std::array::from_fn(|k| {
                            p[k].rest_density_kg_m3 * p[k].body_acceleration_m_s2[0]
                        }),
                        mu_pa_s: std::array::from_fn(|k| p[k].dynamic_viscosity_pa_s),
                        rho_kg_m3: std::array::from_fn(|k| p[k].rest_density_kg_m3),
                        frame_velocity_m_s: 0.0,
                    })
                }
                // ν of the first phase (the turbulent cases give every phase the water's).
                OpenReferenceSpec::TurbulentChannel { exponent } => {
                    let first = &case.phases[0];
                    open_channel::Reference::TurbulentChannel {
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
    let section: f64 = (1..D).map(|a| case.upper_m[a] - case.lower_m[a]).product();
    Some(OpenMonitor::new(
        open,
        reference,
        section,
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

/// Mass of each phase's fluid particles [kg], summed in f64.
fn phase_masses<const D: usize>(p: &Particles<D>, phases: usize) -> Vec<f64> {
    let mut m = vec![0.0; phases];
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid as u8 {
            m[p.phase[i] as usize] += p.mass_kg[i] as f64;
        }
    }
    m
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

struct Output<'a> {
    dir: &'a Path,
    case: &'a ResolvedCase,
    entries: Vec<XdmfEntry>,
}

impl Output<'_> {
    fn snapshot<const D: usize>(&mut self, solver: &Solver<D>) -> Result<(), RunError> {
        if !self.case.file.output.snapshots {
            return Ok(());
        }
        let p = &solver.particles;
        let pos: Vec<&[f64]> = p.pos_m.iter().map(|c| c.as_slice()).collect();
        // Snapshots keep velocities in f32 (the output layout); checkpoints carry the f64 state.
        let vel32: Vec<Vec<f32>> = p
            .vel_m_s
            .iter()
            .map(|c| c.iter().map(|&v| v as f32).collect())
            .collect();
        let vel: Vec<&[f32]> = vel32.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: solver.time_s,
            step: solver.step,
            dt_s: solver.dt_s,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &p.rho_kg_m3,
            p_pa: &p.p_pa,
            mass_kg: &p.mass_kg,
            phase: &p.phase,
            kind: &p.kind,
            id: &p.id,
        };
        let meta = SnapshotMeta {
            dimension: D as u32,
            dx_m: self.case.dx_m,
            h_m: self.case.h_m,
            solver_version: SOLVER_VERSION,
            case_name: &self.case.file.name,
        };
        let index = self.entries.len();
        snapshot::write_snapshot(&self.dir.join("particles"), index, &meta, &view)?;
        self.entries.push(XdmfEntry {
            file: format!("particles/{}", snapshot::snapshot_file_name(index)),
            time_s: solver.time_s,
            n_particles: p.len(),
            dimension: D as u32,
        });
        let xmf = self.dir.join("particles.xmf");
        xdmf::write_xdmf(&xmf, &self.entries).map_err(io_error(&xmf))
    }
}

/// The XDMF entries of the snapshots already in `dir` up to `time_s` (a restart keeps them
/// and writes the later ones again), in index order.
fn snapshots_until(dir: &Path, time_s: f64) -> Vec<XdmfEntry> {
    let mut entries = Vec::new();
    for index in 0.. {
        let file = format!("particles/{}", snapshot::snapshot_file_name(index));
        match snapshot::read_snapshot_header(&dir.join(&file)) {
            Ok(h) if h.time_s <= time_s => entries.push(XdmfEntry {
                file,
                time_s: h.time_s,
                n_particles: h.n_particles as usize,
                dimension: h.dimension,
            }),
            _ => break,
        }
    }
    entries
}

/// Particle counts by kind name.
pub fn counts_by_kind<const D: usize>(p: &Particles<D>) -> BTreeMap<String, usize> {
    let counts = p.count_by_kind();
    (0..KIND_COUNT)
        .filter_map(|k| Kind::from_code(k as u8).map(|kind| (kind.name().to_string(), counts[k])))
        .filter(|(_, n)| *n > 0)
        .collect()
}

/// What the run loop has observed up to a checkpoint, carried in it
/// ([`Checkpoint::run_record`](crate::io::checkpoint::Checkpoint::run_record)) so that a
/// restarted run's validation and `series.h5` cover the whole run.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    /// The validation samples taken at the output times: name, time [s] and the bits of the
    /// error (it may be infinite, which JSON cannot hold).
    samples: Vec<(String, f64, u64)>,
    /// The Poiseuille profiles at the output times, for the chart.
    profiles: Vec<(f64, Vec<(f64, f64)>)>,
    /// Each phase's mean u_x relative to the walls at the output times [m/s] (the steady
    /// window's drift).
    #[serde(default)]
    mean_velocities: Vec<(f64, Vec<f64>)>,
    /// The hydrostatic reference level p_top at t = 0 [Pa].
    hydrostatic_p_top_start_pa: Option<f64>,
    /// Each phase's fluid mass at step 0 [kg].
    masses_start_kg: Option<Vec<f64>>,
    /// The open-boundary monitor's sums.
    open_monitor: Option<open_channel::OpenMonitorState>,
    /// Rows of the series' open-boundary table (the first one).
    series_rows: Option<usize>,
    /// Rows of the series' coupling tables (after the first one) at the start of the window
    /// the checkpoint is in: where a restart goes on (coupled runs).
    coupling_rows: Option<Vec<usize>>,
}

/// What the run loop observes for the validation (carried in checkpoints as a [`RunRecord`]).
#[derive(Debug, Default)]
struct Observed {
    /// Errors against the references at the output times.
    samples: Vec<ValidationSample>,
    /// The Poiseuille profiles at the output times, for the chart.
    profiles: Vec<(f64, Vec<(f64, f64)>)>,
    /// Each phase's mean u_x relative to the walls at the output times [m/s].
    mean_velocities: Vec<(f64, Vec<f64>)>,
    /// Each phase's fluid mass at step 0 [kg].
    masses_start_kg: Vec<f64>,
    /// The hydrostatic reference level p_top at t = 0 [Pa].
    hydrostatic_p_top_start_pa: Option<f64>,
}

impl Observed {
    /// The observations carried by a checkpoint's record (empty for a run from step 0), with
    /// the quantities of `particles` (the state the run starts from) where the record lacks
    /// them.
    fn new<const D: usize>(
        mut record: RunRecord,
        particles: &Particles<D>,
        phases: usize,
        hydrostatic: Option<&Hydrostatic>,
        dx_m: f64,
    ) -> Self {
        Observed {
            samples: std::mem::take(&mut record.samples)
                .into_iter()
                .map(|(name, time_s, bits)| ValidationSample {
                    name,
                    time_s,
                    relative_l2: f64::from_bits(bits),
                })
                .collect(),
            profiles: record.profiles,
            mean_velocities: record.mean_velocities,
            masses_start_kg: record
                .masses_start_kg
                .unwrap_or_else(|| phase_masses(particles, phases)),
            hydrostatic_p_top_start_pa: record
                .hydrostatic_p_top_start_pa
                .or_else(|| hydrostatic.map(|h| h.errors(particles, dx_m, None).p_top_pa)),
        }
    }
}

impl RunRecord {
    /// `series_rows`: the rows of each table of the series to keep on a restart (the first
    /// table's alone for an uncoupled run).
    fn to_checkpoint(
        observed: &Observed,
        open_monitor: Option<&OpenMonitor>,
        series_rows: Option<&[usize]>,
    ) -> Option<serde_json::Value> {
        serde_json::to_value(RunRecord {
            samples: observed
                .samples
                .iter()
                .map(|v| (v.name.clone(), v.time_s, v.relative_l2.to_bits()))
                .collect(),
            profiles: observed.profiles.clone(),
            mean_velocities: observed.mean_velocities.clone(),
            hydrostatic_p_top_start_pa: observed.hydrostatic_p_top_start_pa,
            masses_start_kg: Some(observed.masses_start_kg.clone()),
            open_monitor: open_monitor.map(OpenMonitor::state),
            series_rows: series_rows.and_then(|r| r.first().copied()),
            coupling_rows: series_rows.filter(|r| r.len() > 1).map(|r| r[1..].to_vec()),
        })
        .ok()
    }

    /// The rows of each series table a restart keeps (see [`to_checkpoint`](Self::to_checkpoint)).
    fn kept_series_rows(&self) -> Option<Vec<usize>> {
        let first = self.series_rows?;
        let mut rows = vec![first];
        rows.extend(self.coupling_rows.iter().flatten());
        Some(rows)
    }

    /// The record a checkpoint carries, if it has a readable one. JSON has no NaN or infinity:
    /// a record holding one does not read back, and the restarted run then judges only its own
    /// part (said on stderr).
    fn from_checkpoint(c: &crate::io::checkpoint::Checkpoint) -> Option<Self> {
        let value = c.run_record.as_ref()?;
        match serde_json::from_value(value.clone()) {
            Ok(r) => Some(r),
            Err(e) => {
                eprintln!(
                    "pipesph: warning: {}: the validation record does not read back ({e}); \
                     summary.json and series.h5 cover the restarted part only",
                    c.path.display()
                );
                None
            }
        }
    }
}

/// A series file holding at least `rows` rows of a run restarted into `dir` from a checkpoint
/// of the run in `origin`: the one set aside at this restart, then any set aside before (a run
/// killed during a restart), then `origin`'s own. Rows are compared by count only: every file
/// here comes from the same deterministic run.
fn series_source(dir: &Path, origin: Option<&Path>, rows: usize) -> Option<PathBuf> {
    let mut candidates = Vec::new();
    for d in std::iter::once(dir).chain(origin.filter(|&o| o != dir)) {
        let mut kept: Vec<PathBuf> = std::fs::read_dir(d)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("series_until_step_") && n.ends_with(".h5"))
            })
            .collect();
        // Newest first, by step number.
        kept.sort_by_key(|p| {
            std::cmp::Reverse(p.file_stem().and_then(|n| n.to_str()).and_then(|n| {
                n.trim_start_matches("series_until_step_")
                    .parse::<u64>()
                    .ok()
            }))
        });
        candidates.extend(kept);
        candidates.push(d.join("series.h5"));
    }
    candidates.into_iter().find(|path| {
        crate::io::series::SeriesReader::open(path)
            .ok()
            .and_then(|r| r.column(OPEN_SERIES_PROBE).ok().flatten())
            .is_some_and(|c| c.len() >= rows)
    })
}

/// A column every open-boundary series has (one value per step).
const OPEN_SERIES_PROBE: &str = "open_boundary/dt_s";

/// Copies the first `rows[t]` rows of each table t of the series `from` into `to` (a restart:
/// the rows after the checkpoint are computed again).
fn copy_series_rows(from: &Path, to: &mut SeriesWriter, rows: &[usize]) -> Result<(), RunError> {
    let old = crate::io::series::SeriesReader::open(from)?;
    for (table, &rows) in rows.iter().enumerate() {
        let mut columns = Vec::new();
        for c in to.table_columns(table) {
            let values = old.column(&c.path)?.unwrap_or_default();
            if values.len() < rows {
                return Err(RunError::Io {
                    path: from.to_path_buf(),
                    source: std::io::Error::other(format!(
                        "{} holds {} rows, the checkpoint counts {rows}",
                        c.path,
                        values.len()
                    )),
                });
            }
            columns.push(values);
        }
        let mut row = vec![0.0; columns.len()];
        for r in 0..rows {
            for (value, column) in row.iter_mut().zip(&columns) {
                *value = column[r];
            }
            to.push_to(table, &row)?;
            if (r + 1).is_multiple_of(SERIES_FLUSH_ROWS) {
                to.flush()?;
            }
        }
    }
    to.flush()?;
    Ok(())
}

fn run_dim<const D: usize>(
    case: &ResolvedCase,
    options: &RunOptions,
    threads: usize,
) -> Result<Summary, RunError> {
    let started = Instant::now();
    let dir = options.out_dir.as_path();
    std::fs::create_dir_all(dir.join("particles")).map_err(io_error(dir))?;
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, report::resolved_case_toml(case).as_bytes())
        .map_err(io_error(&case_path))?;

    let s = setup::build::<D>(case);
    let opts = solver_options(case, &s);
    let mut solver = Solver::new(s, opts);
    let mut output = Output {
        dir,
        case,
        entries: Vec::new(),
    };
    let case_toml = report::resolved_case_toml(case);
    let mut record = RunRecord::default();
    let mut restored_series: Option<(PathBuf, Vec<usize>)> = None;
    if let Some(c) = &options.restart {
        solver.restore(c)?;
        output.entries = snapshots_until(dir, solver.time_s);
        let carried = RunRecord::from_checkpoint(c);
        // The series written before is kept beside; its rows up to the checkpoint are copied
        // into the new one below when the checkpoint says how many there were.
        let series = dir.join("series.h5");
        let kept = dir.join(format!("series_until_step_{}.h5", solver.step));
        if series.exists() {
            std::fs::rename(&series, &kept).map_err(io_error(&kept))?;
        }
        if let Some(rows) = carried.as_ref().and_then(RunRecord::kept_series_rows) {
            // The checkpoint's own run directory (`RUN/checkpoints/FILE`) may be another one.
            let origin = c.path.parent().and_then(Path::parent);
            restored_series = series_source(dir, origin, rows[0]).map(|from| (from, rows));
            if restored_series.is_none() {
                eprintln!(
                    "pipesph: warning: no series file holds the rows up to the checkpoint; \
                     series.h5 starts at the restart"
                );
            }
        }
        if let Some(r) = carried {
            record = r;
        }
    }
    let reference = poiseuille_reference(case);
    let co_current = co_current_reference(case);
    let hydrostatic = hydrostatic_reference(case);
    let mut open_monitor = open_monitor(case, &solver);
    if let (Some(m), Some(state)) = (open_monitor.as_mut(), record.open_monitor.take()) {
        m.restore(state);
    }
    let phase_names: Vec<String> = case.phases.iter().map(|p| p.name.clone()).collect();
    let mut observed = Observed::new(
        record,
        &solver.particles,
        case.phases.len(),
        hydrostatic.as_ref(),
        case.dx_m,
    );
    if options.restart.is_none() {
        output.snapshot(&solver)?;
    }

    let mut coupling_error: Option<crate::coupling::CouplingError> = None;
    let mut coupler = match case.coupling.as_ref().map(|c| {
        // A restart goes on at the window that starts at the checkpoint.
        let first_window = match options.restart {
            None => Some(0),
            Some(_) => c.window_starting_at(solver.time_s),
        };
        first_window
            .ok_or(crate::coupling::CouplingError::RestartInsideWindow {
                time_s: solver.time_s,
                window_s: c.window_s,
            })
            .and_then(|k| start_coupling(c, &mut solver, options.replay.as_deref(), k))
    }) {
        Some(Ok(c)) => Some(c),
        Some(Err(e)) => {
            coupling_error = Some(e);
            None
        }
        None => None,
    };
    // The series: the open boundary's per-step table, then (coupled) the message record's,
    // with the handshake as root attributes.
    let mut recorder = None;
    let mut series = match &open_monitor {
        Some(m) => {
            let mut tables = vec![m
                .columns(&phase_names)
                .into_iter()
                .map(|(name, unit)| SeriesColumn {
                    path: format!("open_boundary/{name}"),
                    unit,
                })
                .collect()];
            let mut attrs = Vec::new();
            if case.coupling.is_some() {
                recorder = Some(crate::coupling::record::Recorder::new(tables.len()));
                tables.extend(crate::coupling::record::tables());
            }
            if let Some(c) = &coupler {
                attrs = crate::coupling::record::handshake_attrs(&c.hello, c.welcome());
            }
            let mut w = SeriesWriter::create_tables(
                &dir.join("series.h5"),
                &case.file.name,
                SOLVER_VERSION,
                &attrs,
                tables,
            )?;
            if let Some((from, rows)) = &restored_series {
                copy_series_rows(from, &mut w, rows)?;
                // Set aside in this directory and now copied: no longer needed.
                for set_aside in [
                    from,
                    &dir.join(format!("series_until_step_{}.h5", solver.step)),
                ] {
                    if set_aside.parent() == Some(dir) {
                        let _ = std::fs::remove_file(set_aside);
                    }
                }
            }
            // The handshake and first messages of this run follow the kept rows.
            if let (Some(r), Some(c)) = (recorder.as_mut(), coupler.as_mut()) {
                r.write(&mut w, c.take_record())?;
            }
            Some(w)
        }
        None => None,
    };

    let end = case.file.time.end_s;
    let interval = case.file.time.output_interval_s;
    // A restart continues at an output time: the next one follows it.
    let mut next_output = (solver.time_s / interval + 1e-9).floor() as usize + 1;
    let mut progress = report::ProgressReporter::new(
        options.progress == Progress::Auto && std::io::stderr().is_terminal(),
        options.progress == Progress::Quiet,
        end,
    );
    let loop_start = Instant::now();
    let mut particle_steps = 0.0f64;
    // Rows of each series table at the start of the current coupling window.
    let mut window_start_rows: Option<Vec<usize>> = restored_series.map(|(_, rows)| rows);
    let mut failure = None;
    let mut error: Option<RunError> = None;
    let mut interrupted = None;
    while solver.time_s < end && coupling_error.is_none() {
        if let Some(signal) = interrupt_signal() {
            interrupted = Some(signal);
            break;
        }
        let target = (next_output as f64 * interval).min(end);
        let window_end = coupler.as_ref().map_or(end, |c| c.window_end_s());
        let n = solver.particles.len() as f64;
        let stepped = solver.step(target.min(window_end));
        particle_steps += n;
        progress.update(solver.time_s, solver.step, solver.dt_s);
        if let (Some(m), Some(open)) = (open_monitor.as_mut(), solver.open.as_ref()) {
            m.observe(&solver.particles, open, solver.time_s, solver.dt_s);
            if let Some(w) = series.as_mut() {
                let flushed = w.push(m.row()).and_then(|()| {
                    if w.rows() % SERIES_FLUSH_ROWS == 0 {
                        w.flush()
                    } else {
                        Ok(())
                    }
                });
                if let Err(e) = flushed {
                    error = Some(e.into());
                    break;
                }
            }
        }
        if let Err(u) = stepped {
            failure = Some(u);
            break;
        }
        if let Some(c) = coupler.as_mut() {
            if solver.time_s >= window_end {
                // The record up to the window's outflow is what a restart from this window
                // boundary keeps; the next window's inflow is taken again then.
                let ended = end_window(c, &mut solver);
                if let (Some(r), Some(w)) = (recorder.as_mut(), series.as_mut()) {
                    if let Err(e) = r.write(w, c.take_record()) {
                        error = Some(e.into());
                        break;
                    }
                    window_start_rows = Some((0..w.tables()).map(|t| w.rows_in(t)).collect());
                }
                if let Err(e) = ended.and_then(|()| next_inflow(c, &mut solver)) {
                    coupling_error = Some(e);
                }
                if let (Some(r), Some(w)) = (recorder.as_mut(), series.as_mut()) {
                    if let Err(e) = r.write(w, c.take_record()) {
                        error = Some(e.into());
                        break;
                    }
                }
            } else if let Err(e) = c.heartbeat(solver.time_s, false) {
                coupling_error = Some(e);
            }
        }
        if solver.time_s >= target {
            if let Err(e) = output.snapshot(&solver) {
                error = Some(e);
                break;
            }
            let t = solver.time_s;
            let sample = |name: String, relative_l2: f64| ValidationSample {
                name,
                time_s: t,
                relative_l2,
            };
            if let Some((reference, _)) = &reference {
                let profile = reference.profile(&solver.particles, case.dx_m);
                let e = reference.relative_l2(&profile, t);
                observed.samples.push(sample("poiseuille".into(), e));
                observed.profiles.push((t, profile));
                observed.mean_velocities.push((
                    t,
                    steady::phase_mean_velocities(
                        &solver.particles,
                        1,
                        reference.frame_velocity_m_s,
                    ),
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
                let errors =
                    reference.relative_l2(&reference.profiles(&solver.particles, case.dx_m));
                for (name, e) in names.iter().zip(errors) {
                    observed
                        .samples
                        .push(sample(format!("co_current_{name}"), e));
                }
                observed.mean_velocities.push((
                    t,
                    steady::phase_mean_velocities(
                        &solver.particles,
                        2,
                        reference.frame_velocity_m_s,
                    ),
                ));
            }
            if let (Some(m), Some(open)) = (open_monitor.as_mut(), solver.open.as_ref()) {
                for (name, e) in m.interval_errors(solver.time_s, &open.totals) {
                    observed.samples.push(ValidationSample {
                        name,
                        time_s: solver.time_s,
                        relative_l2: e,
                    });
                }
            }
            // The series first: it then holds at least the rows the checkpoint counts.
            if let Some(Err(e)) = series.as_mut().map(SeriesWriter::flush) {
                error = Some(e.into());
                break;
            }
            let mut checkpoint = solver.checkpoint(case_toml.clone(), end);
            checkpoint.run_record = RunRecord::to_checkpoint(
                &observed,
                open_monitor.as_ref(),
                kept_rows(&series, &recorder, &window_start_rows).as_deref(),
            );
            if let Err(e) = crate::io::checkpoint::write(dir, &checkpoint) {
                error = Some(e.into());
                break;
            }
            solver.invalidate_neighbours();
            next_output += 1;
        }
    }
    let loop_time = loop_start.elapsed().as_secs_f64();
    progress.finish();
    if let Some(c) = coupler.as_mut() {
        // Interrupted too: the partner learns at once that the solver stops (it may restart).
        if coupling_error.is_some() || interrupted.is_some() {
            c.abort(solver.time_s);
        }
        let _ = c.heartbeat(solver.time_s, true);
        if let (Some(r), Some(w)) = (recorder.as_mut(), series.as_mut()) {
            if let Err(e) = r.write(w, c.take_record()) {
                error.get_or_insert(e.into());
            }
        }
    }
    let series_rows = kept_rows(&series, &recorder, &window_start_rows);
    if let Some(Err(e)) = series.take().map(|mut w| w.flush()) {
        error.get_or_insert(e.into());
    }

    if (failure.is_some() || coupling_error.is_some() || interrupted.is_some()) && error.is_none() {
        error = output.snapshot(&solver).err();
    }
    // A partner lost or aborting stops a coupled run where it waits for a window's inflow,
    // at a window boundary: its checkpoint there is where a restart goes on (protocol 6.6).
    let coupling_stopped = coupling_error.is_some() && coupler.is_some();
    if (interrupted.is_some() || coupling_stopped) && error.is_none() {
        let mut checkpoint = solver.checkpoint(case_toml.clone(), end);
        checkpoint.run_record =
            RunRecord::to_checkpoint(&observed, open_monitor.as_ref(), series_rows.as_deref());
        error = crate::io::checkpoint::write(dir, &checkpoint)
            .err()
            .map(Into::into);
    }
    let mut validation = Vec::new();
    let mut steady_state = Vec::new();
    // The run's mean step (the last step is clipped to land on an output time).
    let mean_dt_s = solver.time_s / solver.step.max(1) as f64;
    // Each phase's steady window, judged for drift and precision (validation::steady).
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
            "poiseuille".into(),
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
        let scales = reference.velocity_scales(&reference.profiles(&solver.particles, case.dx_m));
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
    let samples = &observed.samples;
    let profiles = &observed.profiles;
    if let Some((reference, steady_from)) = &reference {
        let transient = max_error(samples, "poiseuille", *steady_from, false);
        let steady = max_error(samples, "poiseuille", *steady_from, true);
        for (name, value, tolerance) in [
            ("poiseuille_transient_max", transient, TRANSIENT_TOLERANCE),
            ("poiseuille_steady_max", steady, STEADY_TOLERANCE),
        ] {
            if let Some(value) = value {
                validation.push(ValidationEntry {
                    name: name.into(),
                    metric: "relative_l2_velocity_profile".into(),
                    value,
                    tolerance,
                    passed: value <= tolerance,
                });
            }
        }
        if case.file.output.charts && !profiles.is_empty() && error.is_none() {
            error = report::poiseuille_chart(dir, case, reference, profiles)
                .map_err(chart_error(dir))
                .err();
        }
    }
    if let Some((reference, steady_from, names)) = &co_current {
        if case.file.output.charts && error.is_none() {
            error =
                report::co_current_chart(dir, case, reference, &solver.particles, solver.time_s)
                    .map_err(chart_error(dir))
                    .err();
        }
        for name in names {
            let key = format!("co_current_{name}");
            if let Some(value) = max_error(samples, &key, *steady_from, true) {
                validation.push(ValidationEntry {
                    name: format!("{key}_steady_max"),
                    metric: "relative_l2_velocity_profile".into(),
                    value,
                    tolerance: co_current::STEADY_TOLERANCE,
                    passed: value <= co_current::STEADY_TOLERANCE,
                });
            }
        }
    }
    if let Some(reference) = &hydrostatic {
        let e = reference.errors(&solver.particles, case.dx_m, None);
        let held = reference.errors(
            &solver.particles,
            case.dx_m,
            observed.hydrostatic_p_top_start_pa,
        );
        let masses_end = phase_masses(&solver.particles, case.phases.len());
        let mut entry = |name: &str, metric: &str, value: f64, tolerance: f64| {
            validation.push(ValidationEntry {
                name: name.into(),
                metric: metric.into(),
                value,
                tolerance,
                passed: value <= tolerance,
            })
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
            error = report::hydrostatic_chart(dir, case, reference, &solver.particles, &e)
                .map_err(chart_error(dir))
                .err();
        }
    }
    let mut open_summary = None;
    let mut turbulence_reference = None;
    if let (Some(m), Some(open)) = (open_monitor.as_ref(), solver.open.as_ref()) {
        validation.extend(m.entries(solver.time_s, &open.totals, &phase_names));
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
            first_wall_crossing: m.acc.first_wall_crossing.clone(),
            profile_error_at_bin_centres: m
                .steady_profile_errors_at_bin_centres(solver.time_s, &open.totals)
                .into_iter()
                .collect(),
        });
    }
    let summary = Summary {
        open_boundary: open_summary,
        turbulence_reference,
        status: if error.is_some() {
            "failed"
        } else if interrupted.is_some() {
            "interrupted"
        } else if coupling_error.is_some() {
            "coupling_failed"
        } else if failure.is_some() {
            "diverged"
        } else {
            "completed"
        }
        .into(),
        case: case.file.name.clone(),
        dimension: D,
        steps: solver.step,
        simulated_time_s: solver.time_s,
        wall_time_s: started.elapsed().as_secs_f64(),
        particles: counts_by_kind(&solver.particles),
        threads,
        particle_steps_per_second: if loop_time > 0.0 {
            particle_steps / loop_time
        } else {
            0.0
        },
        stage_times_s: solver.stage_times,
        validation,
        steady_state,
        validation_series: observed.samples,
        failure: failure.clone(),
        error: error
            .as_ref()
            .map(|e| e.to_string())
            .or(coupling_error.as_ref().map(|e| e.to_string())),
        coupling: coupler.as_ref().map(|c| c.stats.clone()),
    };
    let summary_path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).map_err(|e| RunError::Io {
        path: summary_path.clone(),
        source: std::io::Error::other(e),
    })?;
    if let Err(e) = write_atomic(&summary_path, json.as_bytes()) {
        let e = io_error(&summary_path)(e);
        match &error {
            // The first failure (a full disk, say) is the one to report; say what else is lost.
            Some(first) => eprintln!("pipesph: {e} (after: {first})"),
            None => return Err(e),
        }
    }
    if let (None, Some(signal)) = (&error, interrupted) {
        return Err(RunError::Interrupted {
            signal,
            time_s: solver.time_s,
        });
    }
    match (error, failure, coupling_error) {
        (Some(e), _, _) => Err(e),
        (None, _, Some(c)) => Err(RunError::Coupling(c)),
        (None, Some(u), None) => Err(RunError::Diverged(Box::new(u))),
        (None, None, None) => Ok(summary),
    }
}

/// Opens the shared-memory channel of a coupled case, waits for the partner's handshake and
/// puts the first window's inflow on the open boundary.
fn start_coupling<const D: usize>(
    config: &crate::coupling::CouplingConfig,
    solver: &mut Solver<D>,
    replay: Option<&crate::coupling::record::Record>,
    first_window: u64,
) -> Result<crate::coupling::Coupler, crate::coupling::CouplingError> {
    let link: Box<dyn crate::coupling::Link> = match replay {
        Some(record) => {
            eprintln!(
                "pipesph: coupling: replaying {} ({} inflow messages)",
                record.path.display(),
                record.inflow.len()
            );
            Box::new(crate::coupling::record::ReplayLink::new(record.clone()))
        }
        None => {
            eprintln!(
                "pipesph: coupling: waiting up to {} s for a partner on pipesph/{}/v1/...",
                config.handshake_timeout_s, config.service
            );
            Box::new(crate::coupling::iox2::Iox2Link::create(
                &config.service,
                config.sync,
                config.outlet_points,
                config.partner_provides_inflow(),
            )?)
        }
    };
    let mut coupler = crate::coupling::Coupler::start(config.clone(), link, first_window)?;
    eprintln!(
        "pipesph: coupling: partner {:?} accepted",
        coupler.stats.partner
    );
    if let Some(open) = solver.open.as_mut() {
        open.update_outflow_profile(&solver.particles, solver.model.phases.len());
        coupler.initial_outflow(&open.outflow, &open.totals.mass_outlet_kg)?;
    }
    let inflow = coupler.inflow_for_window(solver.time_s)?;
    if let (Some(open), Some(inflow)) = (solver.open.as_mut(), inflow) {
        open.boundary.coupled = Some(inflow);
    }
    Ok(coupler)
}

/// The rows of each series table a checkpoint keeps for a restart: the open-boundary table's
/// rows (uncoupled), or every table's at the start of the current window (coupled).
fn kept_rows(
    series: &Option<SeriesWriter>,
    recorder: &Option<crate::coupling::record::Recorder>,
    window_start_rows: &Option<Vec<usize>>,
) -> Option<Vec<usize>> {
    match recorder {
        Some(_) => window_start_rows.clone(),
        None => series.as_ref().map(|w| vec![w.rows()]),
    }
}

/// At a window end: publishes the window's outflow.
fn end_window<const D: usize>(
    coupler: &mut crate::coupling::Coupler,
    solver: &mut Solver<D>,
) -> Result<(), crate::coupling::CouplingError> {
    let Some(open) = solver.open.as_mut() else {
        return Ok(());
    };
    coupler.end_window(
        solver.time_s,
        solver.step,
        &open.outflow,
        &open.totals.mass_outlet_kg,
    )
}

/// After a window end: takes the next window's inflow.
fn next_inflow<const D: usize>(
    coupler: &mut crate::coupling::Coupler,
    solver: &mut Solver<D>,
) -> Result<(), crate::coupling::CouplingError> {
    let Some(open) = solver.open.as_mut() else {
        return Ok(());
    };
    if solver.time_s < coupler.config.t_end_s {
        if let Some(inflow) = coupler.inflow_for_window(solver.time_s)? {
            open.boundary.coupled = Some(inflow);
        }
    }
    Ok(())
}
